"""Pass two over a recording: decode the camera frames the plan needs and warp each straight into its patches."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import cv2
import numpy as np

from ..errors import WorkbenchError
from ..ros.reader import Recording
from .calibration import Calibration
from .sampling import SamplePlan
from .wire import FrameReader


def decode_image(msg, msgtype: str) -> np.ndarray | None:
    """BGR pixels of a CompressedImage or Image message; None if undecodable."""
    if msgtype.endswith("CompressedImage"):
        return decode_compressed(msg.data)
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if data.size == 0:  # an empty frame: cv2.imdecode refuses it with an assertion, not None
        return None
    h, w, step, enc = int(msg.height), int(msg.width), int(msg.step), str(msg.encoding).lower()
    if len(data) != step * h:
        # The ROS1 Spot driver publishes JPEG sources as `rgb8` Images holding the JPEG bytes.
        return cv2.imdecode(data, cv2.IMREAD_COLOR)
    rows = data.reshape(h, step)
    if enc in ("rgb8", "bgr8"):
        img = rows[:, : w * 3].reshape(h, w, 3)
        return cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if enc == "rgb8" else img.copy()
    if enc == "mono8":
        return cv2.cvtColor(rows[:, :w], cv2.COLOR_GRAY2BGR)
    raise WorkbenchError(f"image encoding {enc!r} is not supported (rgb8, bgr8, mono8, or compressed)")


def decode_compressed(data: Any) -> np.ndarray | None:
    """BGR pixels of a CompressedImage's image bytes (any buffer, read in place); None if undecodable."""
    # Bytes or a view are read in place, a decoder's uint8 array as it is; a list of ints (some decoders) is made one.
    if isinstance(data, (bytes, bytearray, memoryview)):
        pixels = np.frombuffer(data, np.uint8)
    else:
        pixels = np.ascontiguousarray(data, np.uint8).reshape(-1)
    if pixels.size == 0:  # an empty frame: cv2.imdecode refuses it with an assertion, not None
        return None
    return cv2.imdecode(pixels, cv2.IMREAD_COLOR)


def extract_patches(rec: Recording, topic: str, msgtype: str, log_order: np.ndarray, plan: SamplePlan,
                    calib: Calibration, patch_px: int, emit: Callable[[int, np.ndarray, np.ndarray], None],
                    progress: Callable[[int], None] | None = None) -> int:
    """Calls `emit(sample, patches (V, px, px, 3) RGB, valid (V,))` once per sample, in sample order as
    samples complete; returns the number of frames that failed to decode. Holds only open samples in memory."""
    n, v = plan.frames.shape
    sorted_of_log = np.empty_like(log_order)
    sorted_of_log[log_order] = np.arange(len(log_order))
    frame_of = sorted_of_log.tolist()  # Python ints: indexed once per message
    users: dict[int, list[tuple[int, int]]] = {}
    for i, row in enumerate(plan.frames.tolist()):
        for j, frame in enumerate(row):
            if frame >= 0:
                users.setdefault(frame, []).append((i, j))
    remaining = (plan.frames >= 0).sum(1)
    last_frame = plan.frames.max(1)
    buf: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    bgr = np.empty((patch_px, patch_px, 3), np.uint8)  # each view as warped, before it is turned to RGB
    next_emit, bad = 0, 0
    # A CompressedImage's bytes are read in place where they are of the standard layout (wire.py): every message is
    # read so, as the reader would have decoded it (one that does not decode is skipped, and not counted, as then).
    frames = FrameReader() if msgtype.endswith("CompressedImage") else None
    log_idx = -1
    for m in rec.messages([topic], raw=[topic] if frames is not None else ()):
        frame = frames(m.msg) if frames is not None else m.msg
        if frame is None:
            continue
        log_idx += 1
        f = frame_of[log_idx]
        if f not in users:
            continue
        img = decode_compressed(frame[2]) if frames is not None else decode_image(m.msg, msgtype)
        if img is None:
            bad += 1
        elif calib.undistort is not None:
            img = cv2.remap(img, *calib.undistort, cv2.INTER_LINEAR)
        for i, j in users.pop(f):
            if i not in buf:
                buf[i] = (np.zeros((v, patch_px, patch_px, 3), np.uint8), np.zeros(v, bool))
            patches, valid = buf[i]
            if img is not None:
                cv2.warpPerspective(img, plan.homographies[i, j], (patch_px, patch_px), dst=bgr,
                                    flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
                # BGR -> RGB straight into the sample's buffer: a tenth of a numpy copy through a reversed view
                cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB, dst=patches[j])
                valid[j] = True
            remaining[i] -= 1
        while next_emit < n and remaining[next_emit] == 0 and (next_emit in buf or last_frame[next_emit] < 0):
            patches, valid = buf.pop(next_emit, (np.zeros((v, patch_px, patch_px, 3), np.uint8), np.zeros(v, bool)))
            emit(next_emit, patches, valid)
            next_emit += 1
            if progress is not None:
                progress(next_emit)
    while next_emit < n:  # frames missing from the second pass (should not happen): emit what there is
        patches, valid = buf.pop(next_emit, (np.zeros((v, patch_px, patch_px, 3), np.uint8), np.zeros(v, bool)))
        emit(next_emit, patches, valid)
        next_emit += 1
    return bad
