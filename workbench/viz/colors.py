"""Colours: one per terrain (stable across runs and views), per extrapolation decision, and the cost colour map."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable

import numpy as np

from ..models.meta import ClusterReport

# Looks of the simulated terrains, so a viewer recognises them; others get a stable hashed colour.
TERRAIN = {
    "concrete": (160, 160, 170), "grass": (60, 170, 60), "marble_rocks": (235, 200, 215),
    "pebble_pavement": (200, 150, 90), "bush": (20, 100, 40), "mud": (120, 80, 40), "dirt": (150, 110, 70),
    "gravel": (130, 130, 110),
}
UNLABELED = (90, 90, 90)
NO_MATCH = (230, 0, 230)  # a novel cluster no known terrain feels like: needs an operator's label
NOVEL = (255, 140, 0)  # flagged novel, outside every adaptation cluster
CURRENT = (255, 255, 0)  # the current frame's samples


def terrain_color(name: str | None) -> tuple[int, int, int]:
    if name is None:
        return UNLABELED
    if name in TERRAIN:
        return TERRAIN[name]
    if "≈" in name:  # novel-N≈TERRAIN: the cluster inherits the terrain's preference, so its colour family
        base = np.array(terrain_color(name.split("≈", 1)[1]), float)
        r, g, b = (int(v) for v in base * 0.6 + np.array(NOVEL) * 0.4)
        return r, g, b
    h = hashlib.sha256(name.encode()).digest()
    return (64 + h[0] % 192, 64 + h[1] % 192, 64 + h[2] % 192)


def terrain_colors(labels: Iterable[str | None]) -> np.ndarray:
    return np.array([terrain_color(t) for t in labels], np.uint8).reshape(-1, 3)


def decision_color(cluster: ClusterReport) -> tuple[int, int, int]:
    """An adaptation cluster's colour: its assigned terrain's family if extrapolated, else NO_MATCH."""
    return terrain_color(cluster.name) if cluster.decision == "extrapolated" else NO_MATCH


def _cost_lut() -> np.ndarray:
    # Low cost green, middling yellow, high red: reads as go / careful / avoid without a legend.
    x = np.linspace(0, 1, 256)
    stops, cols = [0.0, 0.5, 1.0], np.array([[20, 160, 60], [240, 220, 40], [200, 30, 30]], float)
    return np.stack([np.interp(x, stops, cols[:, c]) for c in range(3)], 1).astype(np.uint8)


COST_LUT = _cost_lut()
UNKNOWN_RGB = np.array([25, 25, 25], np.uint8)


def cost_rgb(cost: np.ndarray, valid: np.ndarray, vmax: float = 1.0) -> np.ndarray:
    """(R, C, 3) RGB of a cost map on a fixed 0..vmax scale, so two models' maps compare by colour."""
    idx = np.clip(np.asarray(cost, float) / vmax * 255, 0, 255).astype(np.uint8)
    out = COST_LUT[idx]
    out[~valid] = UNKNOWN_RGB
    return out
