"""Recordings compared message by message: floats within the tolerance pass and are counted, a float beyond it,
a changed frame byte, stamp or name, or a missing message is the one-line problem."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.ingest import logtools as lt
from workbench.ros.compare import TOLERANCE, compare_recordings


@pytest.fixture(scope="module")
def recording(make_recording):
    return make_recording("grass", duration=2.0, seed=3)


def _nudge_joint(delta: float) -> lt.Variant:
    """The 5th JointState's first position moved by `delta` * (1 + |position|)."""
    def change(msg):
        pos = np.array(msg.position, float)
        pos[0] += delta * (1 + abs(pos[0]))
        return dataclasses.replace(msg, position=pos)
    return lt.edit_messages(lt.JOINTS, lambda k: k == 5, change)


def test_a_recording_against_its_copy_is_the_same(recording, tmp_path):
    copy = lt.derive(recording, tmp_path / "copy.mcap", lt.Variant(lambda *rec: [rec]))  # rewritten, other bytes
    cmp = compare_recordings(recording, copy)
    assert cmp.same, cmp.problem
    assert cmp.topics[lt.JOINTS].messages == 49 and cmp.topics[lt.IMU].messages == 401  # 24 and 200 Hz for 2 s
    assert all(d.differing == 0 and d.max_abs == 0 for d in cmp.topics.values())


def test_floats_within_the_tolerance_are_counted_not_refused(recording, tmp_path):
    cmp = compare_recordings(recording, _nudge_joint(TOLERANCE / 4)(recording, tmp_path / "near.mcap"))
    assert cmp.same, cmp.problem
    joints = cmp.topics[lt.JOINTS]
    # the nudge, to the precision of a difference of two floats near 1 (1e-16 in 2.5e-11)
    assert joints.differing == 1 and joints.max_scaled == pytest.approx(TOLERANCE / 4, rel=1e-4)
    assert sum(d.differing for d in cmp.topics.values()) == 1


def test_a_float_beyond_the_tolerance_is_the_problem(recording, tmp_path):
    far = _nudge_joint(1e-6)(recording, tmp_path / "far.mcap")
    problem = compare_recordings(recording, far).problem
    assert problem is not None and problem.startswith("message ") and f"({lt.JOINTS}): .position differs by" in problem
    assert "beyond 1e-10 x (1 + |value|)" in problem
    assert compare_recordings(recording, far, tolerance=1e-5).same  # a looser tolerance takes it


def test_exact_fields_allow_no_difference(recording, tmp_path):
    def flip_pixel(msg):
        data = np.array(msg.data, np.uint8)
        data[len(data) // 2] ^= 1
        return dataclasses.replace(msg, data=data)

    def later_stamp(msg):
        stamp = dataclasses.replace(msg.header.stamp, nanosec=msg.header.stamp.nanosec + 1)
        return dataclasses.replace(msg, header=dataclasses.replace(msg.header, stamp=stamp))

    cases = {"frame": (lt.CAMERA, flip_pixel, ".data differs"),
             "stamp": (lt.IMU, later_stamp, ".header.stamp.nanosec differs"),
             "name": (lt.JOINTS, lambda m: dataclasses.replace(m, name=["x", *m.name[1:]]), ".name[0] differs")}
    for case, (topic, change, expected) in cases.items():
        changed = lt.derive(recording, tmp_path / f"{case}.mcap", lt.edit_messages(topic, lambda k: k == 2, change))
        problem = compare_recordings(recording, changed).problem
        assert problem is not None and f"({topic}): {expected}" in problem, (case, problem)
    dropped = lt.derive(recording, tmp_path / "dropped.mcap", lt.drop_topic(lt.ODOM))
    problem = compare_recordings(recording, dropped).problem
    assert problem is not None and f"({lt.ODOM}): nav_msgs/msg/Odometry at" in problem


def test_nan_equals_nan_only(recording, tmp_path):
    with_nan = lt.imu_with_nan(3)(recording, tmp_path / "nan.mcap")
    problem = compare_recordings(recording, with_nan).problem
    assert problem is not None and f"({lt.IMU}): .angular_velocity.x differs by nan" in problem
    assert compare_recordings(with_nan, lt.imu_with_nan(3)(recording, tmp_path / "nan2.mcap")).same
