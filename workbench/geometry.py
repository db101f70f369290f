"""Rigid transforms, the pinhole camera and the ground-plane homography shared by the simulator and ingest.

Conventions: world/odom frame z up with the ground at z = 0; ROS optical frames (x right, y down, z forward).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def transform(rotation: np.ndarray, translation) -> np.ndarray:
    """4x4 homogeneous transform from a rotation matrix and a translation."""
    t = np.eye(4)
    t[:3, :3] = rotation
    t[:3, 3] = translation
    return t


def invert(t: np.ndarray) -> np.ndarray:
    r, p = t[:3, :3], t[:3, 3]
    return transform(r.T, -r.T @ p)


def quat_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    # The norm in plain IEEE arithmetic, not np.linalg.norm: that is a BLAS dot whose summation order (and so its
    # last bit) depends on the CPU's kernel (AVX2 or AVX-512), and ingest's poses would with it.
    w, x, y, z = (float(v) for v in (w, x, y, z))
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError("quaternion has zero or non-finite norm")
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(r: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (Shepperd's method, numerically safe on every branch)."""
    m = r
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        w, x, y, z = 0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2])
        w, x, y, z = (m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s
    elif m[1, 1] > m[2, 2]:
        s = 2.0 * np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2])
        w, x, y, z = (m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1])
        w, x, y, z = (m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s
    return float(x), float(y), float(z), float(w)


def yaw_of(r: np.ndarray) -> float:
    # math.atan2 (the C library's), not np.arctan2: numpy's AVX-512 loop differs from it in the last bit.
    return math.atan2(float(r[1, 0]), float(r[0, 0]))


def to_robot(xy: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """World points (..., 2) in the planar frame of a robot at (x, y, yaw): (forward, left)."""
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = xy[..., 0] - x, xy[..., 1] - y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], -1)


def to_world(fl: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
    """Robot-frame points (..., 2) (forward, left) of a robot at (x, y, yaw) in the world."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([x + c * fl[..., 0] - s * fl[..., 1], y + s * fl[..., 0] + c * fl[..., 1]], -1)


def planar_pose(x: float, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
    return transform(rot_z(yaw), [x, y, z])


# Rotation from a ROS body-style camera link (x forward, z up) to its optical frame (z forward, y down).
LINK_TO_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class PinholeCamera:
    """Intrinsics of an undistorted pinhole camera; pixel centres at integer coordinates."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @property
    def k(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_deg: float) -> PinholeCamera:
        f = (width / 2.0) / np.tan(np.radians(hfov_deg) / 2.0)
        return cls(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0)

    @classmethod
    def from_k(cls, width: int, height: int, k) -> PinholeCamera:
        k = np.asarray(k, dtype=float).reshape(3, 3)
        return cls(width, height, k[0, 0], k[1, 1], k[0, 2], k[1, 2])


def ground_to_image(camera: PinholeCamera, t_world_cam: np.ndarray) -> np.ndarray:
    """Homography taking ground points (x, y, 1) of the z = 0 plane to image pixels (u, v, 1)."""
    t_cam_world = invert(t_world_cam)
    r, t = t_cam_world[:3, :3], t_cam_world[:3, 3]
    return camera.k @ np.column_stack([r[:, 0], r[:, 1], t])


def project_points(camera: PinholeCamera, t_world_cam: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) of world points (N, 3); NaN for points behind the camera."""
    t_cam_world = invert(t_world_cam)
    pc = points @ t_cam_world[:3, :3].T + t_cam_world[:3, 3]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = (pc @ camera.k.T)[:, :2] / pc[:, 2:3]
    uv[pc[:, 2] <= 1e-6] = np.nan
    return uv


def pixel_rays_ground(camera: PinholeCamera, t_body_cam: np.ndarray, body_height: float):
    """For every pixel, the ground point it sees in the body's planar frame, and whether it sees ground.

    Returns (xy (H, W, 2) in metres, hits (H, W) bool); rays at or above the horizon do not hit.
    """
    u, v = np.meshgrid(np.arange(camera.width, dtype=float), np.arange(camera.height, dtype=float))
    rays_cam = np.stack([(u - camera.cx) / camera.fx, (v - camera.cy) / camera.fy, np.ones_like(u)], -1)
    r = t_body_cam[:3, :3]
    origin = t_body_cam[:3, 3] + np.array([0.0, 0.0, body_height])
    rays = rays_cam @ r.T
    with np.errstate(divide="ignore", invalid="ignore"):
        s = -origin[2] / rays[..., 2]
    hits = rays[..., 2] < -1e-6
    xy = origin[:2] + s[..., None] * rays[..., :2]
    xy[~hits] = np.nan
    return xy, hits
