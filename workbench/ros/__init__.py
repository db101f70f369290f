"""ROS message types, log writers and readers (MCAP with ROS2 or ROS1 profile, ROS1 bag)."""
