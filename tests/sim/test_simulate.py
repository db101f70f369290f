"""The simulator's recordings: readable by the standard libraries, reproducible, at nominal rates, geometrically exact."""

from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from workbench.geometry import PinholeCamera, planar_pose, project_points, quat_to_matrix, transform
from workbench.ros.reader import field, open_recording, stamp_ns
from workbench.ros.topics import SPOT_ROS1 as T
from workbench.sim.simulate import SimConfig, plan, simulate

NOMINAL = {T.camera: 15.0, T.camera_info: 15.0, T.imu: 200.0, T.joints: 24.0, T.feet: 24.0, T.odom: 20.0, T.tf: 20.0}


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("fmt", ["mcap", "mcap-ros1", "bag"])
def test_same_seed_same_bytes(tmp_path, make_recording, fmt):
    ext = ".bag" if fmt == "bag" else ".mcap"
    a, b = (tmp_path / f"{n}{ext}" for n in "ab")
    simulate(SimConfig("grass", duration=2.0, seed=3, format=fmt), a)
    simulate(SimConfig("grass", duration=2.0, seed=3, format=fmt), b)
    c = make_recording("grass", duration=2.0, seed=0, fmt=fmt)  # another seed: the walk the readers' tests read
    assert sha(a) == sha(b)
    assert sha(a) != sha(c)
    assert not list(tmp_path.glob(".*partial*")), "no temporary files left behind"


@pytest.mark.parametrize("fmt", ["mcap", "mcap-ros1", "bag"])
def test_rates_stamps_and_types(make_recording, fmt):
    rec = open_recording(make_recording("concrete", duration=6.0, fmt=fmt))
    topics = {t.name: t for t in rec.topics}
    assert topics[T.camera].msgtype == "sensor_msgs/msg/CompressedImage"
    assert topics[T.feet].msgtype == "spot_msgs/msg/FootStateArray"
    assert topics[T.imu].msgtype == "sensor_msgs/msg/Imu"
    assert topics[T.tf_static].count == 1
    stamps: dict[str, list[int]] = {k: [] for k in NOMINAL}
    for m in rec.messages(topics=[k for k in NOMINAL if k != T.feet]):
        if m.topic == T.tf:
            stamps[m.topic].append(stamp_ns(m.msg.transforms[0].header))
        else:
            stamps[m.topic].append(stamp_ns(m.msg.header))
    feet_times = [m.log_time_ns for m in rec.messages(topics=[T.feet])]  # FootStateArray has no header
    stamps[T.feet] = feet_times
    for topic, nominal in NOMINAL.items():
        s = np.array(stamps[topic])
        assert np.all(np.diff(s) > 0), f"{topic} stamps are not strictly increasing"
        rate = (len(s) - 1) / ((s[-1] - s[0]) / 1e9)
        assert abs(rate / nominal - 1) < 0.02, f"{topic}: {rate:.2f} Hz vs {nominal} Hz"


def test_standard_readers_accept_recordings(make_recording):
    from mcap.reader import make_reader
    from mcap_ros1.decoder import DecoderFactory as D1
    from mcap_ros2.decoder import DecoderFactory as D2
    from rosbags.highlevel import AnyReader

    from workbench.ros.typestore import typestore

    for fmt in ("mcap", "bag"):  # rosbags reads ROS2 MCAP and ROS1 bags (not ROS1-profile MCAP)
        path = make_recording("grass", duration=2.0, fmt=fmt)
        with AnyReader([path], default_typestore=typestore(2)) as reader:
            n = 0
            for conn, _, raw in reader.messages():
                msg = reader.deserialize(raw, conn.msgtype)
                n += 1
            assert n > 400 and msg is not None
    for fmt, factory in (("mcap", D2), ("mcap-ros1", D1)):
        with open(make_recording("grass", duration=2.0, fmt=fmt), "rb") as f:
            reader = make_reader(f, decoder_factories=[factory()])
            decoded = [d for _, _, _, d in reader.iter_decoded_messages(topics=[T.feet])]
            assert len(decoded) >= 48
            assert len(decoded[0].states) == 4
            assert decoded[0].states[0].terrain.ground_mu_est > 0


RERUN = shutil.which("rerun", path=str(Path(sys.executable).parent)) or shutil.which("rerun")


@pytest.mark.skipif(RERUN is None, reason="rerun CLI not installed")
def test_rerun_imports_ros2_mcap(make_recording, tmp_path):
    out = tmp_path / "x.rrd"
    res = subprocess.run([RERUN, "mcap", "convert", str(make_recording("grass", duration=2.0)), "-o", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr[-2000:]
    assert out.stat().st_size > 10_000


def test_metadata_records_scenario_seed_and_layout(make_recording):
    rec = open_recording(make_recording("env2", duration=3.0, seed=5, fmt="bag"))
    sim = rec.metadata["workbench.simulation"]
    assert (sim["scenario"], sim["seed"], sim["lighting"]) == ("env2", "5", "day")
    layout = rec.metadata["workbench.terrain_layout"]
    labels = cv2.imdecode(np.frombuffer(rec.attachments["terrain_labels.png"], np.uint8), cv2.IMREAD_UNCHANGED)
    assert labels.shape == (int(layout["height"]), int(layout["width"]))
    assert "pebble_pavement" in layout["terrains"]
    assert hashlib.sha256(rec.attachments["terrain_labels.png"]).hexdigest() == layout["labels_sha256"]


def _static_chain(rec, parent: str, child: str) -> np.ndarray:
    edges = {}
    for m in rec.messages(topics=[T.tf_static]):
        for tf in m.msg.transforms:
            tr, q = tf.transform.translation, tf.transform.rotation
            edges[tf.child_frame_id] = (tf.header.frame_id, transform(quat_to_matrix(q.x, q.y, q.z, q.w), [tr.x, tr.y, tr.z]))
    t, frame = np.eye(4), child
    while frame != parent:
        up, t_up = edges[frame]
        t, frame = t_up @ t, up
    return t


def test_marker_lands_where_calibration_predicts(tmp_path):
    """A red dot painted on the ground appears within 1 px of where camera_info + /tf_static + /odom put it."""
    config = SimConfig("concrete", duration=3.0, seed=11, lighting="overcast")
    sim = plan(config)
    traj, world = sim.trajectory, sim.world
    k_frame = 30  # 2 s in
    t_frame = k_frame / 15.0
    x, y, yaw = (float(v) for v in traj.at(t_frame))
    markers = [(2.0, 0.4), (1.4, -0.5), (3.0, -0.8)]  # ahead of the robot, in its frame
    world_pts = [(x + dx * np.cos(yaw) - dy * np.sin(yaw), y + dx * np.sin(yaw) + dy * np.cos(yaw)) for dx, dy in markers]
    for wx, wy in world_pts:
        col, row = (wx - world.origin[0]) / world.res, (wy - world.origin[1]) / world.res
        # A 5 cm red disc, placed to 1/16 cell so that rounding to the grid does not blur the check.
        cv2.circle(world.texture, (int(round(col * 16)), int(round(row * 16))), 40, (255, 0, 0), -1, cv2.LINE_AA, 4)
    out = simulate(config, tmp_path / "m.mcap", sim=sim)

    rec = open_recording(out)
    frames = [m for m in rec.messages(topics=[T.camera])]
    info = next(m.msg for m in rec.messages(topics=[T.camera_info]))
    cam = PinholeCamera.from_k(int(info.width), int(info.height), field(info, "k"))
    t_body_cam = _static_chain(rec, "body", frames[0].msg.header.frame_id)
    frame = frames[k_frame].msg
    t_img = stamp_ns(frame.header)
    odom = [(stamp_ns(m.msg.header), m.msg.pose.pose) for m in rec.messages(topics=[T.odom])]
    ts = np.array([o[0] for o in odom])
    j = int(np.searchsorted(ts, t_img))
    a = (t_img - ts[j - 1]) / (ts[j] - ts[j - 1])
    (p0, p1) = odom[j - 1][1], odom[j][1]
    yaw0 = np.arctan2(2 * p0.orientation.w * p0.orientation.z, 1 - 2 * p0.orientation.z**2)
    yaw1 = np.arctan2(2 * p1.orientation.w * p1.orientation.z, 1 - 2 * p1.orientation.z**2)
    pose = planar_pose(p0.position.x + a * (p1.position.x - p0.position.x),
                       p0.position.y + a * (p1.position.y - p0.position.y),
                       yaw0 + a * np.angle(np.exp(1j * (yaw1 - yaw0))), p0.position.z)
    predicted = project_points(cam, pose @ t_body_cam, np.array([[wx, wy, 0.0] for wx, wy in world_pts]))

    img = cv2.imdecode(np.frombuffer(bytes(frame.data), np.uint8), cv2.IMREAD_COLOR).astype(float)
    redness = np.clip(img[..., 2] - 0.5 * (img[..., 0] + img[..., 1]) - 12, 0, None)
    for u, v in predicted:
        assert 0 <= u < cam.width and 0 <= v < cam.height
        u0, v0 = int(round(u)), int(round(v))
        win = redness[v0 - 12 : v0 + 13, u0 - 12 : u0 + 13]
        assert win.sum() > 0, f"marker not found near its predicted pixel {(u, v)}; reddest pixel {np.unravel_index(redness.argmax(), redness.shape)}"
        vv, uu = np.mgrid[v0 - 12 : v0 + 13, u0 - 12 : u0 + 13]
        found = np.array([(uu * win).sum() / win.sum(), (vv * win).sum() / win.sum()])
        print(f"marker error {np.hypot(*(found - [u, v])):.3f} px")
        assert np.hypot(*(found - [u, v])) <= 1.0, f"marker at {found}, predicted {(u, v)}"


def test_lighting_changes_images_not_feel(tmp_path):
    day = plan(SimConfig("grass", duration=2.0, seed=1))
    night = plan(SimConfig("grass", duration=2.0, seed=1, lighting="night"))
    assert np.array_equal(day.trajectory.x, night.trajectory.x)
    a, b = tmp_path / "d.mcap", tmp_path / "n.mcap"
    simulate(SimConfig("grass", duration=2.0, seed=1), a)
    simulate(SimConfig("grass", duration=2.0, seed=1, lighting="night"), b)

    def mean_frame(p):
        rec = open_recording(p)
        imgs = [cv2.imdecode(np.frombuffer(bytes(m.msg.data), np.uint8), cv2.IMREAD_COLOR) for m in rec.messages([T.camera])]
        return np.mean(imgs, axis=0)

    d, n = mean_frame(a), mean_frame(b)
    assert n.mean() < 0.5 * d.mean(), "night is dark"
    lit = slice(380, 480)  # where the headlight lifts the ground above the noise floor
    assert n[lit, :, 0].mean() / n[lit, :, 2].mean() > 1.3 * d[lit, :, 0].mean() / d[lit, :, 2].mean(), "night is bluer"
    bottom, top = n[400:].mean(), n[200:240].mean()
    assert bottom > 1.5 * top, "the headlight lights the near ground"
