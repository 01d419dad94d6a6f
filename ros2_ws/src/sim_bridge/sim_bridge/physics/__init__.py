"""The PyBullet physics core (no rclpy)."""
