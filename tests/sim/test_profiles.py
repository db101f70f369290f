"""Recording profiles: `simulate --profile spot_ros2` writes spot_ros2's topics, types, frames and joint names, no
IMU and feet without terrain (read back through the workbench's reader), the same walk and feel as the paper
profile's recording of the same seed; the profile comes from --profile or the --config file and is recorded."""

from __future__ import annotations

import subprocess

import cv2
import numpy as np
import pytest

from tests.cli_helpers import one_line_error
from workbench.cli import main
from workbench.ros.reader import open_recording, stamp_ns
from workbench.ros.topics import SPOT_ROS1, SPOT_ROS2
from workbench.sim.camera import CameraRig
from workbench.sim.proprio import JOINT_NAMES
from workbench.sim.simulate import SimConfig, simulate

SMALL_RIG = CameraRig(width=160, height=120)  # the camera's size changes no other stream
EXPECTED_TOPICS = {
    "/spot/camera/frontleft/image": "sensor_msgs/msg/Image",
    "/spot/camera/frontleft/camera_info": "sensor_msgs/msg/CameraInfo",
    "/spot/joint_states": "sensor_msgs/msg/JointState",
    "/spot/status/feet": "spot_msgs/msg/FootStateArray",
    "/spot/odometry": "nav_msgs/msg/Odometry",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/tf_static": "tf2_msgs/msg/TFMessage",
}


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """The same walk (grass, seed 3, 2 s) recorded in the paper profile and, through the CLI, in spot_ros2's."""
    root = tmp_path_factory.mktemp("profiles")
    paper = simulate(SimConfig("grass", duration=2.0, seed=3, rig=SMALL_RIG), root / "paper.mcap")
    cfg = root / "small.toml"
    cfg.write_text(f"[rig]\nwidth = {SMALL_RIG.width}\nheight = {SMALL_RIG.height}\n")
    ros2 = root / "spot_ros2.mcap"
    assert main(["simulate", "grass", "--out", str(ros2), "--profile", "spot_ros2", "--duration", "2", "--seed", "3",
                 "--config", str(cfg), "--quiet"]) == 0
    return paper, ros2


def _by_topic(path, topic):
    with open_recording(path) as rec:
        return [m.msg for m in rec.messages([topic])]


def test_spot_ros2_topics_types_frames_and_no_imu(pair):
    _, path = pair
    with open_recording(path) as rec:
        topics = {t.name: t.msgtype for t in rec.topics}
        profile = rec.metadata["workbench.simulation"]["profile"]
    assert topics == EXPECTED_TOPICS, "spot_ros2's names and types, and no IMU"
    assert profile == "spot_ros2"

    images = _by_topic(path, SPOT_ROS2.camera)
    img = images[0]
    assert (img.encoding, int(img.width), int(img.height)) == ("mono8", SMALL_RIG.width, SMALL_RIG.height)
    assert int(img.step) == SMALL_RIG.width and len(bytes(img.data)) == SMALL_RIG.width * SMALL_RIG.height
    info = _by_topic(path, SPOT_ROS2.camera_info)[0]
    assert img.header.frame_id == info.header.frame_id == "spot/frontleft_fisheye"

    joints = _by_topic(path, SPOT_ROS2.joints)[0]
    assert list(joints.name) == [f"spot/{n}" for n in JOINT_NAMES]
    odom = _by_topic(path, SPOT_ROS2.odom)[0]
    assert (odom.header.frame_id, odom.child_frame_id) == ("spot/odom", "spot/body")
    tf = _by_topic(path, SPOT_ROS2.tf)[0].transforms[0]
    assert (tf.header.frame_id, tf.child_frame_id) == ("spot/odom", "spot/body")
    [static] = _by_topic(path, SPOT_ROS2.tf_static)
    assert {(t.header.frame_id, t.child_frame_id) for t in static.transforms} == {
        ("spot/body", "spot/frontleft"), ("spot/frontleft", "spot/frontleft_fisheye")}, "no IMU mount"

    feet = _by_topic(path, SPOT_ROS2.feet)[0]
    assert len(feet.states) == 4
    for s in feet.states:  # spot_ros2's FootState: position and contact, no terrain estimate
        assert int(s.contact) in (1, 2) and -0.7 < s.foot_position_rt_body.z < -0.3
        assert not hasattr(s, "terrain")


def test_spot_ros2_records_the_paper_profiles_walk(pair):
    paper, ros2 = pair

    def stamps(msgs):
        return np.array([stamp_ns(m.header) for m in msgs])

    a, b = _by_topic(paper, SPOT_ROS1.joints), _by_topic(ros2, SPOT_ROS2.joints)
    np.testing.assert_array_equal(stamps(a), stamps(b))
    np.testing.assert_array_equal([m.position for m in a], [m.position for m in b])
    np.testing.assert_array_equal([m.velocity for m in a], [m.velocity for m in b])
    a, b = _by_topic(paper, SPOT_ROS1.odom), _by_topic(ros2, SPOT_ROS2.odom)
    np.testing.assert_array_equal([(m.pose.pose.position.x, m.pose.pose.position.y) for m in a],
                                  [(m.pose.pose.position.x, m.pose.pose.position.y) for m in b])
    a, b = _by_topic(paper, SPOT_ROS1.feet), _by_topic(ros2, SPOT_ROS2.feet)
    assert len(a) == len(b) > 40
    assert [[int(s.contact) for s in m.states] for m in a] == [[int(s.contact) for s in m.states] for m in b]
    assert [m.states[0].foot_position_rt_body.x for m in a] == [m.states[0].foot_position_rt_body.x for m in b]

    jpeg, raw = _by_topic(paper, SPOT_ROS1.camera), _by_topic(ros2, SPOT_ROS2.camera)
    np.testing.assert_array_equal(stamps(jpeg), stamps(raw))
    for k in (0, len(raw) // 2, len(raw) - 1):  # the same frame: the grey of the JPEG, to its compression
        grey = cv2.cvtColor(cv2.imdecode(np.frombuffer(bytes(jpeg[k].data), np.uint8), cv2.IMREAD_COLOR),
                            cv2.COLOR_BGR2GRAY).astype(float)
        mono = np.frombuffer(bytes(raw[k].data), np.uint8).reshape(SMALL_RIG.height, SMALL_RIG.width)
        assert np.abs(mono - grey).mean() < 4.0


def test_profile_from_the_config_file_and_the_flag_winning_over_it(tmp_path):
    cfg = tmp_path / "sim.toml"
    cfg.write_text(f'profile = "spot_ros2"\n[rig]\nwidth = {SMALL_RIG.width}\nheight = {SMALL_RIG.height}\n')
    for name, flags, want in (("file", [], "spot_ros2"), ("flag", ["--profile", "paper"], "paper")):
        out = tmp_path / f"{name}.mcap"
        assert main(["simulate", "mud", "--out", str(out), "--duration", "1", "--config", str(cfg), *flags,
                     "--quiet"]) == 0
        with open_recording(out) as rec:
            assert rec.metadata["workbench.simulation"]["profile"] == want
            assert any(t.msgtype == "sensor_msgs/msg/Imu" for t in rec.topics) == (want == "paper")
    assert SimConfig("mud").profile == "paper", "the default profile is the paper's robot"


def _in_process(capsys, *argv) -> subprocess.CompletedProcess:
    """`workbench ARGV` run in this process (the same error path as a subprocess, without its start-up)."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return subprocess.CompletedProcess(argv, code, out, err)


def test_spot_ros2_profile_refuses_ros1_formats_and_unknown_profiles(tmp_path, capsys):
    for out, flags in (("x.bag", []), ("x.mcap", ["--format", "mcap-ros1"])):
        res = _in_process(capsys, "simulate", "mud", "--out", tmp_path / out, "--profile", "spot_ros2",
                          "--duration", "1", *flags, "--quiet")
        one_line_error(res, "profile spot_ros2", "ROS2", "mcap")
    cfg = tmp_path / "bad.toml"
    cfg.write_text('profile = "spot_ros3"\n')
    one_line_error(_in_process(capsys, "simulate", "mud", "--out", tmp_path / "y.mcap", "--config", cfg, "--quiet"),
                   "bad.toml", "spot_ros3", "spot_ros2")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"], "nothing written"
