"""Run a scenario: path, world, proprioception and camera frames, written as a Spot-like ROS recording in one of the
profiles of `workbench.ros.topics` (the paper's robot, or a plain spot_ros2 robot)."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from .. import __version__
from ..errors import WorkbenchError
from ..geometry import matrix_to_quat, planar_pose
from ..ingest.robot import preset as robot_preset
from ..ros.build import stamp
from ..ros.topics import DEFAULT_PROFILE, PROFILES, TopicNames, topic_names
from ..ros.writer import Attachment, RecordingWriter
from ..signal import anti_alias
from . import robot
from .camera import CameraRig, Renderer, lighting
from .feet import SIGNALS as FEET_SIGNALS
from .feet import foot_force, spot_feet, unitree_lowstate
from .proprio import ProprioSignals, simulate_proprio
from .scenarios import Scenario
from .scenarios import scenario as get_scenario
from .terrains import physics, varied
from .wheels import WheelSignals, simulate_wheels
from .world import World, build_world

START_NS = 1_700_000_000 * 10**9  # recordings start at a fixed epoch so that bytes are reproducible


@dataclass(frozen=True)
class Rates:
    """Publishing rate of each sensor stream, Hz."""

    camera: float = 15.0  # Hz, the paper's Kinect stream
    imu: float = 200.0  # Hz, VectorNav VN100
    joints: float = 24.0  # Hz, Spot driver
    feet: float = 24.0  # Hz, Spot driver
    odom: float = 20.0  # Hz, Spot driver (also /tf)


# Transport latency between capture (header stamp) and logging, s: the log time lags the stamp.
LATENCY = {"camera": 0.035, "imu": 0.002, "joints": 0.006, "feet": 0.008, "odom": 0.005}


# Each profile's camera and body where they are not Spot's (the dataclasses' defaults): Go2's head camera sits low
# on a low body and steps quicker; a Jackal carries its camera on a mast over a body that does not bob.
BODIES = {
    "go2": (CameraRig(mount_x=0.30, mount_height=0.45, pitch_deg=20.0),
            robot.RobotConfig(body_height=0.30, stride_hz_base=2.2, stride_hz_per_mps=0.5)),
    "jackal": (CameraRig(mount_x=0.18, mount_height=0.55, pitch_deg=18.0), robot.RobotConfig(body_height=0.18)),
}


@dataclass(frozen=True)
class SimConfig:
    """Everything a simulated recording is made from (`workbench simulate`, its `--config` file)."""

    scenario: str  # a name from `workbench simulate --list`
    duration: float | None = None  # seconds; None: the scenario's default
    seed: int = 0  # every random choice derives from it
    lighting: str = "day"  # day | overcast | night
    shadows: bool | None = None  # tree shadows; None: the scenario's default
    format: str = "mcap"  # mcap (ROS2 CDR) | mcap-ros1 | bag (ROS1)
    # What is recorded, named and typed as which drivers publish it (workbench.ros.topics.PROFILES): paper (the ROS1
    # Spot driver, a VectorNav IMU, a JPEG front camera) | spot_ros2 (ROS2 only: /spot/ topics, spot/ frames, a raw
    # mono8 front-left camera, feet without terrain, no IMU) | go2 (ROS2 only: Unitree names, foot forces in
    # /lowstate) | jackal (four wheels, no feet). SimConfig.for_profile also gives the robot's camera and body.
    profile: str = DEFAULT_PROFILE
    world_res: float = 0.01  # ground cell size of labels and texture, m (≤ 2 cm)
    rig: CameraRig = field(default_factory=CameraRig)
    robot: robot.RobotConfig = field(default_factory=robot.RobotConfig)
    rates: Rates = field(default_factory=Rates)
    topics: TopicNames = field(default_factory=TopicNames)  # topic names; empty ones are the profile's

    def validate(self) -> None:
        """A WorkbenchError naming the first setting no recording can be made with."""
        get_scenario(self.scenario)
        lighting(self.lighting)
        if self.duration is not None and not 0 < self.duration <= 3600:
            raise WorkbenchError(f"duration must be between 0 and 3600 s, not {self.duration:g}")
        if self.seed < 0:
            raise WorkbenchError(f"seed must be non-negative, not {self.seed}")
        if self.profile not in PROFILES:
            raise WorkbenchError(f"unknown profile {self.profile!r}; choose one of {', '.join(PROFILES)}")
        if (2 if self.format == "mcap" else 1) not in PROFILES[self.profile].ros_versions:
            raise WorkbenchError(f"profile {self.profile} is ROS2 only: format must be mcap, not {self.format}")
        self.rig.validate()

    @classmethod
    def for_profile(cls, scenario: str, profile: str = DEFAULT_PROFILE, **settings) -> SimConfig:
        """The configuration of `scenario` recorded in `profile`, with that robot's camera and body (BODIES)."""
        rig, body = BODIES.get(profile, (CameraRig(), robot.RobotConfig()))
        return cls(scenario, profile=profile, **{"rig": rig, "robot": body, **settings})

    def recorded_topics(self) -> TopicNames:
        """The names this configuration records under: the profile's, with the non-empty `topics` in their place."""
        return topic_names(PROFILES[self.profile], self.topics)


@dataclass
class Simulation:
    """Everything the recording is made from, before it is written; tests use it as ground truth."""

    config: SimConfig
    scenario: Scenario
    world: World
    trajectory: robot.Trajectory
    duration: float


def plan(config: SimConfig, textured: bool = True) -> Simulation:
    """The trajectory and world of a simulation, without rendering or writing anything."""
    config.validate()
    sc = get_scenario(config.scenario)
    rng_path, rng_world = _rngs(config.seed)[:2]
    duration = float(config.duration if config.duration is not None else sc.duration)
    if sc.route:
        traj = robot.follow(np.array(sc.route), config.robot, rng_path, max_duration=duration)
    else:
        traj = robot.wander(duration, sc.start, config.robot, rng_path)
    duration = float(traj.t[-1])
    margin = config.rig.max_range + 1.0
    xs = list(traj.x) + [p[0] for r in sc.regions for p in r.points]
    ys = list(traj.y) + [p[1] for r in sc.regions for p in r.points]
    bounds = (min(xs) - margin, min(ys) - margin, max(xs) + margin, max(ys) + margin)
    shadows = sc.shadows if config.shadows is None else config.shadows
    strength = lighting(config.lighting).shadow_strength if shadows else 0.0
    world = build_world(sc.background, sc.regions, bounds, config.world_res, rng_world,
                        strength, sc.obstacles, textured)
    return Simulation(config, sc, world, traj, duration)


def _rngs(seed: int) -> list[np.random.Generator]:
    """Independent streams for path, world, proprioception, camera and clocks: changing one leaves the rest."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(5)]


def proprioception(sim: Simulation) -> ProprioSignals | WheelSignals:
    """The robot's proprioceptive signals on the simulation clock, as `simulate` records them: a legged robot's or
    a wheeled one's, as its profile says."""
    rng = _rngs(sim.config.seed)[2]
    table = [varied(physics(name), rng) for name in sim.world.terrains]
    labels = sim.world.label_at(sim.trajectory.x, sim.trajectory.y)
    model = simulate_wheels if PROFILES[sim.config.profile].locomotion == "wheels" else simulate_proprio
    return model(sim.trajectory, labels, table, sim.config.robot.master_rate_hz, rng)


def _sample_times(rate: float, duration: float, rng: np.random.Generator) -> np.ndarray:
    """Capture times: the nominal clock with sub-millisecond jitter, so strictly increasing."""
    n = int(np.floor(duration * rate)) + 1
    return np.arange(n) / rate + rng.uniform(-0.0004, 0.0004, n)


def simulate(config: SimConfig, out: str | Path, progress: Callable[[float], None] | None = None,
             sim: Simulation | None = None) -> Path:
    """Write the recording of `config` to `out` (atomically); `progress` gets the fraction done.

    `sim` is `plan(config)`, given when the caller planned already (or altered the world, as tests do)."""
    sim = sim if sim is not None else plan(config)
    _, _, _, rng_cam, rng_time = _rngs(config.seed)
    traj, world, rig, rates = sim.trajectory, sim.world, config.rig, config.rates
    profile = PROFILES[config.profile]
    topics, f = config.recorded_topics(), profile.frames
    rate = config.robot.master_rate_hz
    sig = proprioception(sim)

    times = {k: _sample_times(getattr(rates, k), sim.duration, rng_time) for k in LATENCY}
    renderer = Renderer(world, rig, lighting(config.lighting), config.robot.body_height, times["camera"], rng_cam)
    events = np.concatenate([
        np.stack([np.rint((times[k] + LATENCY[k]) * 1e9), np.full(len(times[k]), i), np.arange(len(times[k]))], 1)
        for i, k in enumerate(LATENCY)
    ]).astype(np.int64)
    events = events[np.lexsort((events[:, 2], events[:, 1], events[:, 0]))]
    kinds = list(LATENCY)

    def interp(key: str, arr: np.ndarray) -> np.ndarray:
        flat = arr.reshape(len(arr), -1)
        sensor_rate = getattr(rates, key)
        if sensor_rate < rate and key != "odom" and key != "camera":
            flat = anti_alias(flat, rate, sensor_rate)  # a driver filters before it decimates
        return np.stack([np.interp(times[key], traj.t, flat[:, j]) for j in range(flat.shape[1])], 1)

    def nearest(key: str, arr: np.ndarray) -> np.ndarray:
        return arr[np.clip(np.rint(times[key] * rate).astype(int), 0, len(arr) - 1)]

    unwrapped = np.unwrap(traj.yaw)
    pose = {k: (interp(k, traj.x[:, None])[:, 0], interp(k, traj.y[:, None])[:, 0], interp(k, unwrapped[:, None])[:, 0])
            for k in ("camera", "odom")}
    speed_cam = interp("camera", traj.speed[:, None])[:, 0]
    imu = (interp("imu", sig.ang_vel), interp("imu", sig.lin_acc), interp("imu", sig.orientation))
    joints = (interp("joints", sig.joint_pos), interp("joints", sig.joint_vel), interp("joints", sig.joint_effort))
    feet: dict[str, np.ndarray] = {}
    if isinstance(sig, ProprioSignals):  # legs: feet (a wheeled robot has none)
        signals = {"foot_force": foot_force(sig)} if profile.feet == "unitree" else {}
        for name in FEET_SIGNALS.get(profile.feet, ()):
            value = signals[name] if name in signals else getattr(sig, name)
            feet[name] = (nearest if name == "contact" else interp)("feet", value)
    if profile.feet == "unitree":  # LowState carries the IMU and the motors too, at the feet's clock
        lowstate_imu = tuple(interp("feet", x) for x in (sig.ang_vel, sig.lin_acc, sig.orientation))
        lowstate_joints = tuple(interp("feet", x) for x in (sig.joint_pos, sig.joint_vel, sig.joint_effort))
    odom_twist = (interp("odom", traj.speed[:, None])[:, 0], interp("odom", traj.yaw_rate[:, None])[:, 0])
    cam = renderer.camera
    joint_names = [profile.joint_prefix + n for n in robot_preset(profile.robot).joints]

    out = Path(out)
    with RecordingWriter(out, config.format, spot_msgs=profile.spot_msgs) as writer:
        writer.add_metadata("workbench.simulation", _sim_metadata(sim))
        labels_png = cv2.imencode(".png", world.labels)[1].tobytes()
        writer.add_metadata("workbench.terrain_layout", _layout_metadata(sim, labels_png))
        writer.add_attachment(Attachment("terrain_labels.png", "image/png", labels_png))
        t_static, t_link = START_NS, rig.t_body_link(config.robot.body_height)
        mounts = [_tf(t_static, f.body, f.camera_link, t_link),
                  _tf(t_static, f.camera_link, f.camera_optical,
                      np.linalg.inv(t_link) @ rig.t_body_optical(config.robot.body_height))]
        if profile.imu:
            mounts.append(_tf(t_static, f.body, f.imu, np.eye(4)))
        writer.write(topics.tf_static, "tf2_msgs/msg/TFMessage", t_static, {"transforms": mounts})
        n_cam = len(times["camera"])
        for log_ns, kind_id, i in events:
            kind = kinds[kind_id]
            t_ns = START_NS + int(round(times[kind][i] * 1e9))
            log_ns = START_NS + int(log_ns)
            if kind == "camera":
                x, y, yaw = (p[i] for p in pose["camera"])
                bgr = renderer.render(i, x, y, yaw, speed_cam[i])
                header = {"stamp": stamp(t_ns), "frame_id": f.camera_optical}
                image_type, image = _image(profile.camera_encoding, renderer, bgr, header)
                writer.write(topics.camera, image_type, log_ns, image)
                writer.write(topics.camera_info, "sensor_msgs/msg/CameraInfo", log_ns, {
                    "header": header, "height": cam.height, "width": cam.width, "distortion_model": "plumb_bob",
                    "d": [0.0] * 5, "k": cam.k.ravel(), "r": np.eye(3).ravel(),
                    "p": np.column_stack([cam.k, np.zeros(3)]).ravel()})
                if progress is not None and (i % 15 == 0 or i == n_cam - 1):
                    progress((i + 1) / n_cam)
            elif kind == "imu":
                if not profile.imu:
                    continue  # its clock is drawn all the same, so every other stream matches the paper profile's
                w, a, q = (s[i] for s in imu)
                writer.write(topics.imu, "sensor_msgs/msg/Imu", log_ns, {
                    "header": {"stamp": stamp(t_ns), "frame_id": f.imu},
                    "orientation": dict(zip("xyzw", q)), "angular_velocity": dict(zip("xyz", w)),
                    "linear_acceleration": dict(zip("xyz", a)),
                    "orientation_covariance": np.diag([1e-4] * 3).ravel(),
                    "angular_velocity_covariance": np.diag([2.5e-5] * 3).ravel(),
                    "linear_acceleration_covariance": np.diag([1.6e-3] * 3).ravel()})
            elif kind == "joints":
                writer.write(topics.joints, "sensor_msgs/msg/JointState", log_ns, {
                    "header": {"stamp": stamp(t_ns), "frame_id": f.body}, "name": joint_names,
                    "position": joints[0][i], "velocity": joints[1][i], "effort": joints[2][i]})
            elif kind == "feet":
                if profile.feet == "spot":
                    writer.write(topics.feet, "spot_msgs/msg/FootStateArray", log_ns, spot_feet(feet, i, f.odom))
                elif profile.feet == "unitree":
                    writer.write(topics.feet, "unitree_go/msg/LowState", log_ns, unitree_lowstate(
                        feet["foot_force"][i], tuple(s[i] for s in lowstate_imu),
                        tuple(s[i] for s in lowstate_joints), times["feet"][i]))
            else:
                x, y, yaw = (p[i] for p in pose["odom"])
                t_body = planar_pose(x, y, yaw, config.robot.body_height)
                tf = _tf(t_ns, f.odom, f.body, t_body)
                writer.write(topics.odom, "nav_msgs/msg/Odometry", log_ns, {
                    "header": tf["header"], "child_frame_id": f.body,
                    "pose": {"pose": {"position": tf["transform"]["translation"],
                                      "orientation": tf["transform"]["rotation"]},
                             "covariance": np.diag([1e-3] * 6).ravel()},
                    "twist": {"twist": {"linear": {"x": odom_twist[0][i]}, "angular": {"z": odom_twist[1][i]}},
                              "covariance": np.diag([1e-3] * 6).ravel()}})
                writer.write(topics.tf, "tf2_msgs/msg/TFMessage", log_ns, {"transforms": [tf]})
    return out


def _image(encoding: str, renderer: Renderer, bgr: np.ndarray, header: dict) -> tuple[str, dict]:
    """(type, value) of a camera frame: a JPEG CompressedImage, or a raw mono8 Image (spot_ros2's body cameras)."""
    if encoding == "jpeg":
        return "sensor_msgs/msg/CompressedImage", {"header": header, "format": "jpeg",
                                                   "data": np.frombuffer(renderer.encode(bgr), np.uint8)}
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    return "sensor_msgs/msg/Image", {"header": header, "height": grey.shape[0], "width": grey.shape[1],
                                     "encoding": "mono8", "is_bigendian": 0, "step": grey.shape[1],
                                     "data": grey.ravel()}


def _tf(t_ns: int, parent: str, child: str, t: np.ndarray) -> dict:
    return {"header": {"stamp": stamp(t_ns), "frame_id": parent}, "child_frame_id": child,
            "transform": {"translation": dict(zip("xyz", t[:3, 3])),
                          "rotation": dict(zip("xyzw", matrix_to_quat(t[:3, :3])))}}


def _sim_metadata(sim: Simulation) -> dict[str, str]:
    c = sim.config
    return {
        "scenario": c.scenario, "seed": str(c.seed), "lighting": c.lighting,
        "shadows": str(sim.scenario.shadows if c.shadows is None else c.shadows).lower(),
        "duration_s": f"{sim.duration:.3f}", "format": c.format, "profile": c.profile,
        "workbench_version": __version__,
        "start_time_ns": str(START_NS),
        "camera_rig": json.dumps(asdict(c.rig), sort_keys=True), "robot": json.dumps(asdict(c.robot), sort_keys=True),
        "rates": json.dumps(asdict(c.rates), sort_keys=True),
    }


def _layout_metadata(sim: Simulation, labels_png: bytes) -> dict[str, str]:
    w, sc = sim.world, sim.scenario
    return {
        "terrains": json.dumps(list(w.terrains)), "origin_x": repr(float(w.origin[0])),
        "origin_y": repr(float(w.origin[1])),
        "resolution_m": repr(float(w.res)), "width": str(w.labels.shape[1]), "height": str(w.labels.shape[0]),
        "background": sc.background, "regions": json.dumps([asdict(r) for r in sc.regions]),
        "goal": json.dumps(sc.goal), "obstacles": json.dumps(sc.obstacles),
        "labels_attachment": "terrain_labels.png", "labels_sha256": hashlib.sha256(labels_png).hexdigest(),
    }
