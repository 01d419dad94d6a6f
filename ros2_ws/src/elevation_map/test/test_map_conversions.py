"""PointCloud2 / LaserScan conversions and the PNG helper."""

from __future__ import annotations

import array

import numpy as np
import pytest
from PIL import Image
from sensor_msgs.msg import LaserScan, PointField

from elevation_map import conversions as cv
from elevation_map.core import ElevationMap, elevation_to_rgb, save_elevation_png
from elevation_map.core.image import UNKNOWN_RGB


def sample_map() -> ElevationMap:
    m = ElevationMap()
    m.move_to(1.0, -0.5)
    m.fuse_points(np.array([[0.51, 0.27, 0.4], [1.99, -2.49, -0.1]]), np.array([1e-4, 4e-4]), 3.0)
    return m


def test_pointcloud2_layout_follows_the_contract():
    m = sample_map()
    msg = cv.map_to_pointcloud2(m.elevation, m.variance, m.x_min, m.y_min, m.resolution_m, cv.s_to_stamp(12.25))
    assert (msg.height, msg.width, msg.point_step, msg.row_step) == (200, 200, 16, 3200)
    assert [(f.name, f.offset, f.datatype, f.count) for f in msg.fields] == [
        (name, 4 * i, PointField.FLOAT32, 1) for i, name in enumerate(("x", "y", "z", "variance"))
    ]
    assert msg.header.frame_id == "odom" and not msg.is_dense and not msg.is_bigendian
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 250_000_000)
    raw = np.frombuffer(bytes(msg.data), dtype="<f4").reshape(200, 200, 4)
    # Cell (r, c) at offset (r * width + c) * point_step, centre x_min + (r + 0.5) res, y_min + (c + 0.5) res.
    r, c = 75, 138  # global (25, 13) with origin (-50, -125)
    assert m.origin_index == (-50, -125)
    assert raw[r, c, 0] == pytest.approx(0.51, abs=1e-6) and raw[r, c, 1] == pytest.approx(0.27, abs=1e-6)
    assert raw[r, c, 2] == pytest.approx(0.4) and raw[r, c, 3] == pytest.approx(1e-4)
    assert raw[0, 0, 0] == pytest.approx(-0.99) and raw[0, 0, 1] == pytest.approx(-2.49)
    assert np.isnan(raw[0, 1, 2]) and np.isnan(raw[0, 1, 3])  # unknown -> NaN z and variance, x y kept
    assert np.isfinite(raw[..., :2]).all()
    assert np.count_nonzero(np.isfinite(raw[..., 2])) == 2


def test_pointcloud2_round_trip():
    m = sample_map()
    msg = cv.map_to_pointcloud2(m.elevation, m.variance, m.x_min, m.y_min, m.resolution_m, cv.s_to_stamp(1.5))
    back = cv.pointcloud2_to_map(msg)
    np.testing.assert_array_equal(back.elevation, m.elevation.astype(np.float32))
    np.testing.assert_array_equal(back.variance, m.variance.astype(np.float32))
    assert (back.x_min, back.y_min, back.resolution_m) == pytest.approx((m.x_min, m.y_min, 0.02), abs=1e-6)
    assert (back.frame_id, back.stamp_s) == ("odom", 1.5)
    # Refilling the same message gives the same bytes.
    msg2 = cv.map_to_pointcloud2(m.elevation, m.variance, m.x_min, m.y_min, m.resolution_m, cv.s_to_stamp(1.5), msg=msg)
    assert msg2 is msg and bytes(msg2.data) == bytes(
        cv.map_to_pointcloud2(m.elevation, m.variance, m.x_min, m.y_min, 0.02, cv.s_to_stamp(1.5)).data
    )


def test_pointcloud2_of_another_layout_is_refused():
    m = sample_map()
    msg = cv.map_to_pointcloud2(m.elevation, m.variance, m.x_min, m.y_min, m.resolution_m, cv.s_to_stamp(0.0))
    msg.fields = msg.fields[:3]
    with pytest.raises(ValueError, match="variance"):
        cv.pointcloud2_to_map(msg)
    msg = cv.map_to_pointcloud2(m.elevation, m.variance, m.x_min, m.y_min, m.resolution_m, cv.s_to_stamp(0.0))
    msg.data = array.array("B", bytes(100))
    with pytest.raises(ValueError, match="bytes"):
        cv.pointcloud2_to_map(msg)


def test_laser_scan_to_arrays_and_length_check():
    msg = LaserScan()
    msg.angle_min, msg.angle_max, msg.angle_increment = -1.0, 1.0, 0.5
    msg.ranges = [1.0, 2.0, float("nan"), float("inf"), 3.0]
    ranges, angles = cv.laser_scan_to_arrays(msg)
    assert ranges.dtype == np.float32 and ranges[1] == 2.0 and np.isnan(ranges[2]) and np.isinf(ranges[3])
    np.testing.assert_allclose(angles, [-1.0, -0.5, 0.0, 0.5, 1.0])
    assert cv.scan_angles_mismatch(msg) == ""
    msg.ranges = [1.0, 2.0]
    assert "2 ranges" in cv.scan_angles_mismatch(msg)
    msg.angle_increment = 0.0
    assert "angle_increment" in cv.scan_angles_mismatch(msg)


def test_elevation_image_orientation_and_unknown_cells(tmp_path):
    h = np.full((4, 5), np.nan)
    h[3, 4] = 1.0  # highest x, highest y: top-left in the top-down view (x up, y left)
    h[0, 0] = 0.0  # lowest x, lowest y: bottom-right
    rgb = elevation_to_rgb(h)
    assert rgb.shape == (4, 5, 3) and rgb.dtype == np.uint8
    assert tuple(rgb[0, 0]) == (253, 231, 37) and tuple(rgb[3, 4]) == (68, 1, 84)  # viridis ends
    assert tuple(rgb[1, 1]) == UNKNOWN_RGB
    path = save_elevation_png(str(tmp_path / "map.png"), h, scale=3)
    img = np.asarray(Image.open(path))
    assert img.shape == (12, 15, 3) and tuple(img[0, 0]) == (253, 231, 37)
    assert tuple(elevation_to_rgb(np.full((2, 2), np.nan))[0, 0]) == UNKNOWN_RGB
