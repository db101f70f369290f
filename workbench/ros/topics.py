"""Default topic names and frames: the Spot ROS1 driver plus the paper's robot (VectorNav IMU, front RGB camera)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class TopicNames:
    camera: str = "/camera/rgb/image_raw/compressed"  # sensor_msgs/CompressedImage (JPEG), front camera
    camera_info: str = "/camera/rgb/camera_info"  # sensor_msgs/CameraInfo
    imu: str = "/vectornav/IMU"  # sensor_msgs/Imu, VectorNav VN100
    joints: str = "/joint_states"  # sensor_msgs/JointState, the 12 leg joints
    feet: str = "/spot/status/feet"  # spot_msgs/FootStateArray
    odom: str = "/odom"  # nav_msgs/Odometry, odom -> body
    tf: str = "/tf"  # tf2_msgs/TFMessage, odom -> body
    tf_static: str = "/tf_static"  # tf2_msgs/TFMessage, body -> camera and IMU mounts


@dataclass(frozen=True)
class FrameNames:
    odom: str = "odom"
    body: str = "body"
    camera_link: str = "camera_link"
    camera_optical: str = "camera_rgb_optical_frame"
    imu: str = "vectornav"


SPOT_ROS1 = TopicNames()
FRAMES = FrameNames()
