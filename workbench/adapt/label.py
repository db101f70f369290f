"""`workbench label`: an operator's answer for one cluster of a PATERN⁺ model, folded in by re-running the adaptation
model.json records (its inputs checked by sha256), with the operator's answers in place of those decisions."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from ..errors import WorkbenchError
from ..hashing import sha256
from ..models import load as load_model
from ..models.data import find_dataset
from ..models.meta import Adaptation, ClusterReport, OperatorAnswer, OutOfSample
from ..models.model import META_FILE, PaternModel
from ..models.preferences import Preferences, parse
from . import answers as A
from .pipeline import AdaptConfig, adapt
from .report import AdaptReport


@dataclass
class Labeled:
    """An operator's label applied: the new model and its report."""

    model: PaternModel  # the new PATERN⁺
    report: AdaptReport  # of the re-run
    before: ClusterReport  # the cluster as the given model had it
    after: ClusterReport  # and as it is now
    notes: list[str]


def default_by() -> str:
    """Who answers, when --by does not say: the user's login name."""
    return os.environ.get("USER") or "operator"


def label(model_path: str, cluster: str, *, terrain: str | None = None, rank: int | None = None,
          by: str = "operator", known: list[str] | None = None, novel: list[str] | None = None,
          base: str | None = None, log: Callable[[str], None] | None = None) -> Labeled:
    """The PATERN⁺ at `model_path` re-adapted with the answer for `cluster` (its name or novel-K): the rank of the
    known `terrain`, or rank group `rank` (1 = most preferred; one past the last: a new least-preferred group).
    `known`, `novel`, `base`: where the recorded inputs are now, if they moved (in model.json's order)."""
    if (terrain is None) == (rank is None):
        raise WorkbenchError("give the cluster's answer as exactly one of --as TERRAIN or --rank N")
    plus = load_model(model_path)
    ad = plus.meta.adaptation
    if plus.meta.stage != "patern+" or ad is None:
        raise WorkbenchError(f"not a PATERN⁺ model (stage {plus.meta.stage}): labels answer for the clusters "
                             "`workbench adapt` made", model_path)
    target = A.find_cluster(ad.clusters, cluster, model_path)
    answer = OperatorAnswer(A.cluster_id(target.name), terrain, rank, by, target.name, target.decision)
    b = plus.meta.base_preferences
    known_terrains = [t for g in b for t in g] if b else [t for t in plus.preferences.terrains
                                                           if not t.startswith("novel-")]
    A.check_answer(answer, plus.preferences, known_terrains, model_path)
    base_path = _base(ad, plus, base)
    known_paths = _known(plus, known)
    sources = _novel(ad, novel)
    heldout, truth, notes = _heldout(ad.metrics_out_of_sample)
    cfg = AdaptConfig(mu=ad.mu, seed=ad.seed, rule=ad.rule, feature_guard=ad.feature_guard,
                      keep_familiar=ad.keep_familiar, balance=ad.balance, novel_split=ad.novel_split,
                      anchor=ad.anchor)
    new, report = adapt(base_path, known_paths, sources, cfg, log=log, heldout=heldout, truth=truth,
                        answers=[*ad.answers, answer], digests=[s.sha256 for s in ad.novel_sources])
    _check_same_clusters(ad, report.clusters, sources)
    if new is None or new.meta.adaptation is None:  # the answered cluster is ranked: something is retrained
        raise WorkbenchError("the re-run of the adaptation retrained nothing", model_path)
    oos = ad.metrics_out_of_sample
    if oos is not None and heldout is None:  # the base's figures still hold; the new model's were not measured
        new.meta.adaptation.metrics_out_of_sample = OutOfSample(oos.datasets, oos.before, None, truth=oos.truth)
    after = A.find_cluster(report.clusters, answer.cluster)
    return Labeled(new, report, target, after, notes)


def _base(ad: Adaptation, plus: PaternModel, given: str | None) -> str:
    """The base model, checked to be the one adapted: by its sha256, or (recorded before it was) its metrics."""
    path = Path(given or ad.base_model)
    if not (path / META_FILE).is_file():
        raise WorkbenchError("the base model this PATERN⁺ was adapted from is not found (give --base MODEL)", path)
    if ad.base_sha256 is not None:
        same = sha256(path) == ad.base_sha256
    else:
        b = load_model(path).meta
        same = b.metrics == ad.base_metrics and b.preferences == plus.meta.base_preferences
    if not same:
        raise WorkbenchError("not the base model this PATERN⁺ was adapted from (its sha256 differs from the one "
                             "model.json records)", path)
    return str(path)


def _known(plus: PaternModel, given: list[str] | None) -> list[str]:
    refs = plus.meta.datasets
    if given is not None and len(given) != len(refs):
        raise WorkbenchError(f"--known gives {len(given)} datasets; the model knows {len(refs)} (in this order: "
                             f"{', '.join(Path(r.path).name for r in refs)})")
    out = []
    for i, ref in enumerate(refs):
        found, why = find_dataset(ref, given[i] if given else None)
        if found is None:
            raise WorkbenchError(f"{why}; give the model's known datasets with --known DATASET... (in model.json's "
                                 "order)")
        out.append(str(found))
    return out


def _novel(ad: Adaptation, given: list[str] | None) -> list[str]:
    """The novel sources, where they are now; their bytes are checked once read (a recording is ingested first)."""
    recorded = [s.source for s in ad.novel_sources]
    if given is not None and len(given) != len(recorded):
        raise WorkbenchError(f"--novel gives {len(given)} sources; the model was adapted on {len(recorded)} (in this "
                             f"order: {', '.join(Path(s).name for s in recorded)})")
    out = given or recorded
    for src in out:
        if not Path(src).exists():
            raise WorkbenchError("novel source not found; give the model's novel sources with --novel SOURCE... (in "
                                 "model.json's order)", src)
    return out


def _heldout(oos: OutOfSample | None) -> tuple[list[str] | None, Preferences | None, list[str]]:
    """The held-out datasets and their true ranking, to measure the new model on, where they are still there."""
    if oos is None:
        return None, None, []
    found = [find_dataset(d) for d in oos.datasets]
    missing = [why for path, why in found if path is None]
    if oos.truth is None or missing:
        why = missing[0] if missing else "model.json does not record their true ranking"
        return None, None, [f"out-of-sample metrics of the new model not measured ({why}); the base's are kept"]
    return [str(path) for path, _ in found], parse(oos.truth), []


def _check_same_clusters(ad: Adaptation, clusters: list[ClusterReport], sources: list[str]) -> None:
    """Refuse a re-run whose clusters are not the ones the model records: the answers are for those."""
    def key(c: ClusterReport, names: list[str]) -> tuple:
        out = []
        for t in c.time_ranges:
            i, rest = next(((i, t.source[len(n):]) for i, n in sorted(enumerate(names), key=lambda x: -len(x[1]))
                            if t.source == n or t.source.startswith(n + ":")), (-1, t.source))
            out.append((i, rest, round(t.start_s, 6), round(t.end_s, 6)))
        return A.cluster_id(c.name), c.n_samples, out

    recorded = [s.source for s in ad.novel_sources]
    was = {A.cluster_id(c.name): c for c in ad.clusters}
    now = {A.cluster_id(c.name): c for c in clusters}
    for cid in sorted(set(was) | set(now)):
        a, b = was.get(cid), now.get(cid)
        if a is None or b is None or key(a, recorded) != key(b, sources):
            what = f"{b.n_samples} samples" if b is not None else "no such cluster"
            had = f"{a.n_samples} samples" if a is not None else "no such cluster"
            raise WorkbenchError(f"the data or the workbench changed since adaptation: re-run, {cid} has {what} "
                                 f"(model.json records {had}, or other time ranges); adapt again, then label")


def format_label(result: Labeled) -> str:
    """The result of `label` as `workbench label` prints it."""
    b, a = result.before, result.after
    ranges = ", ".join(f"{Path(t.source).name} {t.start_s:.1f}-{t.end_s:.1f} s" for t in b.time_ranges[:3])
    ranking = result.model.preferences
    lines = [f"{b.name} ({b.decision}, {b.n_samples} samples: {ranges}) is now {a.name}: {a.reason}, rank "
             f"{a.assigned_rank} of {len(ranking.order)}",
             "ranking: " + " > ".join(" = ".join(g) for g in ranking.order)]
    ad = result.model.meta.adaptation
    if ad is not None and len(ad.answers) > 1:
        lines.append("operator answers: " + "; ".join(
            f"{x.cluster} → {x.terrain or f'rank group {x.rank}'} (by {x.by})" for x in ad.answers))
    if result.report.metrics_after is not None:
        m = result.report.metrics_after
        lines.append(f"in-sample after: novel {m.novel_fraction:.0%}, (u_vis-u_pro)² {m.disagreement_mean:.3f}, "
                     f"u_vis ranking {m.rank_acc_vis:.1%}")
    if result.report.needs_operator_label:
        lines.append("still needs an operator's label: " + ", ".join(result.report.needs_operator_label))
    return "\n".join(lines + [f"note: {n}" for n in result.notes])
