"""rosbag2 (MCAP) bags with the `rosbags` package: crash-tolerant writing, repair, reading."""

__all__ = ["recorder", "repair", "reader"]
