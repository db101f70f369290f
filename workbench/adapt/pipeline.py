"""PATERN⁺: novelty on new data, clusters of its feel, extrapolated preferences (or an operator's answers), and the
visual side retrained."""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..datasets import load as load_dataset
from ..datasets.patch_store import concat_patches, take_rows
from ..errors import WorkbenchError
from ..hashing import sha256
from ..models import load as load_model
from ..models import metrics as M
from ..models.data import check_schema, dataset_ref, ingest_config_of, labeled_data
from ..models.meta import (
    Adaptation,
    ClusterReport,
    InSampleMetrics,
    LatentCluster,
    ModelMeta,
    NovelSource,
    OperatorAnswer,
    OutOfSample,
    TimeRange,
)
from ..models.model import PaternModel
from ..models.preferences import Preferences
from ..models.training import TrainConfig, TrainingData, config_of, split, train
from . import answers as A
from . import novelty as N
from .choices import ANCHORS, BALANCE, DEFAULT_ANCHOR, DEFAULT_BALANCE, DEFAULT_NOVEL_SPLIT, NOVEL_SPLITS
from .clustering import ClusterConfig, cluster, feel_coordinates
from .extrapolate import FeelReference, decide
from .heldout import load_heldout, metrics_of
from .report import AdaptReport, SourceNovelty
from .sources import load_novel


@dataclass(frozen=True)
class AdaptConfig:
    """PATERN⁺'s adaptation settings: the thresholds, the rule and the workbench's deviations."""

    mu: float = 1.0  # extrapolation threshold in Φ_pro: the triplet margin (the paper)
    seed: int = 0  # clustering and retraining
    novelty: N.NoveltyConfig = field(default_factory=N.NoveltyConfig)
    clusters: ClusterConfig = field(default_factory=ClusterConfig)
    # Retrain on the new logs' familiar samples too (not novel; labeled with the known terrain nearest in Φ_pro,
    # within μ): retrained from scratch, f_vis and u_vis would otherwise guess on ground PATERN⁻ judged right,
    # e.g. night grass beside night pebbles, which then look alike to the new model.
    keep_familiar: bool = True
    # Which signals and tests decide: "paper", the paper's alone ((u_vis − u_pro)² over τ for novelty, the nearest
    # known cluster in Φ_pro within μ for extrapolation), or "workbench" (novel also by the Φ_vis distance, which
    # catches a terrain whose two utilities agree, and extrapolated only inside the feature guard).
    rule: str = "workbench"
    # Under rule="workbench", also require a cluster's mean features near the terrain it lands by in Φ_pro: f_pro
    # saw only the known terrains and can map an unfamiliar feel into a known cluster (mud by marble rocks).
    feature_guard: bool = True
    device: str = "cpu"  # where f_vis, u_vis and u_pro retrain: cpu | cuda
    # Retraining's triplets and ranking pairs: "clusters" draws every label of the aggregated set (each known
    # terrain, each extrapolated cluster) equally often; "none" draws samples uniformly (the paper). A deviation,
    # with its ablation row (`evaluate --ablations`): a few metres of novel terrain among hundreds of known samples
    # touch a few percent of uniform pairs, and u_vis does not move.
    balance: str = DEFAULT_BALANCE
    # How an extrapolated cluster's samples are split in retraining: "train", all of them train (validation and
    # early stopping stay on the known terrains and the familiar samples), or "stretches", the ordinary rule (the
    # end of each stretch to validation, a guard before it), which can leave a cluster of a few metres with none.
    novel_split: str = DEFAULT_NOVEL_SPLIT
    # The retrained u_vis's level: "base", shifted so that the known data's mean utility is the base model's (the
    # ranking loss leaves the level free, and exp(-u) is read against distance by the planner: adapted in world 1
    # of environment 2, every terrain came out ~8× cheaper than PATERN⁻ made it); "none", as retraining left it.
    anchor: str = DEFAULT_ANCHOR
    # An extrapolated cluster with fewer training samples than this is named in a warning (what to record more of).
    min_train_samples: int = 50

    def __post_init__(self) -> None:
        if self.rule not in N.RULES:
            raise WorkbenchError(f"rule must be one of {', '.join(N.RULES)}, not {self.rule!r}")
        if self.balance not in BALANCE:
            raise WorkbenchError(f"balance must be one of {', '.join(BALANCE)}, not {self.balance!r}")
        if self.anchor not in ANCHORS:
            raise WorkbenchError(f"anchor must be one of {', '.join(ANCHORS)}, not {self.anchor!r}")
        if self.novel_split not in NOVEL_SPLITS:
            raise WorkbenchError(f"novel_split must be one of {', '.join(NOVEL_SPLITS)}, not {self.novel_split!r}")

    @property
    def guard(self) -> bool:
        """Whether the feature guard takes part: the paper's rule is μ alone, whatever `feature_guard` says."""
        return self.rule == "workbench" and self.feature_guard


def adapt(model_path: str, known: list[str], sources: list[str], cfg: AdaptConfig, *,
          log: Callable[[str], None] | None = None, retrain: bool = True, heldout: list[str] | None = None,
          truth: Preferences | None = None, answers: list[OperatorAnswer] | None = None,
          digests: list[str] | None = None) -> tuple[PaternModel | None, AdaptReport]:
    """Adapt a model to new, unlabeled data (PATERN⁺), as `workbench adapt` does.

    Args:
        model_path: the PATERN⁻ model folder.
        known: the labeled datasets the model was trained on.
        sources: the new data: datasets or recordings (ingested on the fly).
        cfg: the adaptation settings (`AdaptConfig()`: the workbench's defaults).
        log: called with each line of progress.
        retrain: False stops after the decisions (a dry run).
        heldout: labeled datasets adaptation never sees, on which both models are measured by `truth`.
        truth: the true ranking of the held-out terrains (out-of-sample metrics).
        answers: an operator's, replacing the decisions for their clusters (`workbench label`).
        digests: the novel sources' sha256 as a model recorded them; a source of other bytes is refused.

    Returns:
        (PATERN⁺, or None when nothing is novel or nothing could be extrapolated; the report).

    Raises:
        WorkbenchError: for data the model cannot read, or settings no adaptation can run with.
    """
    if not cfg.mu > 0:
        raise WorkbenchError(f"the extrapolation threshold mu must be positive, not {cfg.mu}")
    if heldout and truth is None:
        raise WorkbenchError("held-out data needs the true ranking of its terrains")
    base = load_model(model_path)
    held = load_heldout(heldout, truth, base) if heldout and truth is not None else None  # checked before the work
    prefs = base.preferences
    kds = load_dataset(known if len(known) > 1 else known[0])  # loading several checks they agree with each other
    check_schema(base, kds, ", ".join(known))
    present = {t for t in kds.labels if t is not None}
    # The known data may hold fewer terrains than the model ranks; the ranking it is checked against shrinks.
    kdata, _ = labeled_data(known, prefs.restricted(present), model_path)
    tcfg = dataclasses.replace(config_of(base.meta), seed=cfg.seed, device=cfg.device, balance=cfg.balance)
    _, va = split(kdata, tcfg)
    known_before = N.scores(base, take_rows(kdata.patches, va), kdata.views[va], kdata.features[va])
    cal = N.calibrate(base, known_before, kdata.labels[va], kdata.source[va], kdata.time_s[va], cfg.novelty)
    with tempfile.TemporaryDirectory(prefix="workbench-adapt-") as tmp:
        novel = load_novel(sources, base, Path(tmp))
    for src, got, want in zip(sources, novel.digests, digests or []):
        if got != want:
            raise WorkbenchError("not the novel source the model was adapted on (its sha256 differs from the one "
                                 "model.json records)", src)
    d = novel.data
    before = N.scores(base, d.patches, d.views, d.features, cal)
    flagged = N.flag(before, cal, d.source, d.time_s, cfg.novelty, cfg.rule)
    by_signal = N.flag_by_signal(before, cal, d.source, d.time_s, cfg.novelty)
    report = AdaptReport(
        model=model_path, known=known, novel=sources, mu=cfg.mu, rule=cfg.rule, feature_guard=cfg.guard,
        keep_familiar=cfg.keep_familiar, calibration=cal.record(), n_novel_samples=int(len(flagged)),
        balance=cfg.balance, novel_split=cfg.novel_split, anchor=cfg.anchor,
        n_flagged=int(flagged.sum()), novel_stretches=_ranges(flagged, d.source, d.time_s, novel.names),
        per_source=[SourceNovelty(novel.names[s], int((d.source == s).sum()), float(flagged[d.source == s].mean()),
                                  {k: float(m[d.source == s].mean()) for k, m in by_signal.items()})
                    for s in range(len(novel.names))])
    if held is not None:
        report.metrics_out_of_sample = OutOfSample(held.datasets, metrics_of(base, held, cfg.novelty, cal, cfg.rule))
    if log:
        by_vis = "vis_distance" in N.RULES[cfg.rule]
        vis = f" or Φ_vis distance > {cfg.novelty.factor}x a known radius" if by_vis else ""
        log(f"novelty ({cfg.rule} rule): {flagged.sum()} of {len(flagged)} samples are visually novel "
            f"(thresholds: (u_vis-u_pro)² > {cal.tau_u:.3f}{vis})")
    if not flagged.any():
        return None, report
    idx = np.flatnonzero(flagged)
    feel = FeelReference.fit(base.normalize(kdata.features), kdata.labels)
    x = base.normalize(d.features)
    labels, how = cluster(feel_coordinates(before.phi_pro[idx], x[idx] / feel.scale), cfg.clusters, cfg.seed)
    report.clustering = how
    report.n_noise = int((labels < 0).sum())
    known_pro = base.meta.clusters_in("pro")
    members_of = [idx[labels == c] for c in range(labels.max() + 1)]
    for c, members in enumerate(members_of):
        dec = decide(before.phi_pro[members], x[members], known_pro, feel, cfg.mu, cfg.guard)
        name = f"novel-{c + 1}≈{dec.assigned_terrain}" if dec.assigned_terrain else f"novel-{c + 1}"
        mask = np.zeros(len(d.source), bool)
        mask[members] = True
        report.clusters.append(ClusterReport(
            name=name, sources=sorted({novel.names[s] for s in d.source[members]}, key=novel.names.index),
            time_ranges=_ranges(mask, d.source, d.time_s, novel.names), n_samples=int(len(members)),
            novelty_mean=float(before.disagreement[members].mean()),
            vis_distance_mean=float(before.vis_distance[members].mean()), nearest_known=dec.nearest_known,
            distance=dec.distance, threshold=cfg.mu, distances=dec.distances, feature_distance=dec.feature_distance,
            feature_guard=dec.feature_guard, decision=dec.decision, decided_by=dec.decided_by,
            assigned_terrain=dec.assigned_terrain, reason=dec.reason))
    plus_prefs = A.apply(report.clusters, prefs, list(answers or []))  # names and ranks the clusters
    report.answers = list(answers) if answers else None
    new_labels = np.array([""] * len(d.source), dtype=object)
    for placed, members in zip(report.clusters, members_of):
        if placed.assigned_rank is not None:
            new_labels[members] = placed.name
    report.needs_operator_label = [c.name for c in report.clusters if c.decision == "no_match"]
    extrapolated = new_labels != ""  # or labeled by the operator
    if cfg.keep_familiar:
        familiar = _familiar(before.phi_pro, ~flagged, known_pro, cfg.mu)
        new_labels[familiar != ""] = familiar[familiar != ""]
        report.familiar = {t: int((familiar == t).sum()) for t in sorted(set(familiar.tolist()) - {""})}
    use = np.flatnonzero(new_labels != "")
    if not extrapolated.any() or not retrain:
        report.retrained = False
        return None, report
    agg = TrainingData(concat_patches([kdata.patches, take_rows(d.patches, use)]),
                       np.concatenate([kdata.views, d.views[use]]),
                       np.concatenate([kdata.features, d.features[use]]),
                       np.concatenate([kdata.labels, new_labels[use].astype(str)]),
                       np.concatenate([kdata.source, d.source[use] + kdata.source.max() + 1]),
                       np.concatenate([kdata.time_s, d.time_s[use]]))
    train_only = np.concatenate([np.zeros(len(kdata.labels), bool), extrapolated[use]]) \
        if cfg.novel_split == "train" else None
    _account(report, members_of, use, agg, tcfg, train_only, len(kdata.labels), spacing_m(base))
    for small in report.clusters:
        if small.assigned_rank is not None and (small.n_train or 0) < cfg.min_train_samples:
            msg = (f"warning: {small.name} retrains on {small.n_train} samples ({small.metres or 0:.1f} m walked, "
                   f"{small.seconds or 0:.1f} s), under {cfg.min_train_samples}: its preference may not carry "
                   f"to the patches; record ≥ {(cfg.min_train_samples - (small.n_train or 0)) * spacing_m(base):.1f} "
                   f"m more of the terrain at {small.sources[0]} {small.time_ranges[0].start_s:.1f} s")
            report.warnings.append(msg)
            if log:
                log(msg)
    b = base.meta
    # The known datasets it retrains on (the base's own, unless adapt was given others).
    draft = ModelMeta(preferences=plus_prefs.to_json(), feature_names=b.feature_names, stage="patern+",
                      datasets=[dataset_ref(k) for k in known], feature_groups=b.feature_groups, patch=b.patch,
                      ingest_config=b.ingest_config, preferences_file=b.preferences_file,
                      base_preferences=prefs.to_json())
    level = None
    if cfg.anchor == "base":  # the known samples' mean utility as the base model gives it
        level = (np.arange(len(kdata.labels)), float(base.embed_views(kdata.patches, kdata.views)[1].mean()))
    plus = train(agg, draft, tcfg, log=log, base=base, train_only=train_only, level=level)
    if plus.meta.training is not None:
        report.level_shift = plus.meta.training.history["u_vis"].get("level_shift")
    known_after = N.scores(plus, take_rows(kdata.patches, va), kdata.views[va], kdata.features[va])
    cal_after = N.calibrate(plus, known_after, kdata.labels[va], kdata.source[va], kdata.time_s[va], cfg.novelty)
    after = N.scores(plus, d.patches, d.views, d.features, cal_after)
    flagged_after = N.flag(after, cal_after, d.source, d.time_s, cfg.novelty, cfg.rule)
    ranks_novel = np.array([plus_prefs.rank[t] for t in new_labels[use]])
    ranks_known = np.array([plus_prefs.rank[t] for t in kdata.labels[va]])
    r = np.concatenate([ranks_novel, ranks_known])

    def in_sample(sc: N.Scores, ksc: N.Scores, fl: np.ndarray) -> InSampleMetrics:
        # In-sample: measured on the very samples the decisions labeled (see metrics_out_of_sample for fresh data).
        return InSampleMetrics(float(fl.mean()), float(sc.disagreement[use].mean()),
                               M.ranking_accuracy(np.concatenate([sc.u_vis[use], ksc.u_vis]), r))

    report.metrics_before = in_sample(before, known_before, flagged)
    report.metrics_after = in_sample(after, known_after, flagged_after)
    report.retrained = True
    if report.metrics_out_of_sample is not None and held is not None:
        report.metrics_out_of_sample.after = metrics_of(plus, held, cfg.novelty, cal_after, cfg.rule)
        report.metrics_out_of_sample.truth = held.truth.to_json()  # so that `label` can measure its model alike
    plus.meta.adaptation = Adaptation(
        base_model=model_path, calibration=report.calibration, clusters=report.clusters, base_metrics=b.metrics,
        novel_sources=[NovelSource(n, h) for n, h in zip(sources, novel.digests)], mu=cfg.mu, rule=cfg.rule,
        feature_guard=cfg.guard, keep_familiar=cfg.keep_familiar, familiar=report.familiar or {},
        balance=cfg.balance, novel_split=cfg.novel_split, anchor=cfg.anchor,
        metrics_before=report.metrics_before, metrics_after=report.metrics_after,
        metrics_out_of_sample=report.metrics_out_of_sample, seed=cfg.seed, base_sha256=sha256(model_path),
        answers=list(answers or []))
    return plus, report


def spacing_m(model: PaternModel) -> float:
    """The travelled distance between samples of the model's ingest (its recorded configuration)."""
    return float(ingest_config_of(model).sampling.spacing_m)


def _account(report: AdaptReport, members_of: list[np.ndarray], use: np.ndarray, agg: TrainingData,
             tcfg: TrainConfig, train_only: np.ndarray | None, n_known: int, spacing: float) -> None:
    """Each cluster's seconds and metres, and how many of its samples retraining's split trains on, validates on
    and drops (none are lost unsaid)."""
    tr, va = split(agg, tcfg, train_only)
    where = np.full(len(agg.labels), "dropped", dtype=object)
    where[tr], where[va] = "train", "val"
    row_of = {int(u): n_known + i for i, u in enumerate(use)}  # novel sample -> its row of the aggregated set
    for c, members in zip(report.clusters, members_of):
        c.seconds = round(sum(t.end_s - t.start_s for t in c.time_ranges), 2)
        c.metres = round(len(members) * spacing, 2)
        rows = [row_of[int(m)] for m in members if int(m) in row_of]
        got = where[rows] if rows else np.array([], dtype=object)
        c.n_train, c.n_val = int((got == "train").sum()), int((got == "val").sum())
        c.n_dropped = int((got == "dropped").sum())


def _ranges(mask: np.ndarray, source: np.ndarray, time_s: np.ndarray, names: list[str]) -> list[TimeRange]:
    return [TimeRange(names[s], a, b) for s, a, b in N.time_ranges(mask, source, time_s)]


def _familiar(phi_pro: np.ndarray, candidates: np.ndarray, known_pro: dict[str, LatentCluster],
              mu: float) -> np.ndarray:
    """Per sample: the known terrain nearest in Φ_pro within μ for the candidates, else ""."""
    terrains = sorted(known_pro)
    cents = np.array([known_pro[t].centroid for t in terrains])
    d = np.linalg.norm(phi_pro[:, None] - cents[None], axis=2)
    near = d.argmin(1)
    ok = candidates & (d[np.arange(len(d)), near] <= mu)
    return np.where(ok, np.array(terrains, dtype=object)[near], "").astype(object)
