"""A dataset review: a grid of sample patches per terrain, and the dataset in each model's latent spaces."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr

from ..datasets import Dataset
from ..datasets import load as load_dataset
from ..models.data import check_schema
from . import blueprint, colors
from .latent import subsample
from .scene import SPACES, Reviewed, embed, fit_spaces, known_data, load_models, log_spaces, same_source
from .sink import RrdSink

GRID = 8  # patches per side of each terrain's grid


@dataclass
class DatasetSummary:
    """What a dataset review logged."""

    source: str
    n_samples: int
    terrains: dict[str, int]  # grid name -> samples of it
    models: list[str]
    bytes: int = 0
    notes: list[str] = field(default_factory=list)

    def describe(self) -> str:
        per = ", ".join(f"{t} {n}" for t, n in self.terrains.items())
        return (f"review of dataset {self.source} ({self.n_samples} samples: {per}) with {' vs '.join(self.models)}: "
                f"{self.bytes / 1e6:.1f} MB")


def patch_grid(patches: np.ndarray, views: np.ndarray, n: int = GRID, seed: int = 0) -> np.ndarray:
    """(n·S, n·S, 3) RGB: up to n² samples' first valid view, spread evenly over the set (in order)."""
    s = patches.shape[2]
    out = np.zeros((n * s, n * s, 3), np.uint8)
    idx = np.unique(np.linspace(0, len(patches) - 1, min(n * n, len(patches))).round().astype(int)) \
        if len(patches) else np.zeros(0, int)
    for k, i in enumerate(idx):
        v = int(np.argmax(views[i]))
        r, c = divmod(k, n)
        out[r * s:(r + 1) * s, c * s:(c + 1) * s] = patches[i, v]
    return out


def _cluster_colors(m: Reviewed, ds: Dataset, idx: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Samples of a PATERN⁺ model's novel clusters in the colour of the cluster's extrapolation decision."""
    src = ds.samples["source"].to_numpy()[idx]
    t = ds.samples["time_s"].to_numpy()[idx]
    for c in m.clusters:
        for r in c.time_ranges:
            for k, info in enumerate(ds.info.sources):
                if same_source(r.source, Path(info.path)):
                    cols[(src == k) & (t >= r.start_s) & (t <= r.end_s)] = colors.decision_color(c)
    return cols


def _slug(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name)


def review_dataset(source: str, model_paths: list[str], out: str | Path | None, *,
                   known_paths: list[str] | None = None, spawn: bool = False, per_terrain: int = 250
                   ) -> DatasetSummary:
    """Write a rerun review of a dataset: sample patches per terrain and the data in each model's latent spaces."""
    models = load_models(model_paths)
    ds = load_dataset(source)
    check_schema(models[0].model, ds, source)
    src_names = [Path(x.path).stem for x in ds.info.sources]
    source_idx = ds.samples["source"].to_numpy()
    # Unlabeled samples are grouped by recording: a novel set's logs are usually one terrain each.
    labels = np.array([t if t is not None else f"unlabeled · {src_names[s]}" for t, s in zip(ds.labels, source_idx)],
                      dtype=object)
    names = list(dict.fromkeys(sorted(set(labels.tolist()))))
    idx = subsample(labels, per_terrain)
    patches, views, feats = np.asarray(ds.patches[idx]), ds.views[idx], ds.features[idx]
    known, notes = known_data(models, known_paths, per_terrain)
    sink = RrdSink(out, "workbench_review_dataset", blueprint.dataset([_slug(t) for t in names],
                                                                       [(m.id, m.name) for m in models]), spawn=spawn)
    with sink:
        rec = sink.rec
        for t in names:
            sel = np.flatnonzero(labels == t)
            rec.log(f"patches/{_slug(t)}", rr.Image(patch_grid(np.asarray(ds.patches[sel]), ds.views[sel])),
                    static=True)
        for m in models:
            phi = embed(m.model, patches, views, feats)
            kphi = embed(m.model, known.patches, known.views, known.features) if known is not None else None
            projs = fit_spaces(m, kphi if kphi is not None else phi, phi)
            log_spaces(rec, m, projs, known, kphi)
            cols = _cluster_colors(m, ds, idx, colors.terrain_colors([t if t in ds.terrains else None
                                                                       for t in labels[idx]]))
            for space in SPACES:
                rec.log(f"latent/{m.id}/{space}/dataset", rr.Points3D(projs[space](phi[space]), colors=cols,
                                                                       radii=0.015), static=True)
        summary = DatasetSummary(source, len(ds), {t: int((labels == t).sum()) for t in names},
                                 [m.name for m in models], notes=notes)
        summary.bytes = sink.close()
    return summary
