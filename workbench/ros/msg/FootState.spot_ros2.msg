# spot_msgs/FootState as spot_ros2 defines it: one foot's position and contact, no terrain estimate.
uint8 CONTACT_UNKNOWN=0
uint8 CONTACT_MADE=1
uint8 CONTACT_LOST=2
geometry_msgs/Point foot_position_rt_body
uint8 contact
