"""Out-of-sample metrics of a model: labeled recordings that adaptation never saw, ranked by the true preferences."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..datasets import load as load_dataset
from ..datasets.reader import concatenate
from ..errors import WorkbenchError
from ..hashing import sha256
from ..models import metrics as M
from ..models.data import check_schema, training_data
from ..models.meta import DatasetRef, HeldOutMetrics
from ..models.model import PaternModel
from ..models.preferences import Preferences
from ..models.training import TrainingData
from . import novelty as N


@dataclass
class HeldOut:
    data: TrainingData  # the labeled samples only, each dataset's sources numbered apart
    ranks: np.ndarray  # per sample: the truth's rank of its label (0 = most preferred)
    truth: Preferences
    datasets: list[DatasetRef]  # each dataset, in the order given


def load_heldout(datasets: list[str], truth: Preferences, model: PaternModel) -> HeldOut:
    """The held-out datasets, checked against the model's schema and the truth's ranking, one by one so that an
    error names the dataset."""
    if not datasets:
        raise WorkbenchError("no held-out dataset given")
    parts = []
    for path in datasets:
        ds = load_dataset(path)
        check_schema(model, ds, path)
        if not ds.terrains:
            raise WorkbenchError("no labeled samples; held-out data needs its terrains labeled (ingest with "
                                 "--terrain or --labels)", path)
        unranked = [t for t in ds.terrains if t not in truth.rank]
        if unranked:
            raise WorkbenchError(f"held-out terrain(s) the truth does not rank: {', '.join(unranked)} (it ranks "
                                 f"{', '.join(truth.terrains)})", path)
        parts.append(ds)
    ds = parts[0] if len(parts) == 1 else concatenate(parts)
    labels = ds.labels
    # Unlabeled stretches of a held-out log have no true rank to be measured against: they are left out.
    idx = np.flatnonzero([t is not None for t in labels])
    data = training_data(ds, idx, labels[idx].astype(str))
    return HeldOut(data, np.array([truth.rank[t] for t in data.labels]), truth,
                   [DatasetRef(str(p), sha256(p)) for p in datasets])


def metrics_of(model: PaternModel, held: HeldOut, novelty_cfg: N.NoveltyConfig, cal: N.Calibration,
               rule: str = "workbench") -> HeldOutMetrics:
    """`model` on `held`: u_vis ranking accuracy by the true ranks (None with a single rank), the fraction it
    flags novel under `rule` with its own calibration `cal`, and its mean cost exp(−u_vis) per terrain."""
    d = held.data
    sc = N.scores(model, d.patches, d.views, d.features, cal)
    flagged = N.flag(sc, cal, d.source, d.time_s, novelty_cfg, rule)
    acc = M.ranking_accuracy(sc.u_vis, held.ranks)
    cost = np.exp(-sc.u_vis)
    terrains = sorted(set(d.labels.tolist()), key=lambda t: (held.truth.rank[t], t))
    return HeldOutMetrics(int(len(d.labels)), None if np.isnan(acc) else acc, float(flagged.mean()),
                          {t: float(cost[d.labels == t].mean()) for t in terrains})


def heldout_metrics(model: PaternModel, datasets: list[str], truth: Preferences, novelty_cfg: N.NoveltyConfig,
                    cal: N.Calibration, rule: str = "workbench") -> HeldOutMetrics:
    """`metrics_of` on the labeled `datasets`, loaded here (to measure several models, load once and call
    `metrics_of`)."""
    return metrics_of(model, load_heldout(datasets, truth, model), novelty_cfg, cal, rule)
