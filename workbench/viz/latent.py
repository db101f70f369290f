"""The learned spaces in 3-D: a PCA fitted once on the known data's embeddings, applied to everything else."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Projection:
    mean: np.ndarray  # (D,)
    axes: np.ndarray  # (3, D): principal axes (zero rows where the data has fewer dimensions)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, np.float64).reshape(-1, self.mean.shape[0])
        return ((x - self.mean) @ self.axes.T).astype(np.float32)


def fit(x: np.ndarray) -> Projection:
    """PCA to 3-D of `x` (N, D); a fixed fit, so points logged at different times share one frame."""
    from sklearn.decomposition import PCA

    x = np.asarray(x, np.float64)
    d = x.shape[1]
    axes = np.zeros((3, d))
    k = min(3, d, max(len(x) - 1, 0))
    if k == 0:
        return Projection(x.mean(0) if len(x) else np.zeros(d), axes)
    pca = PCA(n_components=k, svd_solver="full", random_state=0).fit(x)
    comps = pca.components_
    # PCA's sign is arbitrary; fix it so the same data always gives the same picture.
    comps = comps * np.sign(comps[np.arange(k), np.abs(comps).argmax(1)])[:, None]
    axes[:k] = comps
    return Projection(pca.mean_, axes)


def subsample(labels: np.ndarray, per_label: int, seed: int = 0) -> np.ndarray:
    """Indices of at most `per_label` samples of every label (all of a smaller one), sorted: enough to show
    each cluster's shape without a known set of many minutes flooding the file."""
    rng = np.random.default_rng(seed)
    keep = []
    for lab in dict.fromkeys(labels.tolist()):
        idx = np.flatnonzero(labels == lab)
        keep.append(idx if len(idx) <= per_label else rng.choice(idx, per_label, replace=False))
    return np.sort(np.concatenate(keep)) if keep else np.zeros(0, int)
