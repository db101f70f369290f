"""Ingest settings, with the paper's and the original code's values as defaults; `--topics FILE.toml` fills them."""

from __future__ import annotations

from dataclasses import dataclass, field

from .features import FeatureConfig


@dataclass(frozen=True)
class TopicMap:
    """Topic per role; empty means: a known default name, else the one topic of the right type."""

    camera: str = ""  # sensor_msgs/CompressedImage or sensor_msgs/Image
    camera_info: str = ""  # sensor_msgs/CameraInfo
    imu: str = ""  # sensor_msgs/Imu
    joints: str = ""  # sensor_msgs/JointState
    feet: str = ""  # spot_msgs/FootStateArray (optional)
    odometry: str = ""  # nav_msgs/Odometry
    tf: str = ""  # tf2_msgs/TFMessage (optional)
    tf_static: str = ""  # tf2_msgs/TFMessage (optional)


@dataclass(frozen=True)
class SamplingConfig:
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
    imu_s: float = 0.05  # an IMU gap longer than this drops the windows it touches, s
    slow_s: float = 0.25  # the same for joints and feet, s
    odometry_s: float = 0.5  # and for odometry (poses are interpolated across shorter gaps), s
    camera_s: float = 1.0  # a camera gap longer than this is reported, s


@dataclass(frozen=True)
class IngestConfig:
    topics: TopicMap = field(default_factory=TopicMap)
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    features: FeatureConfig = field(default_factory=FeatureConfig)
    camera_fallback: CameraFallback = field(default_factory=CameraFallback)
    gaps: GapConfig = field(default_factory=GapConfig)
    ground_z: float = 0.0  # height of the ground in the odometry frame, m (Spot's odom: ground at 0)

    def validate(self) -> None:
        """A one-line error for settings no log can be ingested with."""
        from ..errors import WorkbenchError

        s, f = self.sampling, self.features
        checks = [(s.spacing_m >= 0.01, "sampling.spacing_m must be at least 0.01 m"),
                  (1 <= s.n_views <= 64, "sampling.n_views must be 1-64"),
                  (8 <= s.patch_px <= 512, "sampling.patch_px must be 8-512"),
                  (s.px_per_m > 0, "sampling.px_per_m must be positive"),
                  (0 <= s.max_empty_fraction < 1, "sampling.max_empty_fraction must be in [0, 1)"),
                  (s.max_view_distance_m > 0 and s.max_travel_back_m > 0, "sampling distances must be positive"),
                  (f.window_s > 0 and f.inertial_rate_hz > 0 and f.slow_rate_hz > 0,
                   "features.window_s and the rates must be positive"),
                  (all(b > 0 for b in f.inertial_bands + f.slow_bands), "feature bands must be positive"),
                  (list(f.inertial_bands) == sorted(set(f.inertial_bands)) and len(f.inertial_bands) >= 2
                   and list(f.slow_bands) == sorted(set(f.slow_bands)) and len(f.slow_bands) >= 2,
                   "feature bands must be increasing, at least two edges each"),
                  (max(f.inertial_bands) <= f.inertial_rate_hz / 2 and max(f.slow_bands) <= f.slow_rate_hz / 2,
                   "feature bands must stay below each rate's Nyquist frequency")]
        for ok, msg in checks:
            if not ok:
                raise WorkbenchError(msg)
