"""The adapt report: what adaptation found and decided (`--report` writes it as JSON with these keys), as text."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..models.meta import CalibrationRecord, ClusterReport, InSampleMetrics, OperatorAnswer, OutOfSample, TimeRange

SIGNAL_NAMES = {"utility_gap": "utility gap", "vis_distance": "Φ_vis distance"}


@dataclass
class SourceNovelty:
    """How much of one novel source is visually novel, under the rule and by each signal on its own."""

    source: str
    n_samples: int
    novel_fraction: float
    novel_fraction_by_signal: dict[str, float]


@dataclass
class AdaptReport:
    """What adaptation decided and measured (`adapt --report`'s JSON)."""

    model: str  # the base model's folder
    known: list[str]
    novel: list[str]
    mu: float
    rule: str
    feature_guard: bool  # whether the guard took part (never under the paper's rule)
    keep_familiar: bool
    calibration: CalibrationRecord
    n_novel_samples: int  # samples in the novel sources
    n_flagged: int  # of them, visually novel
    novel_stretches: list[TimeRange]
    per_source: list[SourceNovelty]
    clusters: list[ClusterReport] = field(default_factory=list)
    metrics_out_of_sample: OutOfSample | None = None
    clustering: dict[str, Any] | None = None  # how k was chosen: k, silhouette, the scores tried
    n_noise: int | None = None  # flagged samples in no cluster
    needs_operator_label: list[str] | None = None  # the no_match clusters
    familiar: dict[str, int] | None = None  # familiar samples retrained, per known terrain
    retrained: bool | None = None
    metrics_before: InSampleMetrics | None = None
    metrics_after: InSampleMetrics | None = None
    answers: list[OperatorAnswer] | None = None  # an operator's, that replaced decisions (`workbench label`)
    balance: str | None = None  # retraining's sampling: clusters | none
    novel_split: str | None = None  # how extrapolated clusters were split in retraining: train | stretches
    anchor: str | None = None  # the retrained utility's level: base | none
    level_shift: float | None = None  # what anchoring subtracted from u_vis's last bias (None: not anchored)
    warnings: list[str] = field(default_factory=list)  # clusters too small to carry their preference


def format_report(report: AdaptReport) -> str:
    """The report as `workbench adapt` prints it: the novelty, the cluster table, the retraining, the metrics."""
    guard = "on" if report.feature_guard else "off"
    lines = [f"{report.n_flagged} of {report.n_novel_samples} samples are visually novel "
             f"(rule {report.rule}, feature guard {guard})"]
    for s in report.per_source:
        own = ", ".join(f"{SIGNAL_NAMES[k]} {f:.0%}" for k, f in s.novel_fraction_by_signal.items())
        lines.append(f"  {s.source}: {s.novel_fraction:.0%} of {s.n_samples} samples novel (on its own: {own})")
    if report.clusters:
        lines += _clusters(report)
    for key, m in (("metrics before", report.metrics_before), ("metrics after", report.metrics_after)):
        if m is not None:
            lines.append(f"in-sample {key}: novel {m.novel_fraction:.0%}, (u_vis-u_pro)² "
                         f"{m.disagreement_mean:.3f}, u_vis ranking {m.rank_acc_vis:.1%}")
    if report.metrics_out_of_sample is not None:
        lines += _out_of_sample(report.metrics_out_of_sample)
    return "\n".join(lines)


def _clusters(report: AdaptReport) -> list[str]:
    rows = [["cluster", "samples", "novelty", "nearest known", "Φ_pro dist", "μ", "feel dist", "decision",
             "decided by", "rank"]]
    for c in report.clusters:
        # With the guard off the feature distance is still shown, but nothing was held against it.
        limit = f"{c.feature_guard:.2f}" if report.feature_guard else "off"
        rows.append([c.name, str(c.n_samples), f"{c.novelty_mean:.3f}", c.nearest_known, f"{c.distance:.2f}",
                     f"{c.threshold:g}", f"{c.feature_distance:.2f}/{limit}", c.decision, c.decided_by,
                     str(c.assigned_rank or "-")])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  " + "  ".join(x.ljust(w) for x, w in zip(r, widths)) for r in rows]
    for c in report.clusters:
        ranges = ", ".join(f"{t.source} {t.start_s:.1f}-{t.end_s:.1f} s" for t in c.time_ranges[:4])
        lines.append(f"  {c.name}: {c.reason}; {ranges}")
    if report.needs_operator_label:
        lines.append("needs an operator's label: " + ", ".join(report.needs_operator_label))
    if report.familiar:
        lines.append("familiar samples retrained with their known terrain: "
                     + ", ".join(f"{t} {n}" for t, n in report.familiar.items()))
    accounted = [c for c in report.clusters if c.n_train is not None]
    if accounted:
        shift = "" if report.level_shift is None else f", u_vis level moved {-report.level_shift:+.2f} to the base's"
        lines.append(f"in retraining (novel clusters split: {report.novel_split}, sampling balanced by: "
                     f"{report.balance}{shift}):")
        lines += [f"  {c.name}: {c.n_samples} samples, {c.seconds:.1f} s, {c.metres:.1f} m -> {c.n_train} train, "
                  f"{c.n_val} validation, {c.n_dropped} dropped by the guard" for c in accounted]
    lines += report.warnings
    return lines


def _out_of_sample(oos: OutOfSample) -> list[str]:
    lines = [f"out-of-sample metrics on {len(oos.datasets)} held-out dataset(s), "
             f"{oos.before.n_samples} labeled samples:"]
    for key, m in (("before", oos.before), ("after", oos.after)):
        if m is not None:
            acc = "n/a (one rank)" if m.rank_acc_vis is None else f"{m.rank_acc_vis:.1%}"
            costs = ", ".join(f"{t} {c:.3f}" for t, c in m.cost_by_terrain.items())
            lines.append(f"  {key}: u_vis ranking {acc}, novel {m.novel_fraction:.0%}, mean cost {costs}")
    return lines
