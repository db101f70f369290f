# spot_msgs/FootState: one foot's position, contact and terrain estimate.
uint8 CONTACT_UNKNOWN=0
uint8 CONTACT_MADE=1
uint8 CONTACT_LOST=2
geometry_msgs/Point foot_position_rt_body
uint8 contact
spot_msgs/TerrainState terrain
