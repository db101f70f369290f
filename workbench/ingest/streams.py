"""Pass one over a recording: every stream but the camera pixels, as time-sorted numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import WorkbenchError
from ..geometry import quat_to_matrix, transform, yaw_of
from ..ros.reader import Recording, stamp_ns
from ..ros.reader import field as msg_field
from .robot import PRESETS, SPOT, RobotDescription, short_joint
from .topics import Roles
from .wire import FrameReader, ImuReader


@dataclass
class Series:
    """One stream: capture times (ns, strictly increasing) and values (n, C)."""

    t: np.ndarray
    v: np.ndarray


@dataclass
class CameraInfo:
    width: int
    height: int
    k: np.ndarray  # 3x3
    d: np.ndarray  # distortion coefficients
    model: str
    frame_id: str


@dataclass
class Streams:
    imu: Series | None  # ang_vel x, y; lin_acc z (None: the log has no IMU)
    joints: Series | None  # the robot's joint fields in its joint order (Spot: 12 positions, then 12 velocities)
    # The robot's feet channels (Spot: penetration mean per foot, contact fraction, slip speed; else the feet
    # field's value per foot and the contact fraction)
    feet: Series | None
    odom: Series  # x, y, z, yaw (unwrapped)
    camera_t: np.ndarray  # capture time of every camera frame, sorted (ns)
    camera_log_order: np.ndarray  # index into log order of each time-sorted camera frame
    camera_duplicate: np.ndarray  # True for a frame whose stamp an earlier one in the log has: dropped, never a view
    camera_frame: str
    camera_info: CameraInfo
    body_frame: str
    odom_frame: str
    static_tf: dict[str, tuple[str, np.ndarray]]  # child -> (parent, 4x4 parent_T_child)
    start_ns: int
    end_ns: int
    absent: dict[str, str] = field(default_factory=dict)  # feature group (inertial, feet) -> why it is absent
    notes: list[str] = field(default_factory=list)  # warnings for the report


class _Collector:
    """Appends (stamp, values) and packs them into arrays every few thousand: Python tuples of floats
    would cost ten times the memory of the arrays over a long log."""

    BLOCK = 4096

    def __init__(self, name: str):
        self.name, self.log_fallback = name, 0
        self.t: list[int] = []  # stamps since the last pack, ns
        self.v: list[Any] = []  # and their value tuples
        self._t_blocks: list[np.ndarray] = []
        self._v_blocks: list[np.ndarray] = []

    def add(self, header, log_ns: int, values) -> None:
        # a type without a header (FootStateArray): the log time is all there is
        self.add_stamped(log_ns if header is None else stamp_ns(header), log_ns, values)

    def add_stamped(self, t: int, log_ns: int, values) -> None:
        """`add` with the header's stamp `t` read already (0: none, the log time is used)."""
        if t == 0:
            t, self.log_fallback = log_ns, self.log_fallback + 1
        self.t.append(t)
        self.v.append(values)
        if len(self.t) >= self.BLOCK:
            self._pack()

    def _pack(self) -> None:
        if self.t:
            self._t_blocks.append(np.asarray(self.t, np.int64))
            self._v_blocks.append(np.asarray(self.v, np.float64).reshape(len(self.t), -1))
            self.t, self.v = [], []

    def __len__(self) -> int:
        return len(self.t) + sum(len(b) for b in self._t_blocks)

    def series(self, notes: list[str], width: int) -> Series:
        """Sorted by stamp, duplicates dropped (the first in log order kept), noting what was wrong."""
        t, log_index, duplicate = self.sorted_index(notes)
        v = np.concatenate(self._v_blocks) if self._v_blocks else np.zeros((0, width))
        return Series(t[~duplicate], v.reshape(-1, width)[log_index[~duplicate]])

    def sorted_index(self, notes: list[str]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(every stamp, sorted; the log-order index of each; True where a stamp repeats the one before it, which
        is dropped: of equal stamps the first in log order is kept), noting what was wrong."""
        self._pack()
        t = np.concatenate(self._t_blocks) if self._t_blocks else np.zeros(0, np.int64)
        if self.log_fallback:
            notes.append(f"{self.name}: {self.log_fallback} messages without header stamps; used their log times")
        order = np.argsort(t, kind="stable")  # stable: of equal stamps, the first in log order comes first
        if np.any(np.diff(order) < 0):
            notes.append(f"{self.name}: {int(np.sum(np.diff(t) < 0))} messages out of order; sorted by stamp")
        duplicate = np.concatenate([[False], np.diff(t[order]) == 0]) if len(t) else np.zeros(0, bool)
        if duplicate.any():
            notes.append(f"{self.name}: {int(duplicate.sum())} duplicate stamps dropped")
        return t[order], order, duplicate


def _joint_index(names, robot: RobotDescription) -> np.ndarray:
    short = [short_joint(n) for n in names]  # spot_ros2 prefixes joint names with the robot's name
    try:
        return np.array([short.index(short_joint(j)) for j in robot.joints])
    except ValueError:
        return np.zeros(0, int)


def _joint_values(msg: Any, robot: RobotDescription, known: dict[tuple[str, ...], np.ndarray]) -> np.ndarray | None:
    """The robot's joint fields of a JointState in its joint order (velocities NaN where the driver publishes
    none: differentiated from positions later), or None for a message without every joint. `known`: the joint
    order of each list of names met so far (a driver sends the same list in every message)."""
    names = tuple(msg.name)
    if (idx := known.get(names)) is None:
        if len(known) >= 64:  # a log whose every message names other joints: keep a few
            known.clear()
        idx = known[names] = _joint_index(names, robot)
    pos = np.asarray(msg.position, float)
    if idx.size == 0 or len(pos) < len(msg.name):
        return None
    out = []
    for name in robot.joint_fields:
        v = pos if name == "position" else np.asarray(getattr(msg, name), float)
        if len(v) == len(pos):
            out.append(v[idx])
        elif name == "velocity" and "position" in robot.joint_fields:
            out.append(np.full(len(idx), np.nan))
        else:
            return None
    return np.concatenate(out)


def _field(msg: Any, path: str) -> Any:
    for part in path.split("."):
        msg = getattr(msg, part)
    return msg


def has_foot_terrain(msg: Any, robot: RobotDescription = SPOT) -> bool:
    """Whether a feet message carries what the feet feature group is made of: every foot's terrain estimate
    (Spot's FootStateArray), or a value per foot in the robot's feet_field."""
    if not robot.spot_feet:
        try:
            return len(np.ravel(_field(msg, robot.feet_field))) == len(robot.feet)
        except (AttributeError, TypeError):
            return False
    states = list(msg.states)
    return len(states) == len(robot.feet) and all(hasattr(s, "terrain") for s in states)


def _feet_values(msg: Any, robot: RobotDescription) -> tuple[float, ...]:
    if not robot.spot_feet:
        v = np.ravel(np.asarray(_field(msg, robot.feet_field), float))
        return (*v, float(np.mean(v > robot.contact_threshold)))
    states = list(msg.states)  # as many as the robot has feet (has_foot_terrain), so at least one
    contact = [int(s.contact) == 1 for s in states]
    pen = [float(getattr(s.terrain, robot.feet_field)) for s in states]
    slip = [np.hypot(s.terrain.foot_slip_velocity_rt_frame.x, s.terrain.foot_slip_velocity_rt_frame.y)
            for s in states]
    n = sum(contact)  # counted in Python: the same values as numpy's sum and mean of the flags, at a tenth the cost
    slip_c = float(np.dot(slip, np.array(contact)) / max(n, 1))
    return (*pen, n / len(states), slip_c)


def read_streams(rec: Recording, roles: Roles, robot: RobotDescription = SPOT) -> Streams:
    imu, feet = _Collector(roles.imu or "imu"), _Collector(roles.feet or "feet")
    joints, odom = _Collector(roles.joints or "joints"), _Collector(roles.odometry)
    camera = _Collector(roles.camera)
    camera_frame, info = None, None
    static: dict[str, tuple[str, np.ndarray]] = {}
    body = odom_frame = None
    feet_missing = None if roles.feet else f"no {robot.feet_type.replace('/msg/', '/')} topic"
    bad_joints, seen_joints = 0, list[str]()
    topics = [t for t in (roles.imu, roles.joints, roles.feet, roles.odometry, roles.camera, roles.camera_info,
                          roles.tf_static, roles.tf) if t]
    joint_orders: dict[tuple[str, ...], np.ndarray] = {}
    imu_fields = ImuReader()  # the IMU's fields from its bytes where they read so
    frames = FrameReader() if roles.camera_type.endswith("CompressedImage") else None  # and the frames' stamps
    raw = [t for t in (roles.imu, roles.camera if frames is not None else "") if t]
    for m in rec.messages(topics, raw=raw):
        msg = m.msg
        if m.topic == roles.imu:
            if (imu_v := imu_fields(msg)) is None:
                continue  # does not decode: the reader has a warning for it
            imu.add_stamped(imu_v[0], m.log_time_ns, imu_v[1:])
        elif m.topic == roles.joints:
            values = _joint_values(msg, robot, joint_orders)
            if values is None:
                bad_joints += 1
                seen_joints = seen_joints or [short_joint(n) for n in msg.name]
                continue
            joints.add(msg.header, m.log_time_ns, values)
        elif m.topic == roles.feet:
            if not has_foot_terrain(msg, robot):
                feet_missing = feet_missing or (
                    "FootState carries no terrain estimate (e.g. spot_ros2)" if robot.spot_feet else
                    f"{robot.feet_field} does not hold one value per foot ({len(robot.feet)})")
                continue
            feet.add(getattr(msg, "header", None), m.log_time_ns, _feet_values(msg, robot))
        elif m.topic == roles.odometry:
            p, q = msg.pose.pose.position, msg.pose.pose.orientation
            body, odom_frame = body or msg.child_frame_id, odom_frame or msg.header.frame_id
            try:
                yaw = yaw_of(quat_to_matrix(q.x, q.y, q.z, q.w))
            except ValueError:  # a non-finite or zero orientation has no yaw: refused below with the other values
                yaw = np.nan
            odom.add(msg.header, m.log_time_ns, (p.x, p.y, p.z, yaw))
        elif m.topic == roles.camera:
            if frames is None:
                stamp, frame_id = stamp_ns(msg.header), msg.header.frame_id
            elif (frame := frames(msg)) is None:
                continue  # does not decode: the reader has a warning for it
            else:
                stamp, frame_id, _ = frame
            camera.add_stamped(stamp, m.log_time_ns, (0.0,))
            camera_frame = camera_frame or frame_id
        elif m.topic == roles.camera_info:
            if info is None:
                k = np.asarray(msg_field(msg, "k"), float).reshape(3, 3)
                info = CameraInfo(int(msg.width), int(msg.height), k, np.asarray(msg_field(msg, "d"), float),
                                  str(msg.distortion_model), msg.header.frame_id)
        elif m.topic in (roles.tf_static, roles.tf):
            for tf in msg.transforms:
                if m.topic == roles.tf and tf.child_frame_id == body:
                    continue  # odometry moves the body; only mounts are wanted here
                tr, q = tf.transform.translation, tf.transform.rotation
                try:
                    rot = quat_to_matrix(q.x, q.y, q.z, q.w)
                except ValueError:
                    raise WorkbenchError(f"{m.topic}: the transform to {tf.child_frame_id} has a NaN or zero "
                                         "rotation", rec.path) from None
                static.setdefault(tf.child_frame_id, (tf.header.frame_id, transform(rot, [tr.x, tr.y, tr.z])))
    notes: list[str] = []
    if bad_joints:
        fields = "" if robot.joint_fields == ("position",) else f" with {', '.join(robot.joint_fields)}"
        notes.append(f"{roles.joints}: {bad_joints} messages lack the {len(robot.joints)} joints of {robot.name}"
                     f"{fields}; skipped")
    if info is None or info.k[0, 0] <= 0:
        raise WorkbenchError(f"{roles.camera_info} carries no usable intrinsics", rec.path)
    n_joints = len(robot.joints)
    if roles.joints and bad_joints and not len(joints):  # another robot's joints: say whose are wanted
        shown = ", ".join(seen_joints[:6]) + (", ..." if len(seen_joints) > 6 else "")
        raise WorkbenchError(f"{roles.joints} has none of the {n_joints} joints of {robot.name} "
                             f"({', '.join(robot.joints[:3])}, ...) with {', '.join(robot.joint_fields)}; it names "
                             f"{shown or 'no joints'}: describe the robot with --robot (a preset: "
                             f"{', '.join(PRESETS)}) or a [robot] table", rec.path)
    joints_s = joints.series(notes, n_joints * len(robot.joint_fields)) if roles.joints else None
    odom_s = odom.series(notes, 4)
    imu_s = imu.series(notes, 3) if roles.imu else None
    feet_s = feet.series(notes, len(robot.feet_channels())) if len(feet) else None
    for name, s in (("imu", imu_s), ("joints", joints_s), ("odom", odom_s), ("feet", feet_s)):
        if s is not None and len(s.t) < 2:
            raise WorkbenchError(f"{name} topic has {len(s.t)} usable messages; cannot ingest", rec.path)
    start_ns, end_ns = rec.start_ns, rec.end_ns
    assert start_ns is not None and end_ns is not None  # the recording has messages: those just read
    if imu_s is not None and not np.isfinite(imu_s.v).all():
        bad = np.flatnonzero(~np.isfinite(imu_s.v).all(1))
        raise WorkbenchError(f"{roles.imu} has NaN or infinite values in {len(bad)} messages "
                             f"(first at {(imu_s.t[bad[0]] - start_ns) / 1e9:.2f} s)", rec.path)
    j = joints_s
    cols = {f: slice(k * n_joints, (k + 1) * n_joints) for k, f in enumerate(robot.joint_fields)}
    measured = [i for f, c in cols.items() if f != "velocity" for i in range(c.start, c.stop)]  # NaN: refused
    for name, v in (("joints", j.v[:, measured] if j is not None else np.zeros((0, 0))), ("odom", odom_s.v)):
        if not np.isfinite(v).all():
            what = "positions or orientations" if name == "odom" else " or ".join(
                f"{f}s" for f in robot.joint_fields if f != "velocity")
            raise WorkbenchError(f"{name} topic has NaN or infinite {what}", rec.path)
    if j is not None and "velocity" in cols and np.isnan(j.v[:, cols["velocity"]]).any():
        # drivers that publish no velocities: differentiate positions (_joint_values refuses them without)
        j.v[:, cols["velocity"]] = np.gradient(j.v[:, cols["position"]], j.t / 1e9, axis=0)
    odom_s.v[:, 3] = np.unwrap(odom_s.v[:, 3])
    # Every frame keeps its place and log-order index (the second pass and the review find frames by it);
    # duplicates are dropped by being marked, so that sampling never takes one as a view.
    cam_t, cam_log_index, cam_duplicate = camera.sorted_index(notes)
    absent = {"inertial": "no sensor_msgs/Imu topic"} if imu_s is None and robot.has("inertial") else {}
    if feet_s is None and robot.has("feet"):
        absent["feet"] = feet_missing or f"{roles.feet}: no usable messages"
    return Streams(imu_s, j, feet_s, odom_s, cam_t, cam_log_index, cam_duplicate, camera_frame or info.frame_id,
                   info, robot.body_frame or body or "body", odom_frame or "odom", static, int(start_ns),
                   int(end_ns), absent, notes)
