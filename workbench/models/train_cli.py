"""From dataset folders and a preference file to a trained model: the checks a user's input needs first."""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from ..datasets import load
from ..errors import WorkbenchError
from ..hashing import sha256
from .model import PaternModel
from .preferences import Preferences
from .training import TrainConfig, TrainingData, train


def labeled_data(paths: list[str], prefs: Preferences, prefs_path: object) -> tuple[TrainingData, list[str], dict]:
    ds = load(paths if len(paths) > 1 else paths[0])
    labels = ds.labels
    labeled = np.array([t is not None for t in labels])
    if not labeled.any():
        raise WorkbenchError("no labeled samples; ingest with --terrain or --labels", ", ".join(map(str, paths)))
    present = sorted({t for t in labels if t is not None})
    ranked = set(prefs.terrains)
    missing = [t for t in present if t not in ranked]
    absent = [t for t in prefs.terrains if t not in present]
    if missing:
        also = f"; it ranks {', '.join(absent)}, which the data lacks (a typo?)" if absent else ""
        raise WorkbenchError(f"the data has terrain(s) the ranking omits: {', '.join(missing)}{also}", prefs_path)
    if absent:
        raise WorkbenchError(f"ranks terrain(s) absent from the data: {', '.join(absent)} "
                             f"(the data has {', '.join(present)})", prefs_path)
    if len(present) < 2:
        raise WorkbenchError(f"needs at least two terrains to learn from, the data has {present[0]} only",
                             ", ".join(map(str, paths)))
    idx = np.flatnonzero(labeled)
    data = TrainingData(np.asarray(ds.patches[idx]), ds.views[idx], ds.features[idx],
                        np.array([labels[i] for i in idx], dtype=object).astype(str),
                        ds.samples["source"].to_numpy()[idx], ds.samples["time_s"].to_numpy()[idx])
    provenance = {
        "datasets": [{"path": str(p), "sha256": sha256(p), "n_samples": int(load(p).info.n_samples)}
                     for p in paths],
        "feature_groups": dict(ds.info.features.groups),
        "patch": ds.info.patch.to_dict(),
        "stage": "patern-",
        "ingest_config": ds.info.config,  # so that recordings given later (adapt) are ingested the same way
        "n_unlabeled_skipped": int((~labeled).sum()),
    }
    return data, list(ds.feature_names), provenance


def train_from_datasets(paths: list[str], prefs: Preferences, prefs_path: object, seed: int = 0,
                        epochs: int | None = None, log: Callable[[str], None] | None = None,
                        config: TrainConfig | None = None) -> PaternModel:
    data, names, provenance = labeled_data(paths, prefs, prefs_path)
    cfg = config or TrainConfig()
    caps = {"epochs": epochs, "utility_epochs": min(epochs, cfg.utility_epochs)} if epochs else {}
    cfg = dataclasses.replace(cfg, seed=seed, **caps)
    provenance["preferences_file"] = str(prefs_path)
    return train(data, prefs, names, cfg, provenance, log=log)
