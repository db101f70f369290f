"""Which samples are visually novel: the paper's signal (u_vis − u_pro)², and a sample's distance from every
known cluster in Φ_vis; both calibrated on the known data's validation split, smoothed along the path."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from ..datasets.patch_store import Patches
from ..models.meta import CalibrationRecord
from ..models.model import PaternModel


@dataclass(frozen=True)
class NoveltyConfig:
    """How novelty is scored and its threshold τ calibrated on the known data."""

    quantile: float = 0.99  # thresholds: this quantile of the known validation samples' scores...
    factor: float = 1.5  # ...times this margin, so that a fresh log of a known terrain stays below them
    smooth: int = 7  # scores are medians over this many consecutive samples of a source (~0.7 m of path)
    min_stretch: int = 5  # novel stretches shorter than this many samples are ignored


@dataclass
class Calibration:
    tau_u: float  # threshold on the smoothed (u_vis − u_pro)²
    vis_centroids: np.ndarray  # (T, 8) known terrains in Φ_vis
    vis_radius: np.ndarray  # (T,) the known terrain's own validation distances, at `quantile`
    terrains: list[str]

    def record(self) -> CalibrationRecord:
        """What the adapt report and the PATERN⁺ model keep of it."""
        return CalibrationRecord(self.tau_u, dict(zip(self.terrains, self.vis_radius.tolist())))


@dataclass
class Scores:
    u_vis: np.ndarray  # per sample, averaged over its valid views
    u_pro: np.ndarray
    disagreement: np.ndarray  # (u_vis − u_pro)², the paper's signal
    vis_distance: np.ndarray  # distance to the nearest known Φ_vis cluster, in units of its radius (0 if none)
    phi_vis: np.ndarray
    phi_pro: np.ndarray


def scores(model: PaternModel, patches: Patches, views: np.ndarray, features: np.ndarray,
           cal: Calibration | None = None) -> Scores:
    n = len(views)
    phi, u_vis = model.embed_views(patches, views)
    phi_pro = model.embed_features(features)
    u_pro = model.utility_pro(phi_pro)
    dist = np.zeros(n)
    if cal is not None:
        d = np.linalg.norm(phi[:, 0, None, :] - cal.vis_centroids[None], axis=2) / cal.vis_radius[None]
        dist = d.min(1)
    return Scores(u_vis, u_pro, (u_vis - u_pro) ** 2, dist, phi[:, 0], phi_pro)


def smooth(values: np.ndarray, source: np.ndarray, time_s: np.ndarray, width: int) -> np.ndarray:
    """Running median within each source, in time order: one odd window is noise, a stretch is terrain."""
    out = np.empty_like(values, dtype=float)
    for s in np.unique(source):
        idx = np.flatnonzero(source == s)
        idx = idx[np.argsort(time_s[idx], kind="stable")]
        out[idx] = median_filter(values[idx].astype(float), size=min(width, len(idx)), mode="nearest")
    return out


def calibrate(model: PaternModel, sc: Scores, labels: np.ndarray, source, time_s, cfg: NoveltyConfig) -> Calibration:
    """Thresholds from the scores `sc` of known validation samples (their terrains' clusters come from the
    training split)."""
    clusters = model.meta.clusters_in("vis")
    terrains = sorted(clusters)
    cents = np.array([clusters[t].centroid for t in terrains])
    tau_u = float(np.quantile(smooth(sc.disagreement, source, time_s, cfg.smooth), cfg.quantile)) * cfg.factor
    radius = []
    for i, t in enumerate(terrains):
        own = labels == t
        d = np.linalg.norm(sc.phi_vis[own] - cents[i], axis=1) if own.any() else np.array([clusters[t].spread])
        radius.append(max(float(np.quantile(d, cfg.quantile)), 1e-3))
    return Calibration(max(tau_u, 1e-4), cents, np.array(radius), terrains)


SIGNALS = ("utility_gap", "vis_distance")  # the paper's (u_vis − u_pro)², and the distance in Φ_vis
RULES = {"paper": ("utility_gap",), "workbench": SIGNALS}  # the signals each rule flags a sample by


def over_threshold(sc: Scores, cal: Calibration, source: np.ndarray, time_s: np.ndarray,
                   cfg: NoveltyConfig) -> dict[str, np.ndarray]:
    """Per signal: its smoothed score over its threshold, before short stretches are dropped."""
    return {"utility_gap": smooth(sc.disagreement, source, time_s, cfg.smooth) > cal.tau_u,
            "vis_distance": smooth(sc.vis_distance, source, time_s, cfg.smooth) > cfg.factor}


def flag_by_signal(sc: Scores, cal: Calibration, source: np.ndarray, time_s: np.ndarray,
                   cfg: NoveltyConfig) -> dict[str, np.ndarray]:
    """What each signal flags on its own, in stretches of at least `min_stretch`."""
    return {k: drop_short(m, source, time_s, cfg.min_stretch)
            for k, m in over_threshold(sc, cal, source, time_s, cfg).items()}


def flag(sc: Scores, cal: Calibration, source: np.ndarray, time_s: np.ndarray, cfg: NoveltyConfig,
         rule: str = "workbench") -> np.ndarray:
    """Novel samples: any of the rule's smoothed scores over its threshold, in stretches of at least
    `min_stretch` (the stretch is taken of the combined mask, so two signals can make one stretch)."""
    over = over_threshold(sc, cal, source, time_s, cfg)
    return drop_short(np.logical_or.reduce([over[k] for k in RULES[rule]]), source, time_s, cfg.min_stretch)


def drop_short(mask: np.ndarray, source: np.ndarray, time_s: np.ndarray, min_stretch: int) -> np.ndarray:
    out = mask.copy()
    for s, a, b in stretches(mask, source, time_s):
        if b - a < min_stretch:
            out[_order(source, time_s, s)[a:b]] = False
    return out


def _order(source, time_s, s) -> np.ndarray:
    idx = np.flatnonzero(source == s)
    return idx[np.argsort(time_s[idx], kind="stable")]


def stretches(mask: np.ndarray, source: np.ndarray, time_s: np.ndarray) -> list[tuple[int, int, int]]:
    """(source, start, end) index ranges, in each source's time order, where `mask` holds."""
    out = []
    for s in np.unique(source):
        m = mask[_order(source, time_s, s)].astype(int)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], m, [0]])))
        out += [(int(s), int(a), int(b)) for a, b in zip(edges[::2], edges[1::2])]
    return out


def time_ranges(mask: np.ndarray, source: np.ndarray, time_s: np.ndarray) -> list[tuple[int, float, float]]:
    """(source, start s, end s) of the stretches where `mask` holds."""
    out = []
    for s, a, b in stretches(mask, source, time_s):
        t = time_s[_order(source, time_s, s)]
        out.append((s, float(t[a]), float(t[b - 1])))
    return out
