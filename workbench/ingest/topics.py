"""Which topic plays which role: a topic map first, then the known driver names, then the only topic of the type."""

from __future__ import annotations

import re
from dataclasses import dataclass, fields

from ..errors import WorkbenchError
from ..ros.reader import Recording
from .config import TopicMap
from .robot import SPOT, RobotDescription

IMAGE_TYPES = ("sensor_msgs/msg/CompressedImage", "sensor_msgs/msg/Image")
TYPES = {
    "camera": IMAGE_TYPES,
    "camera_info": ("sensor_msgs/msg/CameraInfo",),
    "imu": ("sensor_msgs/msg/Imu",),
    "joints": ("sensor_msgs/msg/JointState",),
    "feet": ("spot_msgs/msg/FootStateArray",),  # Spot's; another robot's is its description's feet_type
    "odometry": ("nav_msgs/msg/Odometry",),
    "tf": ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"),  # tf/tfMessage: ROS1 before tf2 (the same fields)
    "tf_static": ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage"),
}
REQUIRED = ("camera", "camera_info", "joints", "odometry")  # joints: where the robot has joints
# Optional proprioception: without it the dataset says the feature group is absent (plain spot_ros2 has no IMU,
# and its FootState no terrain estimate).
OPTIONAL_PROPRIO = ("imu", "feet")

# Known names, most specific first: what `workbench simulate` and the paper's robot write, the ROS1 Spot
# driver, spot_ros2 (whose topics live under /<spot_name>/), unitree_ros2 (/lowstate) and Clearpath's (/imu/data,
# /odometry/filtered).
DEFAULTS = {
    "camera": [r"/camera/rgb/image_raw/compressed", r"/spot/camera/frontleft/image",
               r"/[^/]+/camera/frontleft/compressed", r"/[^/]+/camera/frontleft/image", r"/camera/image_raw/compressed",
               r"/front_camera/image_raw/compressed"],
    "camera_info": [r"/camera/rgb/camera_info", r"/spot/camera/frontleft/camera_info",
                    r"/[^/]+/camera/frontleft/camera_info", r"/camera/camera_info", r"/front_camera/camera_info"],
    "imu": [r"/vectornav/IMU", r"/[^/]+/imu_sensor_broadcaster/imu", r"/imu", r"/imu/data", r"/utlidar/imu"],
    "joints": [r"/joint_states", r"/[^/]+/joint_states"],
    "feet": [r"/spot/status/feet", r"/[^/]+/status/feet", r"/lowstate"],
    "odometry": [r"/odom", r"/spot/odometry", r"/[^/]+/odometry", r"/odometry/filtered", r"/utlidar/robot_odom"],
    "tf": [r"/tf"],
    "tf_static": [r"/tf_static"],
}


@dataclass(frozen=True)
class Roles:
    camera: str
    camera_info: str
    joints: str | None  # None: the robot has no joints group
    odometry: str
    imu: str | None
    feet: str | None
    tf: str | None
    tf_static: str | None
    camera_type: str  # sensor_msgs/msg/CompressedImage or sensor_msgs/msg/Image


def resolve(rec: Recording, overrides: TopicMap, robot: RobotDescription = SPOT) -> Roles:
    """The topic of each role in `rec`; the roles of groups `robot` lacks are None, its feet of its feet_type."""
    types_of = dict(TYPES, feet=(robot.feet_type,))
    unused = {role for role, group in (("imu", "inertial"), ("joints", "joints"), ("feet", "feet"))
              if not robot.has(group)}
    required = tuple(role for role in REQUIRED if role not in unused)
    present = {t.name: t.msgtype for t in rec.topics if t.count > 0}
    # the error's own line stays short; the topics (and what was lost, for a truncated file) follow on the next
    listing = "\n  topics present: " + (", ".join(f"{n} ({t.split('/')[-1]})" for n, t in sorted(present.items()))
                                        or "none")
    if rec.warnings:  # e.g. a truncated file: what was lost explains what is missing
        listing += f" ({'; '.join(rec.warnings)})"
    chosen: dict[str, str | None] = {}
    for f in fields(TopicMap):
        role, types = f.name, types_of[f.name]
        name = getattr(overrides, role)
        if role in unused:
            chosen[role] = None
            continue
        if name:
            if name not in present:
                raise WorkbenchError(f"topics.{role} is {name}, but the log has no such topic{listing}", rec.path)
            if present[name] not in types:
                raise WorkbenchError(f"topics.{role} is {name}, a {present[name]}, not a {role} type "
                                     f"({' or '.join(types)})", rec.path)
            chosen[role] = name
            continue
        chosen[role] = _find(role, types, present, chosen, rec, listing)
    missing = [role for role in required if chosen[role] is None]
    if missing:  # every one at once: a user fixes them in one go, not one run at a time
        what = "; ".join(f"{role} ({' or '.join(map(_short, types_of[role]))})" for role in missing)
        absent = [f"{role} ({_short(types_of[role][0])})" for role in OPTIONAL_PROPRIO
                  if chosen[role] is None and role not in unused]
        nor = f" (nor the optional {', '.join(absent)})" if absent else ""
        raise WorkbenchError(f"no {what} topic{'s' if len(missing) > 1 else ''}{nor}{listing}", rec.path)
    cam = str(chosen["camera"])
    return Roles(cam, str(chosen["camera_info"]), chosen["joints"], str(chosen["odometry"]), chosen["imu"],
                 chosen["feet"], chosen["tf"], chosen["tf_static"], present[cam])


def _short(msgtype: str) -> str:
    """sensor_msgs/msg/Imu -> Imu, as the topics present are listed: the error's line stays short."""
    return msgtype.split("/")[-1]


def _find(role, types, present, chosen, rec, listing) -> str | None:
    for pattern in DEFAULTS[role]:
        hits = sorted(n for n, t in present.items() if t in types and re.fullmatch(pattern, n))
        if hits:
            return hits[0]
    candidates = sorted(n for n, t in present.items() if t in types and n not in chosen.values())
    if role in ("tf", "tf_static"):
        return None  # only by name: both share a type, and neither is required
    if role == "camera_info" and chosen.get("camera") and len(candidates) > 1:
        # The camera's own calibration shares its namespace.
        cam = chosen["camera"]
        candidates.sort(key=lambda n: -len(_common_prefix(n, cam)))
        return candidates[0]
    if len(candidates) == 1:
        return candidates[0]
    if len(candidates) > 1:
        raise WorkbenchError(f"several {role} topics ({', '.join(candidates)}); choose one with the setting "
                             f"topics.{role} ([topics] {role} = \"...\")", rec.path)
    return None


def _common_prefix(a: str, b: str) -> str:
    n = 0
    while n < min(len(a), len(b)) and a[n] == b[n]:
        n += 1
    return a[:n]
