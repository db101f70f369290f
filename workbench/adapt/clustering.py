"""Cluster the novel samples by how they feel, choosing the number of clusters from the data.

The coordinates are φ_pro together with the measured features (standardised by the known terrains' own spread,
reduced by PCA), each block scaled to unit variance: f_pro was trained on the known terrains only and can fold two
unfamiliar feels onto one spot (mud and bush both land by marble rocks), which the features still tell apart."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from sklearn.cluster import KMeans
from sklearn.decomposition import PCA
from sklearn.metrics import silhouette_score


@dataclass(frozen=True)
class ClusterConfig:
    """How the novel samples are clustered in Φ_pro."""

    max_k: int = 8  # most clusters tried (k-means, k = 2..max_k, best silhouette, as STERLING)
    min_silhouette: float = 0.5  # below this, the novel samples are taken as one cluster
    min_size: int = 5  # smaller clusters are noise...
    min_fraction: float = 0.03  # ...as are those under this fraction of the novel samples
    n_init: int = 10  # k-means restarts


def feel_coordinates(phi_pro: np.ndarray, z_features: np.ndarray, n_components: int = 8) -> np.ndarray:
    blocks = [phi_pro]
    if len(z_features) > n_components:
        blocks.append(PCA(n_components=n_components, svd_solver="full").fit_transform(z_features))
    return np.hstack([b / (np.sqrt((b - b.mean(0)).var(0).sum()) + 1e-9) for b in blocks])


def cluster(phi: np.ndarray, cfg: ClusterConfig, seed: int) -> tuple[np.ndarray, dict]:
    """Labels (-1: noise) of points `phi` and how k was chosen."""
    n = len(phi)
    if n < 2 * cfg.min_size:
        return np.zeros(n, int), {"k": 1, "silhouette": None, "tried": {}}
    tried: dict[int, float] = {}
    best: tuple[float | None, int, np.ndarray] = (None, 1, np.zeros(n, int))
    for k in range(2, min(cfg.max_k, n // cfg.min_size) + 1):
        labels = KMeans(n_clusters=k, n_init=cfg.n_init, random_state=seed).fit_predict(phi)
        score = float(silhouette_score(phi, labels))
        tried[k] = round(score, 4)
        if best[0] is None or score > best[0]:
            best = (score, k, labels)
    best_score, k, labels = best
    if best_score is None or best_score < cfg.min_silhouette:
        k, labels = 1, np.zeros(n, int)
    labels = labels.copy()
    small = max(cfg.min_size, int(np.ceil(cfg.min_fraction * n)))
    for c in np.unique(labels):
        if (labels == c).sum() < small:
            labels[labels == c] = -1
    # Renumber by first appearance so that names do not depend on k-means' arbitrary cluster ids.
    order = [c for c in dict.fromkeys(labels.tolist()) if c >= 0]
    remap = {c: i for i, c in enumerate(order)}
    return np.array([remap.get(c, -1) for c in labels]), {"k": k, "silhouette": best_score, "tried": tried}
