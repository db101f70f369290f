"""Two recordings compared message by message, through the project's readers: the same topics, types, log times and
counts, and in each message the same fields, everything but floats and camera pixels exactly (stamps, names,
counts, image formats, encodings and sizes), floats within a tolerance and camera frames by their decoded pixels
within another.

Why a tolerance: the simulator's proprioception goes through numpy's float64 exp, log and arctan (and OpenBLAS),
whose AVX-512 paths round otherwise than what a CPU without AVX-512 runs (numpy: the C library's), so a recording
regenerated on another CPU kind has other last bits in its IMU, joint, foot and odometry values (and other bytes).
Its camera frames are rendered with OpenCV's warps, whose SIMD kernels (x86-64: AVX2 and AVX-512 alike) round a few
pixels otherwise than its plain C++ ones (and, likely, its NEON ones on aarch64): a grey level or two before JPEG,
which can flip a quantised coefficient of an 8x8 block and so move a few pixels by up to ~20 levels after it.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from itertools import zip_longest
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from .reader import Message, open_recording

# |a - b| <= TOLERANCE * (1 + |a|) for every float. Regenerated with numpy, OpenBLAS and OpenCV held to AVX2 on an
# AVX-512 machine (scripts/narrow_simd.py), the eight sample logs' floats moved by at most 3.1e-14 * (1 + |a|) (the
# IMU of concrete_day.mcap; joint efforts by up to 1.1e-13 absolute): 1e-10 is 3000 times that, room for a C
# library or FFT vectorised otherwise (aarch64), and still 10^6 times below the smallest noise the simulator draws
# (5e-4), so any change to what it simulates is far outside it.
TOLERANCE = 1e-10


@dataclass(frozen=True)
class FrameTolerance:
    """How far a camera frame's decoded pixels may move (each frame on its own): at most `pixels_off` of its pixels
    by more than `levels` grey levels (in any channel), and on average (every value) by at most `mean` levels."""

    levels: int = 2
    pixels_off: float = 0.0
    mean: float = 0.0


# Regenerated with OpenCV's SIMD off (cv2.setUseOptimized(False): its plain C++ warps, the furthest from the AVX2 /
# AVX-512 kernels the committed logs were rendered with), every camera frame of the eight sample logs has other
# bytes. Per frame, at most 1.2 % of a JPEG frame's pixels moved by more than 2 levels (marble_rocks_day.mcap; up to
# 22 levels; mud_day.mcap, the one the tests regenerate, 0.21 %) and the mean move was at most 0.054 levels (mud:
# 0.0066); a raw mono8 frame (concrete_spot_ros2.mcap) moved by at most 2 levels, 0.0005 on average. The bounds are
# about 3 times the worst, and below what any change to what is rendered gives in every frame: the frames shifted by
# one pixel (and encoded again) move at least 6.5 % of the pixels and 0.60 levels on average (mud; marble_rocks 34 %
# and 3.1), another seed's mud frames 64 % and 13, the night's 100 % and 79 (tests/ros/test_compare.py).
FRAME_TOLERANCE = FrameTolerance(levels=2, pixels_off=0.03, mean=0.15)

# 8-bit raw encodings (sensor_msgs/Image) compared by pixel, and their channels; any other encoding by its bytes.
_RAW_CHANNELS = {"mono8": 1, "8uc1": 1, "rgb8": 3, "bgr8": 3, "8uc3": 3, "rgba8": 4, "bgra8": 4, "8uc4": 4}


@dataclass
class TopicDiff:
    """How one topic's floats and frames moved: messages compared, how many hold a float not bit-equal or a frame not
    byte-equal, the largest moves."""

    messages: int = 0
    differing: int = 0
    max_abs: float = 0.0  # max |a - b|
    max_scaled: float = 0.0  # max |a - b| / (1 + |a|), what TOLERANCE bounds
    max_pixels_off: float = 0.0  # camera frames: the largest fraction of a frame's pixels beyond levels
    max_pixel_mean: float = 0.0  # camera frames: the largest mean |a - b| of a frame, grey levels


@dataclass
class Comparison:
    topics: dict[str, TopicDiff] = field(default_factory=dict)
    problem: str | None = None  # the first difference beyond the tolerance (or in anything but a float), one line

    @property
    def same(self) -> bool:
        return self.problem is None


def _leaves(value: Any, path: str) -> Iterator[tuple[str, Any]]:
    """(field path, value) of every leaf of a decoded message: scalars, strings, and numeric arrays whole."""
    # rosbags messages are dataclasses; genpy's (ROS1-profile MCAP, mcap_ros1), and genpy times, have __slots__
    fields = getattr(value, "__dataclass_fields__", None) or getattr(value, "__slots__", None)
    if fields is not None and not isinstance(value, np.ndarray):
        for name in fields:
            if name != "__msgtype__":
                yield from _leaves(getattr(value, name), f"{path}.{name}")
    elif isinstance(value, list | tuple) and not all(isinstance(v, int | float) for v in value):
        for i, v in enumerate(value):
            yield from _leaves(v, f"{path}[{i}]")
    else:
        yield path, value


def _floats(value: Any) -> np.ndarray | None:
    """`value` as a float64 array where it is a float or an array of floats; None for anything compared exactly."""
    if isinstance(value, float | list | tuple | np.ndarray | np.floating):
        arr = np.asarray(value)
        if arr.dtype.kind == "f":
            return arr.astype(np.float64)
    return None


def _image_kind(msgtype: str) -> str | None:
    return "compressed" if msgtype.endswith("/CompressedImage") else "raw" if msgtype.endswith("/Image") else None


def _pixels(msg: Any, kind: str, data: Any) -> np.ndarray | None:
    """A frame's pixels as (rows, columns, channels) uint8; None where they are compared by bytes (undecodable, or a
    raw encoding other than 8-bit)."""
    buf = np.frombuffer(bytes(data), np.uint8) if not isinstance(data, np.ndarray) else data.view(np.uint8).ravel()
    h, w, step = (0, 0, 0) if kind == "compressed" else (int(msg.height), int(msg.width), int(msg.step))
    if kind == "compressed" or buf.size != h * step:  # a raw Image of other size: JPEG bytes (ROS1 Spot driver)?
        img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
        return None if img is None or img.dtype != np.uint8 else img.reshape(img.shape[0], img.shape[1], -1)
    channels = _RAW_CHANNELS.get(str(msg.encoding).lower())
    if channels is None or step < w * channels:
        return None
    return buf.reshape(h, step)[:, : w * channels].reshape(h, w, channels)


def _frame_problem(ma: Message, mb: Message, kind: str, va: Any, vb: Any, frames: FrameTolerance,
                   diff: TopicDiff) -> str | None:
    """A camera frame's data compared by decoded pixels within `frames` (recorded in `diff`); the problem, or None."""
    pa, pb = _pixels(ma.msg, kind, va), _pixels(mb.msg, kind, vb)
    if pa is None or pb is None:
        return None if bytes(va) == bytes(vb) else f".data differs ({_short(va)} vs {_short(vb)}), not decodable"
    if pa.shape != pb.shape:
        return f".data differs in decoded shape ({pa.shape} vs {pb.shape})"
    d = np.abs(pa.astype(np.int16) - pb.astype(np.int16))
    off, mean = float((d.max(axis=2) > frames.levels).mean()), float(d.mean())
    if off > frames.pixels_off or mean > frames.mean:
        return (f".data differs in pixels: {off:.3%} beyond {frames.levels} levels (at most {frames.pixels_off:.3%}),"
                f" on average {mean:.3g} levels (at most {frames.mean:g}), by up to {int(d.max())}")
    diff.max_pixels_off, diff.max_pixel_mean = max(diff.max_pixels_off, off), max(diff.max_pixel_mean, mean)
    return None


def _message_problem(ma: Message, mb: Message, tolerance: float, frames: FrameTolerance,
                     diff: TopicDiff) -> str | None:
    """Compare one message pair field by field, recording the float and pixel moves in `diff`; the first problem, or
    None."""
    moved = False
    image = _image_kind(ma.msgtype)
    for (pa, va), (pb, vb) in zip_longest(_leaves(ma.msg, ""), _leaves(mb.msg, ""), fillvalue=("", None)):
        fa, fb = _floats(va), _floats(vb)
        if pa != pb:
            return f"field {pa or pb} is in one message only"
        if image is not None and pa == ".data" and not np.array_equal(np.asarray(va), np.asarray(vb)):
            problem = _frame_problem(ma, mb, image, va, vb, frames, diff)
            if problem is not None:
                return problem
            moved = True
            continue
        if fa is None or fb is None:
            if fa is not None or fb is not None or not np.array_equal(np.asarray(va), np.asarray(vb)):
                return f"{pa} differs ({_short(va)} vs {_short(vb)})"
            continue
        if fa.shape != fb.shape:
            return f"{pa} differs in shape ({fa.shape} vs {fb.shape})"
        if np.array_equal(fa, fb, equal_nan=True):
            continue
        moved = True
        with np.errstate(invalid="ignore"):  # equal infinities and NaN in both count as equal, in one only as NaN
            d = np.where((fa == fb) | (np.isnan(fa) & np.isnan(fb)), 0.0, np.abs(fa - fb))
            scaled = np.where(d == 0, 0.0, d / (1 + np.abs(fa)))
        if not (scaled <= tolerance).all():  # NaN is beyond any tolerance
            return f"{pa} differs by {float(np.max(d)):.3g} (beyond {tolerance:g} x (1 + |value|))"
        diff.max_abs, diff.max_scaled = max(diff.max_abs, float(d.max())), max(diff.max_scaled, float(scaled.max()))
    diff.differing += moved
    return None


def compare_recordings(a: str | Path, b: str | Path, tolerance: float = TOLERANCE,
                       frames: FrameTolerance = FRAME_TOLERANCE) -> Comparison:
    """`b` against `a`, message by message in log order; stops at the first problem. Camera frames (CompressedImage,
    8-bit raw Image) are compared by their decoded pixels within `frames`; FrameTolerance() asks for equal pixels."""
    out = Comparison()
    with open_recording(a) as ra, open_recording(b) as rb:
        for i, (ma, mb) in enumerate(zip_longest(ra.messages(), rb.messages())):
            if ma is None or mb is None:
                out.problem = f"message {i}: {'a' if ma is None else 'b'} ends first"
                return out
            where = f"message {i} ({ma.topic})"
            if (ma.topic, ma.msgtype, ma.log_time_ns) != (mb.topic, mb.msgtype, mb.log_time_ns):
                out.problem = (f"{where}: {ma.msgtype} at {ma.log_time_ns} ns in a, {mb.topic} {mb.msgtype} at "
                               f"{mb.log_time_ns} ns in b")
                return out
            diff = out.topics.setdefault(ma.topic, TopicDiff())
            diff.messages += 1
            problem = _message_problem(ma, mb, tolerance, frames, diff)
            if problem is not None:
                out.problem = f"{where}: {problem}"
                return out
    return out


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
