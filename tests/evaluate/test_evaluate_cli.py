import json

import numpy as np
import pytest

from tests.cli_helpers import invoke, one_line_error, run
from tests.conftest import ROOT
from workbench.evaluate.tables import ENVS, METHODS

# A guard against a hung run, not a time budget: the quick tables take ~430 s alone on 2 cores and half again
# beside a second pytest worker or on a busy machine, past cli_helpers' default of 600 s.
LONG_RUN_S = 1800


@pytest.fixture(scope="module")
def quick_tables(trained_model, known_datasets, tmp_path_factory):
    out = tmp_path_factory.mktemp("evaluate")
    res = run("evaluate", "--paper-tables", "--quick", "--model", trained_model, "--known", *known_datasets,
              "--work", out / "work", "--json", out / "tables.json", "--csv", out / "trials.csv", "--quiet",
              timeout=LONG_RUN_S)
    assert res.returncode == 0, res.stderr
    return res, json.loads((out / "tables.json").read_text()), out


def test_quick_paper_tables_have_every_cell(quick_tables):
    res, tables, _ = quick_tables
    assert "Table I" in res.stdout and "Table II" in res.stdout
    assert tables["trials"] == 1 and tables["quick"] is True
    for metric in ("hausdorff_m", "aligned_pct", "reached_goal"):
        assert set(tables[metric]) == set(METHODS)
        for method in METHODS:
            expected = set(ENVS) - ({"1"} if method == "patern+" else set())  # nothing novel in env 1
            assert set(tables[metric][method]) == expected
    assert all(0 <= v <= 100 for m in tables["aligned_pct"].values() for v in m.values())
    assert tables["provenance"]["model"]["sha256"] and len(tables["per_trial"]) == 24
    for t in tables["per_trial"]:  # the symmetric distance is the larger directed one
        assert t["hausdorff_m"] == max(t["hausdorff_driven_to_ref_m"], t["hausdorff_ref_to_driven_m"])
    titles = [line for line in res.stdout.splitlines() if line.startswith(("Table I", "Table II"))]
    assert len(titles) == 2 and all("quick" in t for t in titles)


def test_no_learned_model_is_degenerate(quick_tables):
    _, t, _ = quick_tables
    models = t["provenance"]["models"]
    assert {"rca", "fully_supervised", "patern-"} <= set(models)
    for name, m in models.items():
        assert not m["degenerate"] and m["cost_spread"] >= 0.02, name
        assert m["cost_spread"] == pytest.approx(max(m["cost_by_terrain"].values())
                                                 - min(m["cost_by_terrain"].values()), abs=2e-4)
    assert t["degenerate"] == {}


def test_patern_plus_adapts_on_patern_minus_deployments(quick_tables):
    _, t, _ = quick_tables
    models = t["provenance"]["models"]
    for env in ("2-D", "2-N", "3-D", "3-N"):
        m = models[f"patern+-{env}-world0"]
        assert m["adapted_in"] == {"env": env, "world_seed": 0}
        assert len(m["deployments"]) == 2
        for d in m["deployments"]:
            assert "deployments" in d["recording"] and sum(d["walked_m"].values()) > 1.0
        novel = {"2-D": "pebble_pavement", "2-N": "pebble_pavement", "3-D": "bush", "3-N": "bush"}[env]
        walked = sum(d["walked_m"].get(novel, 0.0) for d in m["deployments"])
        assert m["novel_walked_m"][novel] == pytest.approx(walked, abs=0.01)
        oos = m["metrics_out_of_sample"]
        assert oos["scope"] == "out-of-sample" and 0 <= oos["before"]["rank_acc_vis"] <= 1


def test_quick_tables_show_the_papers_shape(quick_tables):
    _, t, _ = quick_tables
    al = t["aligned_pct"]
    assert al["patern-"]["1"] >= 95 and al["geometric"]["1"] < al["patern-"]["1"]
    # Where PATERN⁻'s own deployments walk the novel terrain at length (the bushes of environment 3, which it
    # takes for grass), PATERN⁺ keeps to preferred ground at least as well; in environment 2 PATERN⁻ leaves the
    # pebble path within metres, so its deployments teach PATERN⁺ little there (the paper's limitation).
    models = t["provenance"]["models"]
    for e in ("3-D", "3-N"):
        assert models[f"patern+-{e}-world0"]["novel_walked_m"]["bush"] > 3.0
        assert al["patern+"][e] >= al["patern-"][e] - 5
    assert al["patern+"]["3-N"] > al["patern-"]["3-N"] + 10  # at night the adaptation shows


def test_the_work_folder_is_reused(quick_tables, trained_model, known_datasets):
    _, tables, out = quick_tables
    res = run("evaluate", "--env", "2", "--lighting", "night", "--methods", "patern+", "--quick", "--model",
              trained_model, "--known", *known_datasets, "--work", out / "work")
    assert res.returncode == 0, res.stderr
    assert "building" not in res.stderr and "adapting" not in res.stderr
    assert "2-N" in res.stdout


@pytest.mark.parametrize("argv, fragments", [
    (["--env", "4"], ["unknown environment", "2-D"]),
    (["--env", "2-N", "--lighting", "day"], ["already night"]),
    (["--methods", "ganav"], ["unknown method", "ganav"]),
    (["--json", "out.txt"], ["--json", ".json"]),
    (["--trials", "0"], ["--trials"]),
    (["--env", "1", "--methods", "patern+"], ["nothing to run", "environment 1"]),
    (["--lighting", "night"], ["--lighting", "--env"]),
    (["--methods", "rca", "--ablations"], ["--ablations", "patern+"]),
    (["--methods", "geometric", "--rounds", "2"], ["--rounds", "patern+"]),
    (["--rounds", "5"], ["rounds must be 1-4", "5"]),
    (["--supplement", "0"], ["--supplement", "0-600"]),
    (["--world-seed", "2", "--adapt-world-seed", "2"], ["--adapt-world-seed", "another"]),
])
def test_bad_arguments_are_one_line_errors(argv, fragments, trained_model, known_datasets, tmp_path):
    res = invoke("evaluate", "--model", trained_model, "--known", *known_datasets, "--work", tmp_path / "w", *argv)
    one_line_error(res, *fragments)


def test_missing_model_is_a_one_line_error(known_datasets, tmp_path):
    one_line_error(run("evaluate", "--model", tmp_path / "nope", "--known", *known_datasets), "nope")  # as a user


def test_wrong_inputs_are_refused_before_any_trial(trained_model, known_datasets, tmp_path):
    args = ("--env", "1", "--methods", "geometric", "--model", trained_model)
    one_line_error(invoke("evaluate", *args, "--known", trained_model), "not a workbench dataset")
    unlabeled = tmp_path / "unlabeled"
    assert invoke("ingest", ROOT / "recordings" / "concrete_day.mcap", "--out", unlabeled, "--quiet").returncode == 0
    one_line_error(invoke("evaluate", *args, "--known", unlabeled), "labeled", str(unlabeled))
    work = tmp_path / "work-file"
    work.write_text("")
    one_line_error(invoke("evaluate", *args, "--known", *known_datasets, "--work", work), "--work", "folder")


def test_rrd_logs_every_closed_loop_step(trained_model, known_datasets, quick_tables, tmp_path):
    from workbench.viz.rrd import read_summary

    _, _, out = quick_tables
    rrd, js = tmp_path / "trials.rrd", tmp_path / "t.json"
    res = run("evaluate", "--env", "1", "--methods", "geometric,patern-", "--quick", "--model", trained_model,
              "--known", *known_datasets, "--work", out / "work", "--rrd", rrd, "--json", js, "--quiet")
    assert res.returncode == 0, res.stderr
    trials = {t["method"]: t for t in json.loads(js.read_text())["per_trial"]}
    e = read_summary(rrd).entities
    assert "/eval/1/world/reference" in e and e["/eval/1/world/terrain"].static
    steps = round(trials["patern-"]["duration_s"] / 0.4)  # one logged step per control step
    assert e["/eval/1/patern-/trial_0/camera"].sequence["step"] == list(range(steps))
    assert e["/eval/1/patern-/trial_0/bev/cost"].rows == steps
    # The viewer's time axis is the trial's own clock: step k at k control periods, within the trial's duration.
    for method, t in trials.items():
        sim = e[f"/eval/1/{method}/trial_0/world/path"]
        assert sim.timelines == {"step", "sim_time"}
        assert np.abs(np.array(sim.times["sim_time"]) - np.arange(sim.rows) * 0.4e9).max() <= 1  # ns
        assert sim.times["sim_time"][-1] / 1e9 <= t["duration_s"] + 1e-6
    assert e["/eval/1/geometric/trial_0/world/path"].rows == round(trials["geometric"]["duration_s"] / 0.4)
