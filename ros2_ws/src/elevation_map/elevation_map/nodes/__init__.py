"""ROS 2 node adapters of elevation_map."""
