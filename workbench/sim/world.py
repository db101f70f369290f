"""The terrain world: a ground-truth label per ground cell and the textured ground the camera sees."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from .textures import shadow_mask, terrain_texture


@dataclass(frozen=True)
class Region:
    """A patch of one terrain painted over the background; later regions paint over earlier ones."""

    terrain: str
    shape: str  # "band": a path of `size` metres width along `points`; "blob": irregular disc of radius `size`
    points: tuple[tuple[float, float], ...]
    size: float


@dataclass
class World:
    terrains: tuple[str, ...]  # label index -> terrain name
    labels: np.ndarray  # (H, W) uint8, row = y, column = x
    texture: np.ndarray  # (H, W, 3) uint8 RGB, shadows included
    origin: tuple[float, float]  # world (x, y) of cell (0, 0)'s centre, m
    res: float  # cell size, m
    obstacles: tuple[tuple[float, float, float], ...] = field(default=())  # (x, y, radius) trees, m

    def cell(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        col = np.clip(np.rint((np.asarray(x) - self.origin[0]) / self.res).astype(int), 0, self.labels.shape[1] - 1)
        row = np.clip(np.rint((np.asarray(y) - self.origin[1]) / self.res).astype(int), 0, self.labels.shape[0] - 1)
        return row, col

    def label_at(self, x, y) -> np.ndarray:
        row, col = self.cell(x, y)
        return self.labels[row, col]

    def terrain_at(self, x: float, y: float) -> str:
        return self.terrains[int(self.label_at(x, y))]

    def extent(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the cell centres, m."""
        h, w = self.labels.shape
        x0, y0 = self.origin
        return x0, y0, x0 + (w - 1) * self.res, y0 + (h - 1) * self.res

    def world_to_texture(self) -> np.ndarray:
        """3x3 matrix taking world (x, y, 1) to texture pixel (col, row, 1)."""
        s = 1.0 / self.res
        return np.array([[s, 0, -self.origin[0] * s], [0, s, -self.origin[1] * s], [0, 0, 1.0]])


def _blob(center, radius, rng: np.random.Generator, n: int = 48) -> np.ndarray:
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    harmonics = sum(rng.normal(0, 0.12 / k) * np.cos(k * ang + rng.uniform(0, 6.3)) for k in range(2, 6))
    r = radius * (1 + harmonics)
    return np.stack([center[0] + r * np.cos(ang), center[1] + r * np.sin(ang)], 1)


def build_world(background: str, regions: tuple[Region, ...], bounds: tuple[float, float, float, float],
                res: float, rng: np.random.Generator, shadows: float = 0.0,
                obstacles: tuple[tuple[float, float, float], ...] = (), textured: bool = True) -> World:
    """Rasterise the regions over `bounds` (xmin, ymin, xmax, ymax) and texture every terrain present.

    `shadows` in [0, 1] is how strongly tree-shadow masks darken the ground (0: none); `textured=False`
    leaves the texture black, for callers that only need the labels.
    """
    xmin, ymin, xmax, ymax = bounds
    w, h = int(np.ceil((xmax - xmin) / res)) + 1, int(np.ceil((ymax - ymin) / res)) + 1
    terrains = [background] + sorted({r.terrain for r in regions} - {background})
    labels = np.zeros((h, w), np.uint8)

    def to_px(pts: object) -> np.ndarray:
        return np.rint((np.asarray(pts, float) - [xmin, ymin]) / res).astype(np.int32)

    for reg in regions:
        idx = terrains.index(reg.terrain)
        if reg.shape == "band":
            cv2.polylines(labels, [to_px(reg.points)], False, idx, thickness=max(1, int(round(reg.size / res))))
        elif reg.shape == "blob":
            for c in reg.points:
                cv2.fillPoly(labels, [to_px(_blob(c, reg.size, rng))], idx)
        else:
            raise ValueError(f"unknown region shape {reg.shape!r}")
    texture = np.zeros((h, w, 3), np.uint8)
    if not textured:
        return World(tuple(terrains), labels, texture, (xmin, ymin), res, tuple(obstacles))
    # Each terrain's texture gets its own seed, so adding a region never reshuffles the others' looks.
    seeds = rng.integers(0, 2**63, size=len(terrains))
    for idx, name in enumerate(terrains):
        c0, r0, bw, bh = cv2.boundingRect((labels == idx).view(np.uint8))
        if bw == 0:
            continue
        r1, c1 = r0 + bh, c0 + bw
        tex = terrain_texture(name, (r1 - r0, c1 - c0), res, np.random.default_rng(seeds[idx]))
        mask = labels[r0:r1, c0:c1] == idx
        texture[r0:r1, c0:c1][mask] = tex[mask]
    if shadows > 0:
        light = 1.0 - shadows * (1.0 - shadow_mask((h, w), res, rng))
        # Skylight fills the shade, so shadows are bluer than sunlit ground.
        shade = light[..., None] * (1.0 + (1.0 - light[..., None]) * np.array([-0.15, -0.05, 0.15], np.float32))
        texture = np.clip(texture * shade.astype(np.float32), 0, 255).astype(np.uint8)
    return World(tuple(terrains), labels, texture, (xmin, ymin), res, tuple(obstacles))
