"""Training data from rosbag2 bags: bag reading (rosbags, no rclpy), pair extraction, cache, npz."""

__all__ = ["bagread", "extract", "dataset"]
