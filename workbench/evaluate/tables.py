"""The paper's Tables I and II (and goal success) from closed-loop trial metrics, as text, JSON-ready
summary and per-trial CSV."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field

import numpy as np

from .metrics import TrialMetrics

from .names import ENVS, METHOD_NAMES, METHODS  # noqa: F401 - the tables' keys, re-exported

_CSV_FIELDS = ("method", "env", "trial", "hausdorff_m", "aligned_pct", "reached_goal", "path_length_m",
               "duration_s")


@dataclass
class Results:
    """Trial metrics per (method, env) cell of the tables."""

    trials: dict[tuple[str, str], list[TrialMetrics]] = field(default_factory=dict)  # in the order added

    def add(self, method: str, env: str, metrics: TrialMetrics) -> None:
        if method not in METHODS:
            raise ValueError(f"unknown method {method!r}; one of {', '.join(METHODS)}")
        if env not in ENVS:
            raise ValueError(f"unknown env {env!r}; one of {', '.join(ENVS)}")
        self.trials.setdefault((method, env), []).append(metrics)

    def cells(self) -> list[tuple[str, str]]:
        """The (method, env) cells run, in table order."""
        return sorted(self.trials, key=lambda k: (METHODS.index(k[0]), ENVS.index(k[1])))


def summary(results: Results) -> dict:
    """Per-cell means (goal reached: the fraction of trials), keyed metric -> method -> env; cells not run
    are absent. "trials" is the number of trials per cell (the largest, if cells differ)."""
    out: dict = {"hausdorff_m": {}, "aligned_pct": {}, "reached_goal": {}, "path_length_m": {}}
    n = 0
    for method, env in results.cells():
        trials = results.trials[(method, env)]
        if not trials:
            continue
        n = max(n, len(trials))
        for key in out:
            out[key].setdefault(method, {})[env] = float(np.mean([float(getattr(t, key)) for t in trials]))
    out["trials"] = n
    return out


def _table(title: str, values: dict, fmt, higher_better: bool) -> list[str]:
    """One table: methods as rows, envs as columns, the best of each column starred."""
    methods = [m for m in METHODS if m in values]
    best = {}
    for env in ENVS:
        # Compare what is shown, so two cells that print alike are starred alike.
        shown = {m: float(fmt(values[m][env]).rstrip("%")) for m in methods if env in values[m]}
        if shown:
            top = max(shown.values()) if higher_better else min(shown.values())
            best[env] = {m for m, v in shown.items() if v == top}
    rows = [["Approach", *ENVS]]
    for m in methods:
        rows.append([METHOD_NAMES[m]] + [fmt(values[m][e]) + ("*" if m in best.get(e, ()) else "")
                                         if e in values[m] else "-" for e in ENVS])
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    line = lambda r: " | ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
    return [title, line(rows[0]), "-+-".join("-" * w for w in widths), *map(line, rows[1:])]


def _metres(v: float) -> str:
    return f"{v:.2f}"


def _percent(v: float) -> str:
    return "100%" if v == 100 else f"{v:.1f}%"


def format_tables(summary: dict) -> str:
    """Tables I and II of the paper, plus goal success, as monospace text; a cell not run shows "-" and the
    best value of each column is marked "*" (lowest Hausdorff, highest alignment and success; ties all)."""
    parts = [
        _table("Table I: Mean Hausdorff distance relative to a human reference trajectory (m)",
               summary.get("hausdorff_m", {}), _metres, higher_better=False),
        _table("Table II: Mean trajectory percentage aligned with operator preferences",
               summary.get("aligned_pct", {}), _percent, higher_better=True),
        _table("Goal reached (fraction of trials)", summary.get("reached_goal", {}), _metres, higher_better=True),
    ]
    if summary.get("trials") is not None:
        parts.append([f"{summary['trials']} trial(s) per cell; * best in column; - not run"])
    return "\n\n".join("\n".join(p) for p in parts) + "\n"


def to_csv(results: Results) -> str:
    """One row per trial, in table order (method, env) then trial index."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(_CSV_FIELDS)
    for method, env in results.cells():
        for i, t in enumerate(results.trials[(method, env)]):
            w.writerow([method, env, i, repr(float(t.hausdorff_m)), repr(float(t.aligned_pct)),
                        bool(t.reached_goal), repr(float(t.path_length_m)), repr(float(t.duration_s))])
    return buf.getvalue()
