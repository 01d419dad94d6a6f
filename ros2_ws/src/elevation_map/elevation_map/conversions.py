"""Messages <-> arrays for elevation_map (adapter side: the only module here using *_msgs).

/elevation_map layout (team contract): an organised sensor_msgs/PointCloud2, height = N rows
(r, along map x), width = N columns (c, along map y), point (r, c) at data offset
(r * width + c) * point_step; fields x, y, z, variance as float32 (little-endian), frame `odom`.
x and y are always the cell centre (the grid keeps its structure); z = elevation [m] and variance
[m^2] are NaN for unknown cells. is_dense is False (there are NaNs).
"""

from __future__ import annotations

import array
import math
from typing import NamedTuple

import numpy as np
from builtin_interfaces.msg import Time
from sim_bridge.conversions import stamp as s_to_stamp  # noqa: F401  seconds -> Time, re-exported: the project's one copy
from sensor_msgs.msg import LaserScan, PointCloud2, PointField

MAP_FIELDS: tuple[str, ...] = ("x", "y", "z", "variance")
_CLOUD_DTYPE = np.dtype({"names": list(MAP_FIELDS), "formats": ["<f4"] * 4, "offsets": [0, 4, 8, 12], "itemsize": 16})


class MapArrays(NamedTuple):
    """A map as arrays in contract order, each (N, N) float32 (x, y [m], elevation [m], variance
    [m^2]); x_min, y_min [m] and resolution_m as read from the cell centres."""

    x: np.ndarray
    y: np.ndarray
    elevation: np.ndarray
    variance: np.ndarray
    x_min: float
    y_min: float
    resolution_m: float
    frame_id: str
    stamp_s: float

    @property
    def centre_xy(self) -> tuple[float, float]:
        """The map's centre (x, y) [m]: the minimum corner plus half the side."""
        return (self.x_min + 0.5 * self.elevation.shape[0] * self.resolution_m,
                self.y_min + 0.5 * self.elevation.shape[1] * self.resolution_m)


def stamp_to_s(t: Time) -> float:
    """builtin_interfaces/Time -> seconds."""
    return t.sec + t.nanosec * 1e-9


def map_to_pointcloud2(
    elevation_m: np.ndarray,
    variance_m2: np.ndarray,
    x_min_m: float,
    y_min_m: float,
    resolution_m: float,
    stamp: Time,
    frame_id: str = "odom",
    msg: PointCloud2 | None = None,
) -> PointCloud2:
    """(N, M) layers in contract order -> organised PointCloud2 (module doc). Refills msg if given."""
    h = np.asarray(elevation_m)
    n_rows, n_cols = h.shape
    cloud = np.empty((n_rows, n_cols), dtype=_CLOUD_DTYPE)
    cloud["x"] = (x_min_m + (np.arange(n_rows, dtype=np.float64) + 0.5) * resolution_m)[:, None]
    cloud["y"] = (y_min_m + (np.arange(n_cols, dtype=np.float64) + 0.5) * resolution_m)[None, :]
    cloud["z"] = h
    cloud["variance"] = variance_m2
    if msg is None:
        msg = PointCloud2()
        msg.fields = [
            PointField(name=name, offset=4 * i, datatype=PointField.FLOAT32, count=1)
            for i, name in enumerate(MAP_FIELDS)
        ]
        msg.is_bigendian = False
        msg.point_step = _CLOUD_DTYPE.itemsize
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.height, msg.width = n_rows, n_cols
    msg.row_step = msg.point_step * n_cols
    msg.is_dense = False
    # array('B') is what the generated setter stores; from bytes it is one memcpy, not a loop.
    msg.data = array.array("B", cloud.tobytes())
    return msg


def pointcloud2_to_map(msg: PointCloud2) -> MapArrays:
    """Organised PointCloud2 with float32 fields x, y, z, variance -> MapArrays.

    Raises ValueError naming the problem for a cloud of another layout (missing fields, not
    float32, big-endian, data size not height * row_step).
    """
    offsets = {}
    for f in msg.fields:
        if f.name in MAP_FIELDS:
            if f.datatype != PointField.FLOAT32 or f.count != 1:
                raise ValueError(
                    f"PointCloud2 field '{f.name}': expected one FLOAT32, got datatype {f.datatype} x {f.count}"
                )
            offsets[f.name] = f.offset
    missing = [name for name in MAP_FIELDS if name not in offsets]
    if missing:
        raise ValueError(f"PointCloud2: missing fields {missing} (has {[f.name for f in msg.fields]})")
    if msg.is_bigendian:
        raise ValueError("PointCloud2: big-endian data is not supported")
    if (
        msg.height < 1
        or msg.width < 1
        or len(msg.data) != msg.height * msg.row_step
        or msg.row_step < msg.width * msg.point_step
    ):
        raise ValueError(
            f"PointCloud2: {len(msg.data)} bytes do not match height {msg.height} x row_step {msg.row_step} "
            f"(width {msg.width}, point_step {msg.point_step})"
        )
    dtype = np.dtype(
        {
            "names": list(MAP_FIELDS),
            "formats": ["<f4"] * 4,
            "offsets": [offsets[k] for k in MAP_FIELDS],
            "itemsize": msg.point_step,
        }
    )
    raw = np.frombuffer(memoryview(msg.data), dtype=np.uint8).reshape(msg.height, msg.row_step)
    cloud = raw[:, : msg.width * msg.point_step].copy().view(dtype).reshape(msg.height, msg.width)
    x, y = cloud["x"].copy(), cloud["y"].copy()
    # Spacing from the extreme centres (float32 rounding shrinks by the number of cells).
    if msg.height > 1:
        res = (float(x[-1, 0]) - float(x[0, 0])) / (msg.height - 1)
    else:
        res = (float(y[0, -1]) - float(y[0, 0])) / (msg.width - 1) if msg.width > 1 else float("nan")
    return MapArrays(
        x=x,
        y=y,
        elevation=cloud["z"].copy(),
        variance=cloud["variance"].copy(),
        x_min=float(x[0, 0]) - res / 2,
        y_min=float(y[0, 0]) - res / 2,
        resolution_m=res,
        frame_id=msg.header.frame_id,
        stamp_s=stamp_to_s(msg.header.stamp),
    )


def laser_scan_to_arrays(msg: LaserScan) -> tuple[np.ndarray, np.ndarray]:
    """LaserScan -> (ranges (n,) float32 [m], angles (n,) float64 [rad]).

    Angles follow the message: angle_min + i * angle_increment for i < len(ranges). Whether that
    agrees with angle_max is the caller's check (scan_angles_mismatch).
    """
    ranges = (
        np.frombuffer(memoryview(msg.ranges), dtype=np.float32)
        if isinstance(msg.ranges, array.array)
        else np.asarray(msg.ranges, dtype=np.float32)
    )
    angles = msg.angle_min + msg.angle_increment * np.arange(ranges.shape[0], dtype=np.float64)
    return ranges, angles


def scan_angles_mismatch(msg: LaserScan) -> str:
    """'' if len(ranges) matches angle_min..angle_max at angle_increment, else the problem."""
    n = len(msg.ranges)
    inc = msg.angle_increment
    if not (math.isfinite(inc) and inc != 0.0 and math.isfinite(msg.angle_min) and math.isfinite(msg.angle_max)):
        return f"angle_increment {inc} / angle_min {msg.angle_min} / angle_max {msg.angle_max} not usable"
    expected = int(round((msg.angle_max - msg.angle_min) / inc)) + 1
    if n != expected:
        return f"{n} ranges but angle_min..angle_max at angle_increment gives {expected} angles"
    return ""
