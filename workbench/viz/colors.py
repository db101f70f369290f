"""The palette: a colour per terrain (stable across runs and views), per adaptation decision, per reviewed model and
time series (readable on both viewer themes), and the cost colour map."""

from __future__ import annotations

import hashlib
from collections.abc import Iterable

import numpy as np

from ..models.meta import ClusterReport

# Looks of the simulated terrains, so a viewer recognises them; others get a stable hashed colour.
TERRAIN = {
    "concrete": (160, 160, 170), "grass": (60, 170, 60), "marble_rocks": (235, 200, 215),
    "pebble_pavement": (200, 150, 90), "bush": (20, 100, 40), "mud": (120, 80, 40), "dirt": (150, 110, 70),
    "gravel": (130, 130, 110), "mulch": (150, 75, 40),
}
UNLABELED = (90, 90, 90)
NO_MATCH = (230, 0, 230)  # a novel cluster no known terrain feels like: needs an operator's label
NOVEL = (255, 140, 0)  # flagged novel, outside every adaptation cluster
CURRENT = (255, 255, 0)  # the current frame's samples

# Lines drawn over the viewer's own background: each has at least 3:1 contrast (WCAG's bar for graphics) against
# both of rerun's themes, so none vanishes on the light one (white did) or the dark one. Okabe–Ito hues, told apart
# with colour-vision deficiencies too.
THEME_BACKGROUNDS = {"light": (255, 255, 255), "dark": (13, 16, 17)}
MODEL = [(0, 114, 178), (213, 94, 0), (0, 158, 115)]  # per reviewed model: its series and its chosen trajectory
NOVELTY = (170, 60, 230)  # the novelty score
THRESHOLD = (128, 128, 128)  # τ, drawn wider than the score beside it
SPEED = (0, 158, 115)
GOAL = (230, 0, 230)


def model_color(i: int) -> tuple[int, int, int]:
    return MODEL[i % len(MODEL)]


def contrast(a: tuple[int, int, int], b: tuple[int, int, int]) -> float:
    """WCAG contrast ratio of two sRGB colours (1 to 21)."""
    def lum(c: tuple[int, int, int]) -> float:
        v = np.asarray(c, float) / 255
        lin = np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)
        return float(lin @ [0.2126, 0.7152, 0.0722])

    hi, lo = sorted((lum(a), lum(b)), reverse=True)
    return (hi + 0.05) / (lo + 0.05)


def terrain_color(name: str | None) -> tuple[int, int, int]:
    if name is None:
        return UNLABELED
    if name in TERRAIN:
        return TERRAIN[name]
    if "≈" in name or "=" in name:  # novel-N≈TERRAIN (extrapolated) or novel-N=TERRAIN (an operator's answer):
        # the cluster takes the terrain's preference, so its colour family
        base = np.array(terrain_color(name.replace("=", "≈").split("≈", 1)[1]), float)
        r, g, b = (int(v) for v in base * 0.6 + np.array(NOVEL) * 0.4)
        return r, g, b
    h = hashlib.sha256(name.encode()).digest()
    return (64 + h[0] % 192, 64 + h[1] % 192, 64 + h[2] % 192)


def readable(c: tuple[int, int, int], bar: float = 3.0) -> tuple[int, int, int]:
    """`c` darkened (if too light) or lightened (if too dark) just enough to reach `bar` contrast on both themes:
    a label is drawn in its point's colour, and marble rocks' pale pink vanished on the light theme."""
    base = np.asarray(c, float)
    light = contrast(c, THEME_BACKGROUNDS["light"]) < contrast(c, THEME_BACKGROUNDS["dark"])
    for f in np.linspace(0, 1, 41):
        v = base * (1 - f) if light else base + (255 - base) * f
        out = (int(round(v[0])), int(round(v[1])), int(round(v[2])))
        if min(contrast(out, bg) for bg in THEME_BACKGROUNDS.values()) >= bar:
            return out
    return (128, 128, 128)


def terrain_colors(labels: Iterable[str | None]) -> np.ndarray:
    return np.array([terrain_color(t) for t in labels], np.uint8).reshape(-1, 3)


def decision_color(cluster: ClusterReport) -> tuple[int, int, int]:
    """An adaptation cluster's colour: its assigned terrain's family if extrapolated or labeled, else NO_MATCH."""
    return NO_MATCH if cluster.decision == "no_match" else terrain_color(cluster.name)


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
