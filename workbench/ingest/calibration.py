"""The camera's calibration from the log: intrinsics from camera_info, the body → camera mount from /tf_static."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..geometry import LINK_TO_OPTICAL, PinholeCamera, rot_y, transform
from .config import CameraFallback
from .streams import Streams


@dataclass
class Calibration:
    camera: PinholeCamera
    t_body_cam: np.ndarray  # 4x4: the camera's optical frame in the body frame
    source: str  # "tf" or "fallback"
    undistort: tuple[np.ndarray, np.ndarray] | None  # cv2 remap tables when the lens has distortion


def chain(static: dict[str, tuple[str, np.ndarray]], parent: str, child: str) -> np.ndarray | None:
    """parent_T_child by walking the transform tree up from `child`; None if `parent` is not an ancestor."""
    t, frame, seen = np.eye(4), child, set()
    while frame != parent:
        if frame not in static or frame in seen:
            return None
        seen.add(frame)
        up, t_up = static[frame]
        t, frame = t_up @ t, up
    return t


def calibrate(streams: Streams, fallback: CameraFallback, ground_z: float) -> tuple[Calibration, list[str]]:
    info = streams.camera_info
    camera = PinholeCamera.from_k(info.width, info.height, info.k)
    notes = []
    t_body_cam = chain(streams.static_tf, streams.body_frame, streams.camera_frame)
    source = "tf"
    if t_body_cam is None:
        body_z = float(np.median(streams.odom.v[:, 2])) - ground_z
        link = transform(rot_y(np.radians(fallback.pitch_deg)),
                         [fallback.mount_x, fallback.mount_y, fallback.mount_height - body_z])
        t_body_cam = link @ transform(LINK_TO_OPTICAL, [0, 0, 0])
        source = "fallback"
        notes.append(f"no transform from {streams.body_frame} to {streams.camera_frame} in /tf_static or /tf; "
                     f"using the configured camera mount (x {fallback.mount_x} m, height {fallback.mount_height} m, "
                     f"pitch {fallback.pitch_deg}°)")
    undistort = None
    if info.d.size and np.any(np.abs(info.d) > 1e-9):
        if info.model not in ("plumb_bob", "rational_polynomial"):
            notes.append(f"distortion model {info.model!r} is not supported; image used as if undistorted")
        else:
            undistort = cv2.initUndistortRectifyMap(info.k, info.d, None, info.k, (info.width, info.height),
                                                    cv2.CV_16SC2)
    return Calibration(camera, t_body_cam, source, undistort), notes
