"""The robot a log comes from: its joints, which proprioceptive groups it has, where its feet say they touch the
ground, and its body frame. The feature vector's layout follows it (workbench.ingest.features); shipped presets
describe Spot (the default), Unitree Go2, ANYmal and Clearpath Jackal."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import WorkbenchError

GROUP_NAMES = ("inertial", "joints", "feet")  # every proprioceptive group, in feature-vector order
# JointState fields a joint channel can come from, and the suffix its feature names take.
JOINT_FIELDS = {"position": "pos", "velocity": "vel", "effort": "effort"}
SPOT_FEET_TYPE = "spot_msgs/msg/FootStateArray"  # Spot's feet: per foot contact, terrain penetration and slip
LEGS4 = ("fl", "fr", "rl", "rr")

_SPOT_JOINTS = tuple(f"{leg}_{j}" for leg in ("front_left", "front_right", "rear_left", "rear_right")
                     for j in ("hip_x", "hip_y", "knee"))


@dataclass(frozen=True)
class RobotDescription:
    """What ingest reads from a robot's proprioception; the defaults are Spot's (the paper's robot)."""

    name: str = "spot"  # what the robot is called in messages and reports
    # JointState names in the order the features use (a prefix up to a slash, as spot_ros2's "spot/", is ignored)
    joints: tuple[str, ...] = _SPOT_JOINTS
    joint_fields: tuple[str, ...] = ("position", "velocity")  # JointState fields per joint: position|velocity|effort
    groups: tuple[str, ...] = GROUP_NAMES  # the proprioceptive groups the robot has: inertial, joints, feet
    feet_type: str = SPOT_FEET_TYPE  # the message carrying the feet's contact or penetration
    # Its field: per foot (spot_msgs FootStateArray) the TerrainState field of penetration depth; any other type,
    # a numeric array of one value per foot (a contact force, as Unitree's LowState.foot_force), dots for nesting
    feet_field: str = "visual_surface_ground_penetration_mean"
    feet: tuple[str, ...] = LEGS4  # the feet, in the field's order (their feature names' suffixes)
    contact_threshold: float = 20.0  # a foot whose value exceeds this is in contact (not for FootStateArray)
    body_frame: str = ""  # the body frame the camera is mounted on; empty: the odometry's child frame

    @property
    def spot_feet(self) -> bool:
        """Whether the feet are Spot's FootStateArray (contact and slip per foot, besides penetration)."""
        return self.feet_type == SPOT_FEET_TYPE

    def has(self, group: str) -> bool:
        return group in self.groups

    def joint_channels(self) -> tuple[str, ...]:
        """The joint feature channels: every joint's first field, then every joint's second, ..."""
        return tuple(f"{short_joint(j)}_{JOINT_FIELDS[f]}" for f in self.joint_fields for j in self.joints)

    def feet_channels(self) -> tuple[str, ...]:
        if self.spot_feet:
            return (*(f"pen_mean_{foot}" for foot in self.feet), "contact_fraction", "slip")
        leaf = self.feet_field.rsplit(".", 1)[-1]
        return (*(f"{leaf}_{foot}" for foot in self.feet), "contact_fraction")

    def validate(self) -> None:
        """A one-line error naming the setting (robot.<key>), for a description no log can be read with."""
        unknown = [g for g in self.groups if g not in GROUP_NAMES]
        if not self.groups or unknown or len(set(self.groups)) != len(self.groups):
            raise WorkbenchError(f"robot.groups must be one or more of {', '.join(GROUP_NAMES)}, each once, not "
                                 f"{list(self.groups)}")
        if self.has("joints"):
            if not self.joints or len(set(map(short_joint, self.joints))) != len(self.joints):
                raise WorkbenchError(f"robot.joints must name one or more joints, each once, not {list(self.joints)}")
            bad = [f for f in self.joint_fields if f not in JOINT_FIELDS]
            if not self.joint_fields or bad or len(set(self.joint_fields)) != len(self.joint_fields):
                raise WorkbenchError(f"robot.joint_fields must be one or more of {', '.join(JOINT_FIELDS)}, each "
                                     f"once, not {list(self.joint_fields)}")
        if self.has("feet"):
            if self.feet_type.count("/") != 2 or not self.feet_field:
                raise WorkbenchError(f"robot.feet_type must be a message type (pkg/msg/Name) and robot.feet_field "
                                     f"a field of it, not {self.feet_type!r} and {self.feet_field!r}")
            if not self.feet or len(set(self.feet)) != len(self.feet):
                raise WorkbenchError(f"robot.feet must name one or more feet, each once, not {list(self.feet)}")


def short_joint(name: str) -> str:
    """A joint's name without a robot-name prefix (spot_ros2 publishes `spot/front_left_hip_x`)."""
    return name.split("/")[-1]


def _legs(prefixes: tuple[str, ...], joints: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(f"{p}{j}" for p in prefixes for j in joints)


SPOT = RobotDescription()
PRESETS: dict[str, RobotDescription] = {
    "spot": SPOT,
    # unitree_ros2: the URDF's joint names; LowState.foot_force (int16[4], FL FR RL RR) is the contact force
    "go2": RobotDescription("go2", _legs(("FL_", "FR_", "RL_", "RR_"), ("hip_joint", "thigh_joint", "calf_joint")),
                            feet_type="unitree_go/msg/LowState", feet_field="foot_force", body_frame="base"),
    # ANYbotics: hip abduction/adduction, hip and knee flexion/extension per leg; no feet topic assumed
    "anymal": RobotDescription("anymal", _legs(("LF_", "RF_", "LH_", "RH_"), ("HAA", "HFE", "KFE")),
                               groups=("inertial", "joints"), body_frame="base"),
    # Clearpath: four wheels, whose velocity and effort feel the ground (their positions only count turns)
    "jackal": RobotDescription("jackal", tuple(f"{w}_wheel" for w in ("front_left", "front_right", "rear_left",
                                                                       "rear_right")),
                               joint_fields=("velocity", "effort"), groups=("inertial", "joints"),
                               body_frame="base_link"),
}
DEFAULT_ROBOT = "spot"


def preset(name: str, where: object = None) -> RobotDescription:
    """The robot description of a preset name (`workbench.ingest.PRESETS`), or a one-line error."""
    try:
        return PRESETS[name]
    except KeyError:
        raise WorkbenchError(f"unknown robot preset {name!r}; choose one of {', '.join(PRESETS)} or give a TOML "
                             "file with a [robot] table", where) from None
