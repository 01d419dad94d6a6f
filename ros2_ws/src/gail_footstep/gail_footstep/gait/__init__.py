"""Static crawl gait, swing trajectories and the step controller core (no rclpy)."""
