"""Pictures and videos of recorded episodes (core, no rclpy)."""

__all__ = ["replay"]
