"""ROS 2 node adapters of gail_footstep."""
