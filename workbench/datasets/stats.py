"""Small summaries of a dataset's labels and features, shared by the writer, the reader and `describe`."""

from __future__ import annotations

from collections import Counter
from typing import Iterable

import numpy as np

NULL_KEY = "null"  # JSON key under which unlabeled samples are counted (JSON objects cannot have a null key)


def per_terrain_counts(labels: Iterable[str | None]) -> dict[str | None, int]:
    """Samples per terrain, sorted by name, with unlabeled samples (None) last; only terrains present appear."""
    counts = Counter(labels)
    out: dict[str | None, int] = {t: counts[t] for t in sorted(t for t in counts if t is not None)}
    if None in counts:
        out[None] = counts[None]
    return out


def counts_to_json(counts: dict[str | None, int]) -> dict[str, int]:
    """`per_terrain_counts` with None spelled as the "null" key, ready for json.dumps."""
    return {NULL_KEY if t is None else t: int(n) for t, n in counts.items()}


def feature_stats(features: np.ndarray) -> dict[str, np.ndarray]:
    """Per-feature mean and (population) std of an [N, F] array, in float64; NaN for an empty array."""
    features = np.asarray(features)
    if features.ndim != 2:
        raise ValueError(f"features must be 2-D [N, F], not shape {features.shape}")
    if features.shape[0] == 0:
        nan = np.full(features.shape[1], np.nan)
        return {"mean": nan, "std": nan.copy()}
    # float64 so that summing many float32 rows does not lose precision.
    x = features.astype(np.float64, copy=False)
    return {"mean": x.mean(axis=0), "std": x.std(axis=0)}
