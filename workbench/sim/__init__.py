"""A Spot-like robot walking over a procedural terrain world, written out as a ROS recording."""
