"""What a model records beside its weights (`model.json`): ranking, features, data, training, clusters and, for a
PATERN⁺, the adaptation that made it; typed here, written with the documented keys."""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..records import keep_none

Metrics = dict[str, Any]  # name → value (floats, counts): the set differs per method, so it stays a table


@dataclass
class LatentCluster:
    """One known terrain in a latent space (Φ_vis or Φ_pro), from the training samples."""

    centroid: list[float]
    spread: float  # RMS distance of the samples to the centroid
    count: int


@dataclass
class DatasetRef:
    """An input dataset as the model saw it."""

    path: str
    sha256: str
    n_samples: int | None = None


@dataclass
class TrainingRecord:
    config: dict[str, Any]  # the TrainConfig (or RcaConfig) as a table
    history: dict[str, Any]  # per network: epochs, best validation loss, the per-epoch losses
    n_train: int
    n_val: int


@dataclass
class TimeRange:
    """A stretch of one source, in seconds from its start."""

    source: str
    start_s: float
    end_s: float


@dataclass
class ClusterReport:
    """One cluster of visually novel samples and what adaptation decided for it."""

    name: str  # novel-K; novel-K≈terrain when extrapolated, novel-K=terrain when an operator labeled it so
    sources: list[str]
    time_ranges: list[TimeRange]
    n_samples: int
    novelty_mean: float  # mean (u_vis − u_pro)² of its samples
    vis_distance_mean: float  # mean Φ_vis distance to the nearest known cluster, in units of its radius
    nearest_known: str  # in Φ_pro
    distance: float  # to it, in Φ_pro
    threshold: float  # μ
    distances: dict[str, float]  # to every known terrain, in Φ_pro
    feature_distance: float  # of the mean features from the nearest terrain's, in its spread
    feature_guard: float  # the limit on feature_distance
    decision: str  # "extrapolated", "no_match" or "labeled" (an operator's answer, `workbench label`)
    assigned_terrain: str | None = keep_none()
    assigned_rank: int | None = keep_none()  # 1 = most preferred
    reason: str = ""
    # The test that decided ("mu", "feature_guard", "mu+feature_guard") or "operator"; absent before 0.1
    decided_by: str = ""
    # What the cluster amounts to and where its samples went in retraining (absent in older models): seconds
    # of its time ranges, metres (samples × the ingest's sample spacing), and the retraining split's share.
    seconds: float | None = None
    metres: float | None = None
    n_train: int | None = None
    n_val: int | None = None
    n_dropped: int | None = None  # by the split's guard (windows overlapping validation)


@dataclass
class InSampleMetrics:
    """Measured on the very samples the decisions labeled, before or after retraining."""

    novel_fraction: float
    disagreement_mean: float
    rank_acc_vis: float
    scope: str = "in-sample"  # absent in models adapted before out-of-sample metrics existed


@dataclass
class HeldOutMetrics:
    """A model on labeled data adaptation never saw, ranked by the true preferences."""

    n_samples: int
    rank_acc_vis: float | None = keep_none()  # None with a single rank
    novel_fraction: float = 0.0
    cost_by_terrain: dict[str, float] = field(default_factory=dict)


@dataclass
class OutOfSample:
    datasets: list[DatasetRef]
    before: HeldOutMetrics
    after: HeldOutMetrics | None = None
    scope: str = "out-of-sample"
    truth: list[list[str]] | None = None  # the true ranking measured by (absent before `label` re-measured it)


@dataclass
class CalibrationRecord:
    tau_u: float  # the threshold on the smoothed (u_vis − u_pro)²
    vis_radius: dict[str, float]  # per known terrain: its own validation distance in Φ_vis


@dataclass
class NovelSource:
    source: str
    sha256: str


@dataclass
class OperatorAnswer:
    """An operator's answer for one novel cluster (`workbench label`): a known terrain's rank, or a rank group."""

    cluster: str  # novel-K, as adaptation numbered it
    terrain: str | None = keep_none()  # --as: it ranks as this known terrain
    rank: int | None = keep_none()  # --rank: the rank group it joined (1 = most preferred) of the ranking then
    by: str = "operator"
    replaced: str = ""  # the cluster's name before the answer, e.g. novel-2≈grass
    replaced_decision: str = ""  # and its decision: extrapolated, no_match or labeled


@dataclass
class Adaptation:
    """How a PATERN⁺ model was made from its base (`adapt`)."""

    base_model: str
    calibration: CalibrationRecord
    clusters: list[ClusterReport]
    base_metrics: Metrics | None = None
    novel_sources: list[NovelSource] = field(default_factory=list)
    mu: float = 1.0
    rule: str = "workbench"  # absent in models adapted before the paper's rule was selectable: the workbench's
    feature_guard: bool = True
    keep_familiar: bool = False  # absent before familiar samples were kept: they were not
    familiar: dict[str, int] = field(default_factory=dict)
    metrics_before: InSampleMetrics | None = None
    metrics_after: InSampleMetrics | None = None
    metrics_out_of_sample: OutOfSample | None = None
    seed: int = 0  # of clustering and retraining (absent before `label`: adapt's default)
    base_sha256: str | None = None  # of the base model's folder (absent before `label`)
    answers: list[OperatorAnswer] = field(default_factory=list)  # the operator's, in the order given
    balance: str = "none"  # retraining's sampling (absent before it was selectable: uniform, the paper's)
    novel_split: str = "stretches"  # (absent before it was selectable: the ordinary rule)
    anchor: str = "none"  # the utility level (absent before it was anchored: where retraining left it)


@dataclass
class ModelMeta:
    """`model.json` less what the model object itself holds (architecture, normalisation, format and version)."""

    preferences: list[list[str]]  # the ranking, best first; terrains within a group are equally preferred
    feature_names: list[str]
    stage: str = "patern-"  # patern-, patern+ or rca
    method: str | None = None  # "rca" for the RCA baseline; absent for PATERN
    metrics: Metrics = field(default_factory=dict)
    clusters: dict[str, dict[str, LatentCluster]] = field(default_factory=dict)  # "vis"/"pro" → terrain → cluster
    datasets: list[DatasetRef] = field(default_factory=list)
    feature_groups: dict[str, bool] = field(default_factory=dict)
    patch: dict[str, Any] | None = None  # the datasets' patch geometry
    ingest_config: dict[str, Any] | None = None  # so that recordings given later are ingested the same way
    preferences_file: str | None = None
    base_preferences: list[list[str]] | None = None  # PATERN⁺: its base's ranking
    n_unlabeled_skipped: int | None = None  # PATERN: unlabeled samples left out of training
    n_unlabeled: int | None = None  # RCA: unlabeled samples it learned from
    training: TrainingRecord | None = None
    versions: dict[str, str] = field(default_factory=dict)
    rca: dict[str, Any] | None = None  # RCA: the felt-cost features and their scale
    adaptation: Adaptation | None = None
    extra: dict[str, Any] = field(default_factory=dict)  # keys this version does not know, kept as read

    def clusters_in(self, space: str) -> dict[str, LatentCluster]:
        """The known terrains' clusters in Φ_`space` ("vis" or "pro"), empty if none were recorded."""
        return self.clusters.get(space, {})


def relocated(meta: ModelMeta, move: Callable[[str, bool], str]) -> ModelMeta:
    """A copy of `meta` with every path it records of its inputs passed through `move(path, optional)`: the datasets,
    the ranking's file and, for a PATERN⁺, its base model, novel sources (also inside the clusters'
    SOURCE:recording names) and held-out datasets. `save` and `load` use it to keep them relative to the model
    folder on disk. `optional`: the ranking's "file" may be a description instead (`evaluate` trains from one)."""
    m = copy.deepcopy(meta)
    for d in m.datasets:
        d.path = move(d.path, False)
    if m.preferences_file is not None:
        m.preferences_file = move(m.preferences_file, True)
    ad = m.adaptation
    if ad is None:
        return m
    ad.base_model = move(ad.base_model, False)
    moved = {s.source: move(s.source, False) for s in ad.novel_sources}
    for s in ad.novel_sources:
        s.source = moved[s.source]

    def rename(name: str) -> str:  # SOURCE, or SOURCE:recording inside a multi-recording dataset
        for old in sorted(moved, key=len, reverse=True):
            if name == old or name.startswith(old + ":"):
                return moved[old] + name[len(old):]
        return name

    for c in ad.clusters:
        c.sources = [rename(s) for s in c.sources]
        for t in c.time_ranges:
            t.source = rename(t.source)
    if ad.metrics_out_of_sample is not None:
        for d in ad.metrics_out_of_sample.datasets:
            d.path = move(d.path, False)
    return m
