"""Ingest settings, with the paper's and the original code's values as defaults; a TOML file's tables (robot,
topics, sampling, features, camera_fallback, gaps) override them."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from ..config import from_dict, load_toml
from ..errors import WorkbenchError
from .features import FeatureConfig
from .robot import DEFAULT_ROBOT, SPOT, RobotDescription, preset


@dataclass(frozen=True)
class TopicMap:
    """Topic per role; empty means: a known default name, else the one topic of the right type."""

    camera: str = ""  # sensor_msgs/CompressedImage or sensor_msgs/Image
    camera_info: str = ""  # sensor_msgs/CameraInfo
    imu: str = ""  # sensor_msgs/Imu
    joints: str = ""  # sensor_msgs/JointState
    feet: str = ""  # the robot's feet_type (Spot: spot_msgs/FootStateArray; optional)
    odometry: str = ""  # nav_msgs/Odometry
    tf: str = ""  # tf2_msgs/TFMessage (optional)
    tf_static: str = ""  # tf2_msgs/TFMessage (optional)


@dataclass(frozen=True)
class SamplingConfig:
    """Where samples are taken along the path and which camera views of each are kept ([sampling])."""

    spacing_m: float = 0.1  # travelled distance between sample poses, m (the original code)
    n_views: int = 4  # V: views per sample from earlier camera frames (STERLING-style multi-view)
    patch_px: int = 64  # patch side, px (the paper)
    px_per_m: float = 150.0  # BEV resolution, px/m (the original code): 64 px = 0.4266 m
    max_empty_fraction: float = 0.02  # a view is kept only if at most this much of it is out of the image
    max_view_distance_m: float = 2.5  # farther views are too coarse to show the texture, m
    max_travel_back_m: float = 4.5  # look for views no farther back along the path, m (PATERN)
    max_yaw_change_deg: float = 90.0  # nor across a larger turn, degrees (PATERN)
    min_speed: float = 0.05  # poses slower than this are not sampled (standing still), m/s


@dataclass(frozen=True)
class CameraFallback:
    """Used, with a warning, only when /tf_static does not chain the body to the camera frame."""

    mount_x: float = 0.34  # camera ahead of the body origin, m (the paper's robot)
    mount_y: float = 0.0  # to the left, m
    mount_height: float = 0.733  # above the ground, m
    pitch_deg: float = 15.0  # pitched down, degrees


@dataclass(frozen=True)
class GapConfig:
    """How long a stream may fall silent before the windows it touches are dropped ([gaps])."""

    imu_s: float = 0.05  # an IMU gap longer than this drops the windows it touches, s
    slow_s: float = 0.25  # the same for joints and feet, s
    odometry_s: float = 0.5  # and for odometry (poses are interpolated across shorter gaps), s
    camera_s: float = 1.0  # a camera gap longer than this is reported, s


@dataclass(frozen=True)
class IngestConfig:
    """Every ingest setting: a `--topics` file's tables, and the robot."""

    robot: RobotDescription = SPOT  # whose log it is: joints, groups, feet, body frame ([robot], or --robot)
    topics: TopicMap = field(default_factory=TopicMap)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    features: FeatureConfig = field(default_factory=FeatureConfig)
    camera_fallback: CameraFallback = field(default_factory=CameraFallback)
    gaps: GapConfig = field(default_factory=GapConfig)
    ground_z: float = 0.0  # height of the ground in the odometry frame, m (Spot's odom: ground at 0)

    def validate(self) -> None:
        """A one-line error naming the setting by its TOML path, for settings no log can be ingested with."""
        self.robot.validate()
        s, f = self.sampling, self.features
        checks: list[tuple[str, object, bool, str]] = [  # (setting, value, acceptable, what it must be)
            ("sampling.spacing_m", s.spacing_m, s.spacing_m >= 0.01, "at least 0.01 m"),
            ("sampling.n_views", s.n_views, 1 <= s.n_views <= 64, "1-64"),
            ("sampling.patch_px", s.patch_px, 8 <= s.patch_px <= 512, "8-512"),
            ("sampling.px_per_m", s.px_per_m, s.px_per_m > 0, "positive"),
            ("sampling.max_empty_fraction", s.max_empty_fraction, 0 <= s.max_empty_fraction < 1, "in [0, 1)"),
            ("sampling.max_view_distance_m", s.max_view_distance_m, s.max_view_distance_m > 0, "positive"),
            ("sampling.max_travel_back_m", s.max_travel_back_m, s.max_travel_back_m > 0, "positive"),
            ("features.window_s", f.window_s, f.window_s > 0, "positive"),
            ("features.inertial_rate_hz", f.inertial_rate_hz, f.inertial_rate_hz > 0, "positive"),
            ("features.slow_rate_hz", f.slow_rate_hz, f.slow_rate_hz > 0, "positive"),
        ]
        for name, bands, rate in (("inertial", f.inertial_bands, f.inertial_rate_hz),
                                  ("slow", f.slow_bands, f.slow_rate_hz)):
            checks += [
                (f"features.{name}_bands", bands, all(b > 0 for b in bands), "positive"),
                (f"features.{name}_bands", bands, list(bands) == sorted(set(bands)) and len(bands) >= 2,
                 "increasing, at least two edges"),
                (f"features.{name}_bands", bands, max(bands, default=0) <= rate / 2,
                 f"below the Nyquist frequency of features.{name}_rate_hz ({rate / 2:g} Hz)"),
            ]
        for name, value, ok, rule in checks:
            if not ok:
                raise WorkbenchError(f"{name} must be {rule}, not {_show(value)}")


def _show(value: object) -> str:
    """A setting's value as the TOML file spells it: -1, 0.5, [0.5, 1.5]."""
    if isinstance(value, tuple | list):
        return "[" + ", ".join(map(_show, value)) + "]"
    return f"{value:g}" if isinstance(value, float) else repr(value) if isinstance(value, str) else str(value)


def load_ingest_config(topics: str | None = None, robot: str | None = None) -> IngestConfig:
    """The ingest settings of a topics file and a robot, as `workbench ingest --topics --robot` reads them.

    A [robot] table may start from a preset (`preset = "go2"`) and change what differs; without one the robot
    is Spot.

    Args:
        topics: a TOML file of `[topics]` (role = topic name) and the other tables of `IngestConfig`.
        robot: a preset name (`workbench.ingest.PRESETS`), or a TOML file whose [robot] table replaces the topics
            file's.

    Returns:
        The settings, validated.

    Raises:
        WorkbenchError: naming the file and the setting that is wrong.
    """
    data = load_toml(topics) if topics else {}
    table, source = data.pop("robot", None), topics
    if robot is not None:
        if robot.endswith(".toml"):
            table, source = load_toml(robot).get("robot"), robot
            if not isinstance(table, dict):
                raise WorkbenchError("no [robot] table", robot)
        else:
            table, source = {"preset": robot}, None
    try:
        description = robot_description(table)
        description.validate()
    except WorkbenchError as e:
        if e.path is not None:
            raise
        raise WorkbenchError(str(e), source) from None
    try:
        config = from_dict(IngestConfig, data, dataclasses.replace(IngestConfig(), robot=description))
        config.validate()
    except WorkbenchError as e:
        if e.path is not None:
            raise
        raise WorkbenchError(str(e), topics) from None
    return config


def robot_description(table: dict | None) -> RobotDescription:
    """A [robot] table's description: its preset (default spot) with the table's other keys in their place."""
    if table is None:
        return SPOT
    if not isinstance(table, dict):
        raise WorkbenchError("setting 'robot' must be a table")
    rest = dict(table)
    name = rest.pop("preset", DEFAULT_ROBOT)
    if not isinstance(name, str):
        raise WorkbenchError("setting 'robot.preset' must be a preset's name")
    return from_dict(RobotDescription, rest, preset(name), "robot.")
