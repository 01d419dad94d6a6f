"""The numpy core of the mapper (no rclpy): config, noise model, the map, pose buffer, images."""

from .config import ElevationMapConfig, MapperNodeConfig
from .elevation_map import ElevationMap, FuseCounts, ScanFuseResult
from .image import elevation_to_rgb, save_elevation_png
from .noise import beam_directions, point_height_variance
from .pose_buffer import PoseBuffer, PoseLookup, slerp

__all__ = [
    "ElevationMapConfig",
    "MapperNodeConfig",
    "ElevationMap",
    "FuseCounts",
    "ScanFuseResult",
    "beam_directions",
    "point_height_variance",
    "PoseBuffer",
    "PoseLookup",
    "slerp",
    "elevation_to_rgb",
    "save_elevation_png",
]
