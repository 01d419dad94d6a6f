"""The numpy core of the mapper (no rclpy)."""
