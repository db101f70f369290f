"""Topic and frame names per recording profile: what a robot's drivers publish, as `simulate` writes it.

`paper` is the ROS1 Spot driver plus the paper's robot (VectorNav IMU, front RGB camera); `spot_ros2` is a
plain `spot_ros2` robot named `spot`: topics under /spot/, frames prefixed `spot/`, the front-left body camera
as a raw mono8 Image, FootState without the terrain estimate, and no IMU; `go2` a Unitree Go2 (unitree_ros2: the
URDF's joint names, foot contact forces in unitree_go/LowState on /lowstate, the lidar's IMU, the head camera,
frames under `base`); `jackal` a Clearpath Jackal (four wheel joints with velocities and efforts, /imu/data,
/odometry/filtered, no feet, frames under `base_link`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass


@dataclass(frozen=True)
class TopicNames:
    """Topic per stream; empty means the profile's name (see PROFILES)."""

    camera: str = ""  # the front camera: CompressedImage (JPEG) or Image (raw), as the profile publishes it
    camera_info: str = ""  # sensor_msgs/CameraInfo
    imu: str = ""  # sensor_msgs/Imu (profiles with an IMU only)
    joints: str = ""  # sensor_msgs/JointState: the 12 leg joints, or the 4 wheels
    feet: str = ""  # spot_msgs/FootStateArray (Spot) or unitree_go/LowState (Go2); unused without feet
    odom: str = ""  # nav_msgs/Odometry, odom -> body
    tf: str = ""  # tf2_msgs/TFMessage, odom -> body
    tf_static: str = ""  # tf2_msgs/TFMessage, body -> camera (and IMU) mounts


@dataclass(frozen=True)
class FrameNames:
    odom: str = "odom"  # the odometry frame (ground at z = 0)
    body: str = "body"  # the robot's body
    camera_link: str = "camera_link"  # the camera mount (x forward)
    camera_optical: str = "camera_rgb_optical_frame"  # the camera's optical frame (z forward), its images' frame
    imu: str = "vectornav"  # the IMU mount


@dataclass(frozen=True)
class Profile:
    """What a robot publishes, beside the topic and frame names."""

    topics: TopicNames  # every name filled in
    frames: FrameNames
    camera_encoding: str  # "jpeg": sensor_msgs/CompressedImage; "mono8": a raw sensor_msgs/Image
    imu: bool  # whether an IMU topic is recorded
    joint_prefix: str  # put before every joint name (spot_ros2: the robot's name and a slash)
    spot_msgs: str  # which spot_msgs definitions the feet use (workbench.ros.typestore.SPOT_MSGS)
    ros_versions: tuple[int, ...]  # the ROS versions the profile exists in
    robot: str = "spot"  # the robot preset (workbench.ingest.robot.PRESETS) whose joints it publishes
    feet: str = "spot"  # spot: spot_msgs/FootStateArray; unitree: unitree_go/LowState.foot_force; none
    locomotion: str = "legs"  # legs: the trot gait's signals; wheels: four wheels' (workbench.sim.wheels)


SPOT_ROS1 = TopicNames(camera="/camera/rgb/image_raw/compressed", camera_info="/camera/rgb/camera_info",
                       imu="/vectornav/IMU", joints="/joint_states", feet="/spot/status/feet", odom="/odom",
                       tf="/tf", tf_static="/tf_static")
FRAMES = FrameNames()

_NAME = "spot"  # the robot's name in the spot_ros2 profile (spot_ros2's default spot_name)
SPOT_ROS2 = TopicNames(camera=f"/{_NAME}/camera/frontleft/image", camera_info=f"/{_NAME}/camera/frontleft/camera_info",
                       joints=f"/{_NAME}/joint_states", feet=f"/{_NAME}/status/feet", odom=f"/{_NAME}/odometry",
                       tf="/tf", tf_static="/tf_static")
SPOT_ROS2_FRAMES = FrameNames(odom=f"{_NAME}/odom", body=f"{_NAME}/body", camera_link=f"{_NAME}/frontleft",
                              camera_optical=f"{_NAME}/frontleft_fisheye", imu="")

GO2 = TopicNames(camera="/camera/image_raw/compressed", camera_info="/camera/camera_info", imu="/utlidar/imu",
                 joints="/joint_states", feet="/lowstate", odom="/utlidar/robot_odom", tf="/tf", tf_static="/tf_static")
GO2_FRAMES = FrameNames(body="base", camera_link="front_camera", camera_optical="front_camera_optical",
                        imu="utlidar_imu")
JACKAL = TopicNames(camera="/front_camera/image_raw/compressed", camera_info="/front_camera/camera_info",
                    imu="/imu/data", joints="/joint_states", odom="/odometry/filtered", tf="/tf",
                    tf_static="/tf_static")
JACKAL_FRAMES = FrameNames(body="base_link", camera_link="front_camera_link", camera_optical="front_camera_optical",
                           imu="imu_link")

PROFILES = {
    "paper": Profile(SPOT_ROS1, FRAMES, "jpeg", imu=True, joint_prefix="", spot_msgs="spot_ros", ros_versions=(1, 2)),
    "spot_ros2": Profile(SPOT_ROS2, SPOT_ROS2_FRAMES, "mono8", imu=False, joint_prefix=f"{_NAME}/",
                         spot_msgs="spot_ros2", ros_versions=(2,)),
    "go2": Profile(GO2, GO2_FRAMES, "jpeg", imu=True, joint_prefix="", spot_msgs="spot_ros", ros_versions=(2,),
                   robot="go2", feet="unitree"),
    "jackal": Profile(JACKAL, JACKAL_FRAMES, "jpeg", imu=True, joint_prefix="", spot_msgs="spot_ros",
                      ros_versions=(1, 2), robot="jackal", feet="none", locomotion="wheels"),
}
DEFAULT_PROFILE = "paper"


def topic_names(profile: Profile, overrides: TopicNames) -> TopicNames:
    """The profile's topic names with the non-empty `overrides` in their place."""
    given = {f.name: getattr(overrides, f.name) for f in dataclasses.fields(overrides) if getattr(overrides, f.name)}
    return dataclasses.replace(profile.topics, **given)
