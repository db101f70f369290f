"""The projection operator Π over a log: sample poses along the path, and for each the earlier camera frames
that saw its footprint, with the homography from patch pixels into each frame (STERLING-style multi-view)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import ground_to_image, planar_pose
from .calibration import Calibration
from .config import GapConfig, SamplingConfig
from .streams import Series, Streams

GRID = 16  # points per side used to measure how much of a view falls outside the image


@dataclass
class SamplePlan:
    t: np.ndarray  # (N,) sample time, ns: the robot stands on the patch
    x: np.ndarray  # (N,) pose in the odometry frame, m
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray  # (N,) m/s
    frames: np.ndarray  # (N, V) time-sorted camera frame index per view, -1 where none
    homographies: np.ndarray  # (N, V, 3, 3) patch pixel -> image pixel


def patch_to_ground(cfg: SamplingConfig) -> np.ndarray:
    """Patch pixel (col, row, 1) -> (forward, left, 1) metres in the pose's frame; row 0 is the far edge."""
    c0, s = (cfg.patch_px - 1) / 2.0, 1.0 / cfg.px_per_m
    return np.array([[0.0, -s, c0 * s], [-s, 0.0, c0 * s], [0.0, 0.0, 1.0]])


def pose_at(odom: Series, t: np.ndarray) -> tuple[np.ndarray, ...]:
    ts = (odom.t - odom.t[0]) / 1e9
    q = (np.asarray(t) - odom.t[0]) / 1e9
    return tuple(np.interp(q, ts, odom.v[:, j]) for j in range(4))  # x, y, z, yaw


def gap_mask(series_t: np.ndarray, t: np.ndarray, before_s: float, after_s: float, max_gap_s: float) -> np.ndarray:
    """True where [t - before, t + after] lies inside the stream and crosses no gap longer than `max_gap_s`."""
    inside = (t - before_s * 1e9 >= series_t[0]) & (t + after_s * 1e9 <= series_t[-1])
    gaps = np.flatnonzero(np.diff(series_t) > max_gap_s * 1e9)
    ok = inside.copy()
    for g in gaps:
        a, b = series_t[g], series_t[g + 1]
        ok &= ~((t - before_s * 1e9 < b) & (t + after_s * 1e9 > a))
    return ok


def plan_samples(streams: Streams, calib: Calibration, cfg: SamplingConfig, gaps: GapConfig,
                 ground_z: float) -> tuple[SamplePlan, dict[str, int]]:
    odom = streams.odom
    xy = odom.v[:, :2]
    dist = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
    targets = np.arange(dist[0] + cfg.spacing_m, dist[-1], cfg.spacing_m)
    k = np.searchsorted(dist, targets)  # first odometry sample past each target distance
    a = (targets - dist[k - 1]) / np.maximum(dist[k] - dist[k - 1], 1e-12)
    t = (odom.t[k - 1] + a * (odom.t[k] - odom.t[k - 1])).astype(np.int64)
    x, y, _, yaw = pose_at(odom, t)
    dt = 0.25e9
    x0, y0, _, _ = pose_at(odom, t - dt)
    x1, y1, _, _ = pose_at(odom, t + dt)
    speed = np.hypot(x1 - x0, y1 - y0) / 0.5
    dropped: dict[str, int] = {}
    keep = gap_mask(odom.t, t, 0.0, 0.0, gaps.odometry_s) & (speed >= cfg.min_speed)
    _count(dropped, "odometry gap or standstill", int((~keep).sum()))
    t, x, y, yaw, speed = (v[keep] for v in (t, x, y, yaw, speed))
    dist_at = np.interp(t, odom.t, dist)

    # Every frame's ground -> image homography, from the odometry pose at its capture time.
    cam_t = streams.camera_t
    frame_ok = gap_mask(odom.t, cam_t, 0.0, 0.0, gaps.odometry_s) & ~streams.camera_duplicate
    fx, fy, fz, fyaw = pose_at(odom, cam_t)
    g = np.stack([ground_to_image(calib.camera, planar_pose(px, py, pyaw, pz - ground_z) @ calib.t_body_cam)
                  for px, py, pz, pyaw in zip(fx, fy, fz, fyaw)]) if len(cam_t) else np.zeros((0, 3, 3))
    cam_xy = np.stack([fx, fy], 1) + np.stack([np.cos(fyaw), np.sin(fyaw)], 1) * calib.t_body_cam[0, 3]
    frame_dist = np.interp(cam_t, odom.t, dist)

    a2g = patch_to_ground(cfg)
    u = (np.arange(GRID) + 0.5) * cfg.patch_px / GRID - 0.5
    grid = np.stack([*np.meshgrid(u, u), np.ones((GRID, GRID))]).reshape(3, -1)
    n, v_max = len(t), cfg.n_views
    frames = np.full((n, v_max), -1, np.int64)
    homs = np.zeros((n, v_max, 3, 3))
    w, h = calib.camera.width, calib.camera.height
    his = np.searchsorted(cam_t, t)  # frames strictly earlier than standing on the patch
    los = np.searchsorted(frame_dist, dist_at - cfg.max_travel_back_m)
    max_turn = np.radians(cfg.max_yaw_change_deg)
    picks: dict[int, np.ndarray] = {}  # views kept of so many valid ones: the same whichever the sample
    for i in range(n):
        cand = np.arange(los[i], his[i])
        cand = cand[frame_ok[cand] & (np.abs(fyaw[cand] - yaw[i]) <= max_turn)]
        cand = cand[np.hypot(cam_xy[cand, 0] - x[i], cam_xy[cand, 1] - y[i]) <= cfg.max_view_distance_m]
        if cand.size == 0:
            continue
        s = planar_pose(x[i], y[i], yaw[i])[[0, 1, 3]][:, [0, 1, 3]] @ a2g
        hh = g[cand] @ s
        p = hh @ grid
        zpos = p[:, 2] > 1e-9
        z = np.where(zpos, p[:, 2], 1)  # behind the camera: never inside, whatever its division gives
        uu, vv = p[:, 0] / z, p[:, 1] / z
        inside = zpos & (uu >= 0) & (uu <= w - 1) & (vv >= 0) & (vv <= h - 1)
        good = (1 - np.count_nonzero(inside, 1) / inside.shape[1]) <= cfg.max_empty_fraction
        valid = cand[good][::-1]  # nearest (latest) first
        if valid.size == 0:
            continue
        if (pick := picks.get(valid.size)) is None:
            pick = picks[valid.size] = np.unique(np.round(np.linspace(0, valid.size - 1,
                                                                      min(v_max, valid.size))).astype(int))
        frames[i, : pick.size] = valid[pick]
        homs[i, : pick.size] = hh[good][::-1][pick]
    seen = frames[:, 0] >= 0
    _count(dropped, "no camera frame saw the patch", int((~seen).sum()))
    plan = SamplePlan(t[seen], x[seen], y[seen], yaw[seen], speed[seen], frames[seen], homs[seen])
    return plan, dropped


def _count(d: dict[str, int], reason: str, n: int) -> None:
    if n:
        d[reason] = d.get(reason, 0) + n
