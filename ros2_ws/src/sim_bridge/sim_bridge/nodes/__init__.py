"""ROS 2 node adapters of sim_bridge."""
