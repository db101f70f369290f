"""The paper's rule against the workbench's, the feature guard switched off, each novelty signal on its own, and
out-of-sample metrics on held-out labeled recordings."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tests.adapt.conftest import SAMPLE_LOGS
from tests.cli_helpers import one_line_error, run
from workbench.adapt.pipeline import AdaptConfig, adapt
from workbench.cli import main
from workbench.datasets import load as load_dataset
from workbench.errors import WorkbenchError
from workbench.hashing import sha256
from workbench.models import load
from workbench.models.preferences import read_preferences
from workbench.records import to_json


def dry_run(model, known, novel_sources, tmp_path_factory, *flags) -> dict:
    """The report of a dry run of `workbench adapt` with `flags` on the committed novel sample logs."""
    report = tmp_path_factory.mktemp("dry") / "report.json"
    assert main(["adapt", str(model), "--known", *map(str, known), "--novel",
                 *(str(novel_sources[n]) for n in SAMPLE_LOGS), "--dry-run", "--report", str(report), "--quiet",
                 *flags]) == 0
    return json.loads(report.read_text())


@pytest.fixture(scope="module")
def paper(trained_model, known_datasets, novel_sources, tmp_path_factory) -> dict:
    return dry_run(trained_model, known_datasets, novel_sources, tmp_path_factory, "--rule", "paper")


@pytest.fixture(scope="module")
def unguarded(trained_model, known_datasets, novel_sources, tmp_path_factory) -> dict:
    return dry_run(trained_model, known_datasets, novel_sources, tmp_path_factory, "--no-feature-guard",
                   "--no-keep-familiar")


def by_signal(report: dict) -> dict[str, dict[str, float]]:
    return {Path(s["source"]).name: s["novel_fraction_by_signal"] for s in report["per_source"]}


def test_paper_rule_is_the_utility_gap_and_mu_alone(paper):
    assert (paper["rule"], paper["feature_guard"], paper["keep_familiar"]) == ("paper", False, True)
    assert paper["clusters"], "pebble pavement's utilities disagree: the paper's signal flags it"
    assert {c["decided_by"] for c in paper["clusters"]} == {"mu"}
    for c in paper["clusters"]:
        assert (c["decision"] == "extrapolated") == (c["distance"] <= c["threshold"])
    for s in paper["per_source"]:
        fr = s["novel_fraction_by_signal"]
        assert set(fr) == {"utility_gap", "vis_distance"} and all(0.0 <= f <= 1.0 for f in fr.values())
        assert abs(s["novel_fraction"] - fr["utility_gap"]) <= 1e-12
    assert paper["n_flagged"] == round(sum(s["novel_fraction"] * s["n_samples"] for s in paper["per_source"]))
    # Mud's two utilities agree: the paper's signal misses what its distance in Φ_vis shows.
    assert by_signal(paper)["mud"]["utility_gap"] < 0.05 < 0.5 < by_signal(paper)["mud"]["vis_distance"]


def test_workbench_rule_flags_at_least_each_signal(adapted, paper):
    _, report = adapted
    assert (report["rule"], report["feature_guard"], report["keep_familiar"]) == ("workbench", True, True)
    for s in report["per_source"]:
        fr = s["novel_fraction_by_signal"]
        assert all(0.0 <= f <= 1.0 for f in fr.values())
        assert s["novel_fraction"] >= max(fr.values()) - 1e-12
    # Each signal's own mask does not depend on the rule that combines them.
    same = {n: f for n, f in by_signal(report).items() if n in SAMPLE_LOGS}
    assert same == by_signal(paper)
    assert {c["decided_by"] for c in report["clusters"]} <= {"mu", "feature_guard", "mu+feature_guard"}
    for c in report["clusters"]:
        assert c["decided_by"] == {"no_match": "feature_guard" if c["distance"] <= c["threshold"] else "mu",
                                   "extrapolated": "mu+feature_guard"}[c["decision"]]
    assert "feature_guard" in {c["decided_by"] for c in report["clusters"]}, "mud is caught by the feature guard"


def test_without_the_feature_guard(unguarded, adapted):
    assert (unguarded["rule"], unguarded["feature_guard"], unguarded["keep_familiar"]) == ("workbench", False, False)
    assert "familiar" not in unguarded
    assert unguarded["clusters"]
    assert {c["decided_by"] for c in unguarded["clusters"]} <= {"mu"}
    for c in unguarded["clusters"]:
        assert (c["decision"] == "extrapolated") == (c["distance"] <= c["threshold"])
    # The same samples are novel as with the guard: it only takes part in the decisions.
    _, guarded = adapted
    frac = {s["source"]: s["novel_fraction"] for s in guarded["per_source"]}
    for s in unguarded["per_source"]:
        assert s["novel_fraction"] == frac[s["source"]]


def test_heldout_metrics(adapted, heldout_sets, truth_file):
    out, report = adapted
    oos = report["metrics_out_of_sample"]
    assert oos["scope"] == "out-of-sample"
    assert oos["datasets"] == [{"path": str(p), "sha256": sha256(p)} for p in heldout_sets.values()]
    n = sum(len(load_dataset(p)) for p in heldout_sets.values())
    truth = read_preferences(truth_file)
    for key in ("before", "after"):
        m = oos[key]
        assert m["n_samples"] == n and 0.0 <= m["rank_acc_vis"] <= 1.0 and 0.0 <= m["novel_fraction"] <= 1.0
        assert list(m["cost_by_terrain"]) == ["pebble_pavement", "marble_rocks"]
        assert all(0.0 < c < np.inf for c in m["cost_by_terrain"].values())
        assert set(m["cost_by_terrain"]) <= set(truth.rank)
    before, after = oos["before"], oos["after"]
    assert after != before
    # PATERN⁺ learned pebble pavement's rank: on fresh logs it ranks it above marble rocks, PATERN⁻ did not.
    assert after["rank_acc_vis"] > before["rank_acc_vis"]
    assert after["cost_by_terrain"]["pebble_pavement"] < after["cost_by_terrain"]["marble_rocks"]
    assert report["metrics_before"]["scope"] == report["metrics_after"]["scope"] == "in-sample"
    adaptation = load(out).meta.adaptation
    assert adaptation is not None and to_json(adaptation.metrics_out_of_sample) == oos


def test_heldout_terrain_the_truth_does_not_rank(trained_model, known_datasets, novel_sources, heldout_sets,
                                                 prefs_file):
    with pytest.raises(WorkbenchError, match="pebble_pavement") as e:
        adapt(str(trained_model), list(map(str, known_datasets)), [str(novel_sources["mud"])], AdaptConfig(),
              retrain=False, heldout=[str(p) for p in heldout_sets.values()], truth=read_preferences(prefs_file))
    assert str(e.value).startswith(str(heldout_sets["pebble_pavement"]))
    with pytest.raises(WorkbenchError, match="rule"):
        AdaptConfig(rule="sterling")


def test_cli_mistakes(trained_model, known_datasets, novel_sources, heldout_sets, truth_file, capsys):
    args = ["adapt", str(trained_model), "--known", *map(str, known_datasets), "--novel", str(novel_sources["mud"]),
            "--dry-run"]
    one_line_error(run(*args, "--heldout", heldout_sets["marble_rocks"]), "--heldout", "--truth")
    capsys.readouterr()
    assert main([*args, "--truth", str(truth_file)]) == 1  # in-process: the same error path, without a second start
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--truth" in err[0] and "--heldout" in err[0]
    with pytest.raises(SystemExit) as e:
        main([*args, "--rule", "sterling"])
    assert e.value.code == 2 and "invalid choice: 'sterling'" in capsys.readouterr().err
