"""The paper's tables: summary means, text layout with '-' for cells not run and '*' for the best, CSV."""

from __future__ import annotations

import csv
import io
import json

import pytest

from workbench.evaluate.metrics import TrialMetrics
from workbench.evaluate.tables import ENVS, METHOD_NAMES, METHODS, Results, format_tables, summary, to_csv


def _m(h: float, a: float, ok: bool = True) -> TrialMetrics:
    return TrialMetrics(hausdorff_m=h, hausdorff_driven_to_ref_m=h, hausdorff_ref_to_driven_m=h / 2, aligned_pct=a,
                        reached_goal=ok, path_length_m=20.0 + h, duration_s=30.0)


@pytest.fixture
def results() -> Results:
    r = Results()
    for i, method in enumerate(METHODS):
        for j, env in enumerate(ENVS):
            if (method, env) == ("patern+", "1"):
                continue  # as in the paper: env 1 has no novel terrain to adapt to
            for k in range(2):
                best = method.startswith("patern")
                r.add(method, env, _m(h=(0.2 if best else 1.0 + 0.1 * i) + 0.1 * k,
                                      a=100.0 if best else 90.0 + i + 0.2 * k, ok=k == 0 or best))
    return r


def _rows(text: str, title: str) -> dict[str, list[str]]:
    """A table's rows by approach name, cells stripped."""
    block = text.split(title, 1)[1].strip().split("\n\n")[0].splitlines()
    rows = [[c.strip() for c in line.split("|")] for line in block if "|" in line]
    return {r[0]: r[1:] for r in rows}


def test_summary_keys_and_means(results):
    s = summary(results)
    assert set(s) == {"hausdorff_m", "hausdorff_driven_to_ref_m", "hausdorff_ref_to_driven_m", "aligned_pct",
                      "reached_goal", "path_length_m", "trials", "degenerate"}
    assert s["trials"] == 2 and s["degenerate"] == {}
    assert s["hausdorff_ref_to_driven_m"]["geometric"]["2-D"] == pytest.approx(0.525)
    assert s["hausdorff_m"]["geometric"]["2-D"] == pytest.approx(1.05)
    assert s["aligned_pct"]["rca"]["3-N"] == pytest.approx(91.1)
    assert s["reached_goal"]["geometric"]["1"] == 0.5 and s["reached_goal"]["patern-"]["1"] == 1.0
    assert s["path_length_m"]["geometric"]["1"] == pytest.approx(21.05)
    assert "1" not in s["hausdorff_m"]["patern+"] and set(s["hausdorff_m"]["patern+"]) == set(ENVS[1:])
    assert json.loads(json.dumps(s)) == s


def test_summary_counts_the_largest_cell():
    r = Results()
    r.add("rca", "1", _m(1.0, 90.0))
    for _ in range(3):
        r.add("geometric", "2-N", _m(2.0, 80.0))
    s = summary(r)
    assert s["trials"] == 3 and set(s["hausdorff_m"]) == {"rca", "geometric"}


def test_unknown_keys_rejected():
    with pytest.raises(ValueError, match="method"):
        Results().add("patern", "1", _m(1.0, 90.0))
    with pytest.raises(ValueError, match="env"):
        Results().add("rca", "2", _m(1.0, 90.0))


def test_tables_layout(results):
    text = format_tables(summary(results))
    t1 = "Mean Hausdorff distance relative to a human reference trajectory (m)"
    t2 = "Mean trajectory percentage aligned with operator preferences"
    assert t1 in text and t2 in text and "Goal reached (fraction of trials)" in text
    header = next(line for line in text.splitlines() if line.startswith("Approach"))
    assert " ".join(header.split()) == "Approach | 1 | 2-D | 2-N | 3-D | 3-N"
    hd = _rows(text, t1)
    assert list(hd) == ["Approach"] + [METHOD_NAMES[m] for m in METHODS]
    assert hd["PATERN⁺"][0] == "-" and hd["PATERN⁻"][0] == "0.25*"
    assert hd["Geometric-Only"][1] == "1.05"
    # Ties all starred: both PATERN variants share the best Hausdorff and 100% in envs 2 and 3.
    assert hd["PATERN⁺"][1:] == ["0.25*"] * 4 and hd["PATERN⁻"][1:] == ["0.25*"] * 4
    al = _rows(text, t2)
    assert al["PATERN⁺"] == ["-"] + ["100%*"] * 4
    assert al["RCA"][0] == "91.1%" and al["PATERN⁻"][0] == "100%*"
    goal = _rows(text, "Goal reached (fraction of trials)")
    assert goal["Geometric-Only"][0] == "0.50" and goal["PATERN⁻"][0] == "1.00*"
    widths = {len(line) for line in text.splitlines() if line.startswith("Approach")}
    assert len(widths) <= 3  # columns padded to a common width within each table


def test_tables_only_show_methods_run():
    r = Results()
    r.add("rca", "3-D", _m(0.7, 94.06))
    text = format_tables(summary(r))
    rows = _rows(text, "Mean trajectory percentage aligned with operator preferences")
    assert list(rows) == ["Approach", "RCA"] and rows["RCA"] == ["-", "-", "-", "94.1%*", "-"]


def test_csv_round_trip(results):
    rows = list(csv.DictReader(io.StringIO(to_csv(results))))
    assert len(rows) == 2 * (len(METHODS) * len(ENVS) - 1)
    assert list(rows[0]) == ["method", "env", "trial", "hausdorff_m", "hausdorff_driven_to_ref_m",
                             "hausdorff_ref_to_driven_m", "aligned_pct", "reached_goal", "path_length_m", "duration_s"]
    assert [(r["method"], r["env"], r["trial"]) for r in rows[:3]] == [("geometric", "1", "0"),
                                                                      ("geometric", "1", "1"),
                                                                      ("geometric", "2-D", "0")]
    first = rows[1]
    assert float(first["hausdorff_m"]) == 1.1 and float(first["aligned_pct"]) == 90.2
    assert float(first["hausdorff_ref_to_driven_m"]) == 0.55
    assert first["reached_goal"] == "False" and float(first["duration_s"]) == 30.0
    assert to_csv(results) == to_csv(results)


def test_a_degenerate_model_prints_as_such_and_takes_no_star(results):
    results.mark_degenerate("rca", "2-D")
    results.mark_degenerate("patern-", "1")
    s = summary(results)
    assert s["degenerate"] == {"rca": ["2-D"], "patern-": ["1"]}
    text = format_tables(s)
    al = _rows(text, "Mean trajectory percentage aligned with operator preferences")
    assert al["RCA"][1] == "degenerate" and al["PATERN⁻"][0] == "degenerate"
    # The best real number in env 1 is starred instead: Fully-Supervised (92.1 %) beats RCA and geometric.
    assert al["Fully-Supervised"][0].endswith("*") and al["RCA"][0] == "91.1%"
    assert "degenerate: the model's mean cost spans less than 0.02" in text


def test_quick_tables_say_so_and_extra_rows_have_names(results):
    results.add("patern+/rule=paper", "2-D", _m(0.9, 50.0))
    results.add("patern+/other_world", "3-N", _m(0.4, 99.0))
    text = format_tables(summary(results), quick=True, names={"patern+/other_world": "PATERN⁺ adapted in world 7"})
    titles = [line for line in text.splitlines() if line.startswith(("Table", "Goal"))]
    assert len(titles) == 3 and all("quick" in t for t in titles)
    al = _rows(text, "Mean trajectory percentage aligned with operator preferences")
    assert al["PATERN⁺ rule=paper"] == ["-", "50.0%", "-", "-", "-"]
    assert al["PATERN⁺ adapted in world 7"][4] == "99.0%"
    assert list(al)[-2:] == ["PATERN⁺ rule=paper", "PATERN⁺ adapted in world 7"]
    assert "quick" not in format_tables(summary(results))


def test_the_demos_closing_sentence_says_what_the_tables_show():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "tables_sentence.py"
    spec = importlib.util.spec_from_file_location("tables_sentence", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    tables = {"trials": 1, "degenerate": {"rca": ["2-D"]},
              "aligned_pct": {"geometric": {"1": 90.0, "2-D": 80.0, "3-D": 95.0},
                              "rca": {"2-D": 99.0}, "patern-": {"2-D": 20.0, "3-D": 96.0},
                              "patern+": {"2-D": 99.5, "3-D": 90.0}}}
    assert mod.sentence(tables) == (
        "PATERN⁺ is the most preference-aligned method in 1 of the 2 environments it runs in (2-D), and more aligned "
        "than PATERN⁻ in 1 (2-D); behind in 3-D: Geometric-Only 95% vs 90%; 3-D: PATERN⁻ 96% vs 90% "
        "(trials per cell: 1).")


def test_adaptations_print_in_sample_beside_out_of_sample():
    from workbench.evaluate.tables import format_adaptations

    models = {"patern-": {"cost_spread": 0.5},
              "patern+-2-D-world0": {"adapted_in": {"env": "2-D"}, "novel_walked_m": {"pebble_pavement": 5.21},
                                     "clusters": [{"name": "novel-1≈concrete", "assigned_terrain": "concrete",
                                                   "n_train": 24},
                                                  {"name": "novel-3", "assigned_terrain": None, "n_train": 0}],
                                     "metrics_in_sample": {"metrics_after": {"rank_acc_vis": 0.966}},
                                     "metrics_out_of_sample": {"before": {"rank_acc_vis": 0.0},
                                                               "after": {"rank_acc_vis": 1.0}}}}
    lines = format_adaptations(models).splitlines()
    assert len(lines) == 2 and [c.strip() for c in lines[1].split(" | ")] == [
        "patern+-2-D-world0", "pebble_pavement 5.2", "novel-1≈concrete: 24", "0.97", "0.00 -> 1.00"]
    assert format_adaptations({"patern-": {}}) == ""
