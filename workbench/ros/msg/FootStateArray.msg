# spot_msgs/FootStateArray: feet in the order front_left, front_right, rear_left, rear_right.
spot_msgs/FootState[] states
