# unitree_go/IMUState: quaternion w, x, y, z; gyroscope rad/s; accelerometer m/s^2; rpy rad.
float32[4] quaternion
float32[3] gyroscope
float32[3] accelerometer
float32[3] rpy
int8 temperature
