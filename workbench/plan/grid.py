"""A world-frame cost grid fused from successive cost maps: the ground the camera saw earlier (under and beside
the robot now) keeps its cost; ground never seen is unknown. The best look wins: a whole tile before a partly
seen one (the model was trained on whole patches only, and judges half-seen concrete like rocks), then the
nearest (far ground is smeared: a pixel spans ~7 cm of it at 4 m)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from .costmap import CostMap


@dataclass
class CostGrid:
    """A world cost grid that fuses each frame's cost map, keeping every cell's best look."""

    origin: tuple[float, float]  # world (x, y) of cell (0, 0)'s centre, m
    res: float  # cell size, m
    cost: np.ndarray  # (H, W) float32, row = y, column = x
    seen: np.ndarray  # (H, W) bool
    rank: np.ndarray  # (H, W) float32 how good the look that set each cell was: lower is better (inf: none)
    partial_penalty_m: float = 100.0  # a partly seen tile ranks as if this much farther than a whole one
    whole: float = 0.98  # coverage from which a tile counts as whole (training patches: <= 2 % unseen)

    @classmethod
    def empty(cls, bounds: tuple[float, float, float, float], res: float, unknown_cost: float) -> CostGrid:
        xmin, ymin, xmax, ymax = bounds
        w, h = int(np.ceil((xmax - xmin) / res)) + 1, int(np.ceil((ymax - ymin) / res)) + 1
        return cls((xmin, ymin), res, np.full((h, w), unknown_cost, np.float32), np.zeros((h, w), bool),
                   np.full((h, w), np.inf, np.float32))

    def update(self, cmap: CostMap, x: float, y: float, yaw: float) -> None:
        """Set the cells `cmap` (taken at robot pose x, y, yaw) saw better than any earlier look (ties: the newer)."""
        # Tile (col, row) -> robot (forward, left) -> world (x, y) -> grid (col, row), as one affine map.
        s = cmap.stride_m
        tile_to_robot = np.array([[0.0, -s, cmap.forward[0]], [-s, 0.0, cmap.left[0]], [0, 0, 1]])
        c, si = np.cos(yaw), np.sin(yaw)
        robot_to_world = np.array([[c, -si, x], [si, c, y], [0, 0, 1]])
        world_to_grid = np.array([[1 / self.res, 0, -self.origin[0] / self.res],
                                  [0, 1 / self.res, -self.origin[1] / self.res], [0, 0, 1]])
        m = (world_to_grid @ robot_to_world @ tile_to_robot)[:2]
        size = self.cost.shape[::-1]
        known = cmap.valid.astype(np.float32)
        # Costs interpolate between tile centres; a cell counts as seen once it is mostly inside valid tiles.
        cost = cv2.warpAffine(np.where(cmap.valid, cmap.cost, 0).astype(np.float32), m, size,
                              flags=cv2.INTER_LINEAR, borderValue=0)
        weight = cv2.warpAffine(known, m, size, flags=cv2.INTER_LINEAR, borderValue=0)
        gx, gy = np.meshgrid(self.origin[0] + self.res * np.arange(size[0], dtype=np.float32),
                             self.origin[1] + self.res * np.arange(size[1], dtype=np.float32))
        partial = cv2.warpAffine((cmap.coverage < self.whole).astype(np.float32), m, size, flags=cv2.INTER_LINEAR,
                                 borderValue=1)
        rank = np.hypot(gx - x, gy - y) + self.partial_penalty_m * (partial > 0)
        hit = (weight >= 0.5) & (rank <= self.rank)
        self.cost[hit] = cost[hit] / weight[hit]
        self.rank[hit] = rank[hit]
        self.seen |= hit

    def lookup(self, xy: np.ndarray, unknown: float) -> np.ndarray:
        """Cost at world points (..., 2) from the nearest cell; `unknown` outside the grid."""
        col = np.rint((xy[..., 0] - self.origin[0]) / self.res).astype(int)
        row = np.rint((xy[..., 1] - self.origin[1]) / self.res).astype(int)
        h, w = self.cost.shape
        inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
        out = np.full(col.shape, unknown, np.float32)
        out[inside] = self.cost[row[inside], col[inside]]
        return out
