"""Per reviewed frame, as plain functions: the BEV and cost images in one reduced geometry, and what the planner
would choose there (toward where the robot actually went), in the robot's frame."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..geometry import planar_pose, to_robot
from ..ingest.sampling import pose_at
from ..ingest.streams import Series
from ..plan.bev import BevConfig, BevProjector
from ..plan.costmap import CostMap, CostMapConfig, tile_grid, tile_valid_fraction
from ..plan.dwa import Plan, PlannerConfig, plan
from .colors import cost_rgb
from .source import Source


@dataclass
class Geometry:
    """The BEV of one recording's camera and the reduced image grid every BEV-shaped view is logged in."""

    proj: BevProjector
    frac: np.ndarray  # cached tile_valid_fraction
    scale: float  # logged pixels per BEV pixel
    size: tuple[int, int]  # (width, height) of the logged images
    tile_r: np.ndarray  # (h,) nearest tile row of each logged row
    tile_c: np.ndarray  # (w,)
    seen: np.ndarray  # (h, w) bool: ground the camera sees within range


def tile_maps(shape: tuple[int, int], scale: float, cm_cfg: CostMapConfig = CostMapConfig()
              ) -> tuple[tuple[int, int], np.ndarray, np.ndarray]:
    """(logged (width, height), nearest tile row of each logged row, nearest tile column of each column) for a
    BEV of `shape` (rows, cols)."""
    h, w = int(round(shape[0] * scale)), int(round(shape[1] * scale))
    rows, cols = tile_grid(shape, cm_cfg)
    half = (cm_cfg.tile_px - 1) / 2.0
    full_r = (np.arange(h) + 0.5) / scale - 0.5
    full_c = (np.arange(w) + 0.5) / scale - 0.5
    tr = np.clip(np.rint((full_r - rows[0] - half) / cm_cfg.stride_px), 0, len(rows) - 1).astype(int)
    tc = np.clip(np.rint((full_c - cols[0] - half) / cm_cfg.stride_px), 0, len(cols) - 1).astype(int)
    return (w, h), tr, tc


def geometry(src: Source, scale: float, cm_cfg: CostMapConfig = CostMapConfig(), bev_cfg: BevConfig = BevConfig()
             ) -> Geometry:
    body_z = float(np.median(src.streams.odom.v[:, 2]))  # the mount's height over the ground varies little
    t_ground_cam = planar_pose(0, 0, 0, body_z - src.config.ground_z) @ src.calib.t_body_cam
    proj = BevProjector(src.calib.camera, t_ground_cam, bev_cfg, src.calib.undistort)
    frac = tile_valid_fraction(proj.valid, cm_cfg)
    size, tr, tc = tile_maps(proj.valid.shape, scale, cm_cfg)
    seen = cv2.resize(proj.valid.astype(np.uint8), size, interpolation=cv2.INTER_NEAREST).astype(bool)
    return Geometry(proj, frac, scale, size, tr, tc, seen)


def bev_image(g: Geometry, bev: np.ndarray) -> np.ndarray:
    """The BEV as logged: reduced, and black where the camera does not see (the projector fills that ground
    with the image's mirrored edge for the model's sake, which is not for showing)."""
    img = cv2.resize(bev, g.size, interpolation=cv2.INTER_AREA)
    img[~g.seen] = 0
    return img


def cost_image(g: Geometry, cmap: CostMap) -> np.ndarray:
    """The cost map painted in the logged BEV geometry: each pixel the cost of its nearest tile centre."""
    img = cost_rgb(cmap.cost, cmap.valid)[g.tile_r[:, None], g.tile_c[None, :]]
    img[~g.seen] = 0
    return img


def to_pixels(g: Geometry, xy: np.ndarray) -> np.ndarray:
    """Robot-frame (forward, left) points (..., 2) -> logged BEV image coordinates (x right, y down)."""
    col, row = g.proj.pixel(xy[..., 0], xy[..., 1])
    return (np.stack([col, row], -1) + 0.5) * g.scale  # rerun puts pixel i's centre at i + 0.5


@dataclass
class Track:
    """The recorded path: poses at any time, and distance travelled for looking ahead along it."""

    odom: Series
    dist: np.ndarray  # (n,) cumulative path length at each odometry sample

    @classmethod
    def of(cls, odom: Series) -> Track:
        step = np.hypot(*np.diff(odom.v[:, :2], axis=0).T)
        return cls(odom, np.concatenate([[0.0], np.cumsum(step)]))

    def pose(self, t_ns: int | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        x, y, _, yaw = pose_at(self.odom, np.asarray(t_ns))
        return x, y, yaw

    def velocity(self, t_ns: int, half_s: float = 0.25) -> tuple[float, float]:
        (x0, x1), (y0, y1), (a0, a1) = self.pose(np.array([t_ns - half_s * 1e9, t_ns + half_s * 1e9]))
        return float(np.hypot(x1 - x0, y1 - y0) / (2 * half_s)), float((a1 - a0) / (2 * half_s))

    def goal(self, t_ns: int, ahead_m: float) -> np.ndarray:
        """Where the robot was `ahead_m` further along its path, in its frame at `t_ns`: the planner's goal."""
        d = np.interp(t_ns, self.odom.t, self.dist) + ahead_m
        k = min(int(np.searchsorted(self.dist, d)), len(self.dist) - 1)
        return to_robot(self.odom.v[k, :2], *(float(v) for v in self.pose(t_ns)))

    def path_until(self, t_ns: int, spacing_m: float = 0.1) -> np.ndarray:
        """(M, 2) world positions up to `t_ns`, thinned to about `spacing_m`."""
        k = int(np.searchsorted(self.odom.t, t_ns, side="right"))
        d = self.dist[:k]
        if k == 0:
            return np.zeros((0, 2))
        keep = np.unique(np.searchsorted(d, np.arange(0, d[-1] + spacing_m, spacing_m)).clip(0, k - 1))
        pts = self.odom.v[keep, :2]
        x, y, _ = self.pose(t_ns)
        return np.vstack([pts, [[float(x), float(y)]]])


def plan_frame(cmap: CostMap, goal: np.ndarray, velocity: tuple[float, float], dt: float,
               cfg: PlannerConfig = PlannerConfig(), unknown: float = CostMapConfig().unknown_cost) -> Plan:
    """The planner's choice on this cost map alone, from the robot at the origin. Beyond the frame nothing is
    known, so the cost-to-go is the straight walk to the goal at the planner's length weight."""
    def cost_at(xy: np.ndarray) -> np.ndarray:
        return cmap.lookup(xy[..., 0], xy[..., 1], unknown)

    def to_go(xy: np.ndarray) -> np.ndarray:
        return cfg.length_weight * np.hypot(xy[:, 0] - goal[0], xy[:, 1] - goal[1])

    return plan((0.0, 0.0, 0.0), velocity, dt, to_go, cost_at, cfg)


def pick_arcs(p: Plan, n: int) -> np.ndarray:
    """Up to `n` feasible candidates spread over the window: all 500 would be unreadable and large."""
    idx = np.flatnonzero(p.feasible)
    if len(idx) > n:
        idx = idx[np.unique(np.linspace(0, len(idx) - 1, n).round().astype(int))]
    return idx
