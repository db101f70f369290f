"""The paper's Tables I and II (and goal success) from closed-loop trial metrics, as text, JSON-ready
summary and per-trial CSV."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field

import numpy as np

from .metrics import TrialMetrics
from .names import DEGENERATE_SPREAD, ENVS, METHOD_NAMES, METHODS, ROW_NAMES, ROWS  # noqa: F401 - re-exported

_CSV_FIELDS = ("method", "env", "trial", "hausdorff_m", "hausdorff_driven_to_ref_m", "hausdorff_ref_to_driven_m",
               "aligned_pct", "reached_goal", "path_length_m", "duration_s")


@dataclass
class Results:
    """Trial metrics per (method, env) cell of the tables."""

    trials: dict[tuple[str, str], list[TrialMetrics]] = field(default_factory=dict)  # in the order added
    degenerate: set[tuple[str, str]] = field(default_factory=set)  # cells whose cost model is a constant

    def add(self, method: str, env: str, metrics: TrialMetrics) -> None:
        if method not in ROWS:
            raise ValueError(f"unknown method {method!r}; one of {', '.join(ROWS)}")
        if env not in ENVS:
            raise ValueError(f"unknown env {env!r}; one of {', '.join(ENVS)}")
        self.trials.setdefault((method, env), []).append(metrics)

    def mark_degenerate(self, method: str, env: str) -> None:
        """The cell's model has (nearly) the same cost on every terrain: its numbers are not a result."""
        self.degenerate.add((method, env))

    def cells(self) -> list[tuple[str, str]]:
        """The (method, env) cells run, in table order."""
        return sorted(self.trials, key=lambda k: (ROWS.index(k[0]), ENVS.index(k[1])))


def summary(results: Results) -> dict:
    """Per-cell means (goal reached: the fraction of trials), keyed metric -> method -> env; cells not run
    are absent. "trials" is the number of trials per cell (the largest, if cells differ); "degenerate" lists,
    per method, the environments where its cost model was a constant (their means are kept but not a result)."""
    out: dict = {"hausdorff_m": {}, "hausdorff_driven_to_ref_m": {}, "hausdorff_ref_to_driven_m": {},
                 "aligned_pct": {}, "reached_goal": {}, "path_length_m": {}}
    n = 0
    for method, env in results.cells():
        trials = results.trials[(method, env)]
        if not trials:
            continue
        n = max(n, len(trials))
        for key in out:
            out[key].setdefault(method, {})[env] = float(np.mean([float(getattr(t, key)) for t in trials]))
    out["trials"] = n
    out["degenerate"] = {m: [e for e in ENVS if (m, e) in results.degenerate]
                         for m in ROWS if any(c[0] == m for c in results.degenerate)}
    return out


def _table(title: str, values: dict, fmt, higher_better: bool, degenerate: dict, names: dict) -> list[str]:
    """One table: methods as rows, envs as columns, the best of each column starred; a degenerate model's
    cells say so instead of a number and take no star."""
    methods = [m for m in ROWS if m in values]
    best = {}
    for env in ENVS:
        # Compare what is shown, so two cells that print alike are starred alike.
        shown = {m: float(fmt(values[m][env]).rstrip("%")) for m in methods
                 if env in values[m] and env not in degenerate.get(m, ())}
        if shown:
            top = max(shown.values()) if higher_better else min(shown.values())
            best[env] = {m for m, v in shown.items() if v == top}

    def cell(m: str, e: str) -> str:
        if e not in values[m]:
            return "-"
        if e in degenerate.get(m, ()):
            return "degenerate"
        return fmt(values[m][e]) + ("*" if m in best.get(e, ()) else "")
    rows = [["Approach", *ENVS]] + [[names.get(m, ROW_NAMES[m])] + [cell(m, e) for e in ENVS] for m in methods]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]

    def line(r: list[str]) -> str:
        return " | ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()
    return [title, line(rows[0]), "-+-".join("-" * w for w in widths), *map(line, rows[1:])]


def _metres(v: float) -> str:
    return f"{v:.2f}"


def _percent(v: float) -> str:
    return "100%" if v == 100 else f"{v:.1f}%"


def format_tables(summary: dict, quick: bool = False, names: dict | None = None) -> str:
    """Tables I and II of the paper, plus goal success, as monospace text; a cell not run shows "-", a
    degenerate model's cell "degenerate", and the best value of each column is marked "*" (lowest Hausdorff,
    highest alignment and success; ties all). `quick` says so in every title; `names` renames rows."""
    tag = " [quick: 1 trial, shortened routes]" if quick else ""
    deg, names = summary.get("degenerate", {}), names or {}
    parts = [
        _table(f"Table I: Mean Hausdorff distance relative to a human reference trajectory (m){tag}",
               summary.get("hausdorff_m", {}), _metres, False, deg, names),
        _table(f"Table II: Mean trajectory percentage aligned with operator preferences{tag}",
               summary.get("aligned_pct", {}), _percent, True, deg, names),
        _table(f"Goal reached (fraction of trials){tag}", summary.get("reached_goal", {}), _metres, True, deg, names),
    ]
    if summary.get("trials") is not None:
        parts.append([f"{summary['trials']} trial(s) per cell; * best in column; - not run"
                      + ("; degenerate: the model's mean cost spans less than "
                         f"{DEGENERATE_SPREAD:g} over the terrains, so its cells are no result" if deg else "")])
    return "\n\n".join("\n".join(p) for p in parts) + "\n"


def format_adaptations(models: dict) -> str:
    """Per adapted model of the provenance: what it adapted on and learned, its u_vis ranking accuracy in-sample
    (on the samples it labeled itself) beside out-of-sample (fresh labeled walks, the operator's true ranking)."""
    rows = [["PATERN⁺ model", "novel m walked", "trained on (cluster: samples)", "in-sample acc",
             "out-of-sample acc (before -> after)"]]
    for name, p in models.items():
        if "adapted_in" not in p:
            continue
        ins = (p.get("metrics_in_sample") or {}).get("metrics_after") or {}
        oos = p.get("metrics_out_of_sample") or {}

        def acc(m: dict | None) -> str:
            v = (m or {}).get("rank_acc_vis")
            return "-" if v is None else f"{v:.2f}"
        walked = ", ".join(f"{t} {m:.1f}" for t, m in p.get("novel_walked_m", {}).items()) or "-"
        trained = ", ".join(f"{c['name']}: {c.get('n_train') or 0}" for c in p.get("clusters", [])
                            if c.get("assigned_terrain")) or "nothing"
        rows.append([name, walked, trained, acc(ins), f"{acc(oos.get('before'))} -> {acc(oos.get('after'))}"])
    if len(rows) == 1:
        return ""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join(" | ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows) + "\n"


def to_csv(results: Results) -> str:
    """One row per trial, in table order (method, env) then trial index."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_CSV_FIELDS)
    for method, env in results.cells():
        for i, t in enumerate(results.trials[(method, env)]):
            w.writerow([method, env, i, *(repr(float(getattr(t, f))) for f in _CSV_FIELDS[3:7]),
                        bool(t.reached_goal), repr(float(t.path_length_m)), repr(float(t.duration_s))])
    return buf.getvalue()
