"""PATERN⁺: novelty on new data, clusters of its feel, extrapolated preferences, and the visual side retrained."""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..config import from_dict
from ..datasets import load as load_dataset
from ..errors import WorkbenchError
from ..hashing import sha256
from ..ingest.config import IngestConfig
from ..models import load as load_model
from ..models import metrics as M
from ..models.model import PaternModel
from ..models.preferences import Preferences
from ..models.train_cli import labeled_data
from ..models.training import TrainingData, config_of, split, train
from . import novelty as N
from .clustering import ClusterConfig, cluster, feel_coordinates
from .extrapolate import FeelReference, decide


@dataclass(frozen=True)
class AdaptConfig:
    mu: float = 1.0  # extrapolation threshold in Φ_pro: the triplet margin (the paper)
    seed: int = 0  # clustering and retraining
    novelty: N.NoveltyConfig = field(default_factory=N.NoveltyConfig)
    clusters: ClusterConfig = field(default_factory=ClusterConfig)
    # Retrain on the new logs' familiar samples too (not novel; labeled with the known terrain nearest in Φ_pro,
    # within μ): retrained from scratch, f_vis and u_vis would otherwise guess on ground PATERN⁻ judged right,
    # e.g. night grass beside night pebbles, which then look alike to the new model.
    keep_familiar: bool = True


@dataclass
class Novel:
    data: TrainingData  # labels unused ("")
    names: list[str]  # per source index: the SOURCE as given (SOURCE:recording inside a multi-recording dataset)
    digests: list[str]  # per SOURCE


def ingest_config_of(model: PaternModel) -> IngestConfig:
    """The configuration the model's data was ingested with: new recordings are ingested the same way."""
    raw = dict(model.meta.get("ingest_config") or {})
    raw.pop("workbench_version", None)
    return from_dict(IngestConfig, raw)


def load_novel(sources: list[str], model: PaternModel, tmp: Path) -> Novel:
    """Datasets as they are; recordings ingested on the fly with the model's ingest configuration."""
    from ..ingest.pipeline import Labels, ingest

    parts, names, digests, sources_of = [], [], [], []
    for i, src in enumerate(sources):
        path = Path(src)
        if not (path / "info.json").is_file():
            out = tmp / f"novel-{i}"
            ingest([path], out, ingest_config_of(model), Labels())
            path = out
        ds = load_dataset(path)
        check_schema(model, ds, src)
        parts.append(ds)
        digests.append(sha256(path))
        # Time ranges are per recording: a dataset of several recordings names each as SOURCE:recording.
        inner = [s.path for s in ds.info.sources]
        base_index = len(names)
        names += [src] if len(inner) == 1 else [f"{src}:{p}" for p in inner]
        sources_of.append(base_index + ds.samples["source"].to_numpy())
    n = sum(len(d) for d in parts)
    if n == 0:
        raise WorkbenchError("the novel set is empty (no samples)", ", ".join(sources))
    cat = lambda f: np.concatenate([f(d) for d in parts])  # noqa: E731
    data = TrainingData(cat(lambda d: np.asarray(d.patches)), cat(lambda d: d.views), cat(lambda d: d.features),
                        np.array([""] * n, dtype=object).astype(str), np.concatenate(sources_of),
                        cat(lambda d: d.samples["time_s"].to_numpy()))
    return Novel(data, names, digests)


def check_schema(model: PaternModel, ds, where: str) -> None:
    if list(ds.feature_names) != model.feature_names:
        raise WorkbenchError("the model and the data have different feature schemas "
                             f"({model.n_features} vs {len(ds.feature_names)} features)", where)
    patch = model.meta.get("patch")
    if patch and ds.info.patch.to_dict() != patch:
        raise WorkbenchError(f"the model and the data have different patch geometry ({patch} vs "
                             f"{ds.info.patch.to_dict()})", where)


def adapt(model_path: str, known: list[str], sources: list[str], cfg: AdaptConfig,
          log: Callable[[str], None] | None = None, retrain: bool = True) -> tuple[PaternModel | None, dict]:
    """(PATERN⁺, or None when nothing is novel or nothing could be extrapolated, the report).
    `retrain=False` stops after the decisions (a dry run)."""
    if not cfg.mu > 0:
        raise WorkbenchError(f"--threshold must be positive, not {cfg.mu}")
    base = load_model(model_path)
    prefs = base.preferences
    kds = load_dataset(known if len(known) > 1 else known[0])  # loading several checks they agree with each other
    check_schema(base, kds, ", ".join(known))
    present = {t for t in kds.labels if t is not None}
    # The known data may hold fewer terrains than the model ranks; the ranking it is checked against shrinks.
    kdata, names, _ = labeled_data(known, prefs.restricted(present), model_path)
    tcfg = dataclasses.replace(config_of(base.meta), seed=cfg.seed)
    _, va = split(kdata, tcfg)
    known_before = N.scores(base, kdata.patches[va], kdata.views[va], kdata.features[va])
    cal = N.calibrate(base, known_before, kdata.labels[va], kdata.source[va], kdata.time_s[va], cfg.novelty)
    with tempfile.TemporaryDirectory(prefix="workbench-adapt-") as tmp:
        novel = load_novel(sources, base, Path(tmp))
    d = novel.data
    before = N.scores(base, d.patches, d.views, d.features, cal)
    flagged = N.flag(before, cal, d.source, d.time_s, cfg.novelty)
    report = {"model": model_path, "known": known, "novel": sources, "mu": cfg.mu, "calibration": cal.to_json(),
              "n_novel_samples": int(len(flagged)), "n_flagged": int(flagged.sum()),
              "novel_stretches": [{"source": novel.names[s], "start_s": a, "end_s": b}
                                  for s, a, b in N.time_ranges(flagged, d.source, d.time_s)],
              "per_source": [{"source": novel.names[s], "n_samples": int((d.source == s).sum()),
                              "novel_fraction": float(flagged[d.source == s].mean())} for s in range(len(novel.names))],
              "clusters": []}
    if log:
        log(f"novelty: {flagged.sum()} of {len(flagged)} samples are visually novel "
            f"(thresholds: (u_vis-u_pro)² > {cal.tau_u:.3f} or Φ_vis distance > {cfg.novelty.factor}x a known radius)")
    if not flagged.any():
        return None, report
    idx = np.flatnonzero(flagged)
    feel = FeelReference.fit(base.normalize(kdata.features), kdata.labels)
    x = base.normalize(d.features)
    labels, how = cluster(feel_coordinates(before.phi_pro[idx], x[idx] / feel.scale), cfg.clusters, cfg.seed)
    report["clustering"] = how
    report["n_noise"] = int((labels < 0).sum())
    rank = prefs.rank
    groups = [list(g) for g in prefs.order]
    new_labels = np.array([""] * len(d.source), dtype=object)
    for c in range(labels.max() + 1):
        members = idx[labels == c]
        dec = decide(before.phi_pro[members], x[members], base.meta["clusters"]["pro"], feel, cfg.mu)
        name = f"novel-{c + 1}≈{dec.assigned_terrain}" if dec.assigned_terrain else f"novel-{c + 1}"
        mask = np.zeros(len(d.source), bool)
        mask[members] = True
        report["clusters"].append({
            "name": name, "sources": sorted({novel.names[s] for s in d.source[members]}, key=novel.names.index),
            "time_ranges": [{"source": novel.names[s], "start_s": a, "end_s": b}
                            for s, a, b in N.time_ranges(mask, d.source, d.time_s)],
            "n_samples": int(len(members)), "novelty_mean": float(before.disagreement[members].mean()),
            "vis_distance_mean": float(before.vis_distance[members].mean()),
            "nearest_known": dec.nearest_known, "distance": dec.distance, "threshold": cfg.mu,
            "distances": dec.distances, "feature_distance": dec.feature_distance, "feature_guard": dec.feature_guard,
            "decision": dec.decision, "assigned_terrain": dec.assigned_terrain,
            "assigned_rank": (rank[dec.assigned_terrain] + 1) if dec.assigned_terrain else None,
            "reason": dec.reason})
        if dec.assigned_terrain:
            new_labels[members] = name
            groups[rank[dec.assigned_terrain]].append(name)
    report["needs_operator_label"] = [c["name"] for c in report["clusters"] if c["decision"] == "no_match"]
    extrapolated = new_labels != ""
    if cfg.keep_familiar:
        familiar = _familiar(before.phi_pro, ~flagged, base.meta["clusters"]["pro"], cfg.mu)
        new_labels[familiar != ""] = familiar[familiar != ""]
        report["familiar"] = {t: int((familiar == t).sum()) for t in sorted(set(familiar.tolist()) - {""})}
    use = np.flatnonzero(new_labels != "")
    if not extrapolated.any() or not retrain:
        report["retrained"] = False
        return None, report
    agg = TrainingData(np.concatenate([kdata.patches, d.patches[use]]), np.concatenate([kdata.views, d.views[use]]),
                       np.concatenate([kdata.features, d.features[use]]),
                       np.concatenate([kdata.labels, new_labels[use].astype(str)]),
                       np.concatenate([kdata.source, d.source[use] + kdata.source.max() + 1]),
                       np.concatenate([kdata.time_s, d.time_s[use]]))
    plus_prefs = Preferences(tuple(tuple(g) for g in groups))
    provenance = dict({k: v for k, v in base.meta.items() if k in ("datasets", "feature_groups", "patch",
                                                                   "ingest_config", "preferences_file")},
                      stage="patern+", base_preferences=prefs.to_json())
    plus = train(agg, plus_prefs, names, tcfg, provenance, log=log, base=base)
    known_after = N.scores(plus, kdata.patches[va], kdata.views[va], kdata.features[va])
    cal_after = N.calibrate(plus, known_after, kdata.labels[va], kdata.source[va], kdata.time_s[va], cfg.novelty)
    after = N.scores(plus, d.patches, d.views, d.features, cal_after)
    flagged_after = N.flag(after, cal_after, d.source, d.time_s, cfg.novelty)
    ranks_novel = np.array([plus_prefs.rank[t] for t in new_labels[use]])
    ranks_known = np.array([rank[t] for t in kdata.labels[va]])
    r = np.concatenate([ranks_novel, ranks_known])
    for key, sc, ksc, fl in (("metrics_before", before, known_before, flagged),
                             ("metrics_after", after, known_after, flagged_after)):
        report[key] = {"novel_fraction": float(fl.mean()),
                       "disagreement_mean": float(sc.disagreement[use].mean()),
                       "rank_acc_vis": M.ranking_accuracy(np.concatenate([sc.u_vis[use], ksc.u_vis]), r)}
    report["retrained"] = True
    plus.meta["adaptation"] = {"base_model": model_path, "base_metrics": base.meta.get("metrics"),
                               "novel_sources": [{"source": n, "sha256": h} for n, h in zip(sources, novel.digests)],
                               "mu": cfg.mu, "calibration": cal.to_json(), "clusters": report["clusters"],
                               "familiar": report.get("familiar", {}),
                               "metrics_before": report["metrics_before"], "metrics_after": report["metrics_after"]}
    return plus, report


def _familiar(phi_pro: np.ndarray, candidates: np.ndarray, known_pro: dict[str, dict], mu: float) -> np.ndarray:
    """Per sample: the known terrain nearest in Φ_pro within μ for the candidates, else ""."""
    terrains = sorted(known_pro)
    cents = np.array([known_pro[t]["centroid"] for t in terrains])
    d = np.linalg.norm(phi_pro[:, None] - cents[None], axis=2)
    near = d.argmin(1)
    ok = candidates & (d[np.arange(len(d)), near] <= mu)
    return np.where(ok, np.array(terrains, dtype=object)[near], "").astype(object)


def format_report(report: dict) -> str:
    lines = [f"{report['n_flagged']} of {report['n_novel_samples']} samples are visually novel"]
    for s in report["per_source"]:
        lines.append(f"  {s['source']}: {s['novel_fraction']:.0%} of {s['n_samples']} samples novel")
    if not report["clusters"]:
        return "\n".join(lines)
    rows = [["cluster", "samples", "novelty", "nearest known", "Φ_pro dist", "μ", "feel dist", "decision", "rank"]]
    for c in report["clusters"]:
        rows.append([c["name"], str(c["n_samples"]), f"{c['novelty_mean']:.3f}", c["nearest_known"],
                     f"{c['distance']:.2f}", f"{c['threshold']:g}", f"{c['feature_distance']:.2f}/{c['feature_guard']:.2f}",
                     c["decision"], str(c["assigned_rank"] or "-")])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines += ["  " + "  ".join(x.ljust(w) for x, w in zip(r, widths)) for r in rows]
    for c in report["clusters"]:
        ranges = ", ".join(f"{t['source']} {t['start_s']:.1f}-{t['end_s']:.1f} s" for t in c["time_ranges"][:4])
        lines.append(f"  {c['name']}: {c['reason']}; {ranges}")
    if report.get("needs_operator_label"):
        lines.append("needs an operator's label: " + ", ".join(report["needs_operator_label"]))
    if report.get("familiar"):
        lines.append("familiar samples retrained with their known terrain: "
                     + ", ".join(f"{t} {n}" for t, n in report["familiar"].items()))
    for key in ("metrics_before", "metrics_after"):
        if key in report:
            m = report[key]
            lines.append(f"{key.replace('_', ' ')}: novel {m['novel_fraction']:.0%}, (u_vis-u_pro)² "
                         f"{m['disagreement_mean']:.3f}, u_vis ranking {m['rank_acc_vis']:.1%}")
    return "\n".join(lines)
