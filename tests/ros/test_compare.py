"""Recordings compared message by message: floats within the tolerance pass and are counted, a float beyond it,
a changed stamp or name, or a missing message is the one-line problem; camera frames (JPEG and raw) are compared by
their decoded pixels: other bytes of the same pixels, or a few pixels moved, pass and are counted, a frame shifted by
one pixel, another seed's or another lighting's frame is the problem."""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np
import pytest

from tests.ingest import logtools as lt
from workbench.ros.compare import FRAME_TOLERANCE, TOLERANCE, FrameTolerance, compare_recordings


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
    def later_stamp(msg):
        stamp = dataclasses.replace(msg.header.stamp, nanosec=msg.header.stamp.nanosec + 1)
        return dataclasses.replace(msg, header=dataclasses.replace(msg.header, stamp=stamp))

    cases = {"format": (lt.CAMERA, lambda m: dataclasses.replace(m, format="png"), ".format differs"),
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


def _jpeg(bgr: np.ndarray) -> np.ndarray:
    return np.frombuffer(cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 70])[1], np.uint8)  # the rig's quality


def _edit_frame(change, which=lambda k: k == 2, topic=lt.CAMERA) -> lt.Variant:
    """`change(pixels) -> pixels` for the chosen frames of `topic`: JPEG ones decoded and encoded again, raw ones
    (rows of `step` bytes, padding kept) edited in place."""
    def edit(msg):
        data = np.frombuffer(bytes(msg.data), np.uint8)
        if hasattr(msg, "format"):
            return dataclasses.replace(msg, data=_jpeg(change(cv2.imdecode(data, cv2.IMREAD_COLOR))))
        rows = data.reshape(msg.height, msg.step).copy()
        c = msg.step // msg.width
        rows[:, : msg.width * c] = change(rows[:, : msg.width * c].reshape(msg.height, msg.width, c)).reshape(
            msg.height, -1)
        return dataclasses.replace(msg, data=rows.ravel())
    return lt.edit_messages(topic, which, edit)


def test_other_jpeg_bytes_of_the_same_pixels_are_counted_not_refused(recording, tmp_path):
    def comment(msg):  # a COM segment after SOI: other bytes, the same pixels
        data = bytes(msg.data)
        return dataclasses.replace(msg, data=np.frombuffer(data[:2] + b"\xff\xfe\x00\x06wbnc" + data[2:], np.uint8))

    commented = lt.derive(recording, tmp_path / "comment.mcap", lt.edit_messages(lt.CAMERA, lambda k: k < 3, comment))
    for frames in (FRAME_TOLERANCE, FrameTolerance()):  # FrameTolerance(): the same pixels, nothing more
        cmp = compare_recordings(recording, commented, frames=frames)
        assert cmp.same, cmp.problem
        assert cmp.topics[lt.CAMERA].differing == 3 and cmp.topics[lt.CAMERA].max_pixel_mean == 0
        assert sum(d.differing for d in cmp.topics.values()) == 3
    # the ROS1 Spot driver's JPEG bytes in an rgb8 Image: decoded too
    spot = lt.jpeg_in_rgb8(new_topic="/spot/camera/frontleft/image")
    cmp = compare_recordings(spot(recording, tmp_path / "spot.mcap"), spot(commented, tmp_path / "spot_comment.mcap"),
                             frames=FrameTolerance())
    assert cmp.same and cmp.topics["/spot/camera/frontleft/image"].differing == 3, cmp.problem


@pytest.mark.parametrize("encoding, pad", [("mono8", 0), ("rgb8", 3)])
def test_raw_frames_within_the_frame_tolerance_pass_and_beyond_it_fail(recording, tmp_path, encoding, pad):
    raw = lt.derive(recording, tmp_path / "raw.mcap", lt.compressed_to_raw(encoding, pad=pad))
    topic = lt.CAMERA.removesuffix("/compressed")

    def moved(fraction: float, by: int, everywhere: int = 0):
        """`fraction` of the pixels (every 1/fraction-th, in every channel) `by` levels brighter, all `everywhere`."""
        def change(px):
            px = px.astype(np.int16) + everywhere
            flat = px.reshape(-1, px.shape[2])
            flat[:: round(1 / fraction)] += np.where(flat[:: round(1 / fraction)] > 127, -by, by)
            return np.clip(px, 0, 255).astype(np.uint8)
        return lt.derive(raw, tmp_path / f"{fraction}-{by}-{everywhere}.mcap", _edit_frame(change, topic=topic))

    within = compare_recordings(raw, moved(FRAME_TOLERANCE.pixels_off / 2, 5))
    assert within.same, within.problem
    frame = within.topics[topic]
    assert frame.differing == 1 and frame.max_pixels_off == pytest.approx(FRAME_TOLERANCE.pixels_off / 2, rel=0.02)
    assert 0 < frame.max_pixel_mean < FRAME_TOLERANCE.mean
    assert compare_recordings(raw, moved(0.05, 2)).same  # 5 % of the pixels, by the levels allowed: mean 0.1
    exactly = compare_recordings(raw, moved(FRAME_TOLERANCE.pixels_off / 2, 5), frames=FrameTolerance()).problem
    assert exactly is not None and f"({topic}): .data differs in pixels" in exactly
    beyond = {"pixels": (moved(FRAME_TOLERANCE.pixels_off * 2, 20), dataclasses.replace(FRAME_TOLERANCE, mean=255)),
              "mean": (moved(1e-3, 3, everywhere=1), dataclasses.replace(FRAME_TOLERANCE, pixels_off=1.0))}
    for case, (changed, only) in beyond.items():  # each bound on its own
        for frames in (FRAME_TOLERANCE, only):
            problem = compare_recordings(raw, changed, frames=frames).problem
            assert problem is not None and f"({topic}): .data differs in pixels: " in problem, (case, problem)


def test_a_rendering_change_is_beyond_the_frame_tolerance(recording, make_recording, tmp_path):
    """The frames shifted by one pixel, or another seed's or the night's frames in their place, fail in every
    frame (here: the first frame of each that differs)."""
    def frames_of(other):
        return [bytes(r[3].data) for r in lt.iter_messages(other) if r[0] == lt.CAMERA]

    def swapped(frames: list[bytes]) -> lt.Variant:
        k = iter(range(10**6))
        return lt.edit_messages(lt.CAMERA, lambda _: True, lambda m: dataclasses.replace(
            m, data=np.frombuffer(frames[next(k) % len(frames)], np.uint8)))

    changes = {"shift": _edit_frame(lambda px: np.roll(px, 1, axis=1), which=lambda k: True),
               "seed": swapped(frames_of(make_recording("grass", duration=2.0, seed=4))),
               "night": swapped(frames_of(make_recording("grass", duration=2.0, seed=3, lighting="night")))}
    for case, change in changes.items():
        changed = lt.derive(recording, tmp_path / f"{case}.mcap", change)
        problem = compare_recordings(recording, changed).problem
        assert problem is not None and problem.startswith("message ") and f"({lt.CAMERA}): .data differs in pixels: " \
            in problem, (case, problem)
