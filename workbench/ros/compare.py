"""Two recordings compared message by message, through the project's readers: the same topics, types, log times and
counts, and in each message the same fields, everything but floats exactly (stamps, names, counts, image bytes) and
floats within a tolerance.

Why a tolerance: the simulator's proprioception goes through numpy's float64 exp, log and arctan (and OpenBLAS),
whose AVX-512 paths round otherwise than what a CPU without AVX-512 runs (numpy: the C library's), so a recording
regenerated on another CPU kind has other last bits in its IMU, joint, foot and odometry values (and other bytes),
and nothing else.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from itertools import zip_longest
from pathlib import Path
from typing import Any

import numpy as np

from .reader import Message, open_recording

# |a - b| <= TOLERANCE * (1 + |a|) for every float. Regenerated with numpy, OpenBLAS and OpenCV held to AVX2 on an
# AVX-512 machine (scripts/narrow_simd.py), the eight sample logs' floats moved by at most 3.1e-14 * (1 + |a|) (the
# IMU of concrete_day.mcap; joint efforts by up to 1.1e-13 absolute): 1e-10 is 3000 times that, room for a C
# library or FFT vectorised otherwise (aarch64), and still 10^6 times below the smallest noise the simulator draws
# (5e-4), so any change to what it simulates is far outside it.
TOLERANCE = 1e-10


@dataclass
class TopicDiff:
    """How one topic's floats moved: messages compared, how many hold a float not bit-equal, the largest moves."""

    messages: int = 0
    differing: int = 0
    max_abs: float = 0.0  # max |a - b|
    max_scaled: float = 0.0  # max |a - b| / (1 + |a|), what TOLERANCE bounds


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


def _message_problem(ma: Message, mb: Message, tolerance: float, diff: TopicDiff) -> str | None:
    """Compare one message pair field by field, recording the float moves in `diff`; the first problem, or None."""
    moved = False
    for (pa, va), (pb, vb) in zip_longest(_leaves(ma.msg, ""), _leaves(mb.msg, ""), fillvalue=("", None)):
        fa, fb = _floats(va), _floats(vb)
        if pa != pb:
            return f"field {pa or pb} is in one message only"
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


def compare_recordings(a: str | Path, b: str | Path, tolerance: float = TOLERANCE) -> Comparison:
    """`b` against `a`, message by message in log order; stops at the first problem."""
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
            problem = _message_problem(ma, mb, tolerance, diff)
            if problem is not None:
                out.problem = f"{where}: {problem}"
                return out
    return out


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."
