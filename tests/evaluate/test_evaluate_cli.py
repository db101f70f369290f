import json

import pytest

from tests.cli_helpers import one_line_error, run
from tests.conftest import ROOT
from workbench.evaluate.tables import ENVS, METHODS


@pytest.fixture(scope="module")
def quick_tables(trained_model, known_datasets, tmp_path_factory):
    out = tmp_path_factory.mktemp("evaluate")
    res = run("evaluate", "--paper-tables", "--quick", "--model", trained_model, "--known", *known_datasets,
              "--work", out / "work", "--json", out / "tables.json", "--csv", out / "trials.csv", "--quiet")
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


def test_quick_tables_show_the_papers_shape(quick_tables):
    _, t, _ = quick_tables
    al = t["aligned_pct"]
    assert al["patern-"]["1"] >= 95 and al["geometric"]["1"] < al["patern-"]["1"]
    # Adapted on the environments' own recordings, PATERN⁺ keeps to preferred ground where PATERN⁻ may not.
    assert all(al["patern+"][e] >= al["patern-"][e] - 5 for e in ("2-D", "2-N", "3-D", "3-N"))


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
])
def test_bad_arguments_are_one_line_errors(argv, fragments, trained_model, known_datasets, tmp_path):
    res = run("evaluate", "--model", trained_model, "--known", *known_datasets, "--work", tmp_path / "w", *argv)
    one_line_error(res, *fragments)


def test_missing_model_is_a_one_line_error(known_datasets, tmp_path):
    one_line_error(run("evaluate", "--model", tmp_path / "nope", "--known", *known_datasets), "nope")


def test_wrong_inputs_are_refused_before_any_trial(trained_model, known_datasets, tmp_path):
    args = ("--env", "1", "--methods", "geometric", "--model", trained_model)
    one_line_error(run("evaluate", *args, "--known", trained_model), "not a workbench dataset")
    unlabeled = tmp_path / "unlabeled"
    assert run("ingest", ROOT / "recordings" / "concrete_day.mcap", "--out", unlabeled, "--quiet").returncode == 0
    one_line_error(run("evaluate", *args, "--known", unlabeled), "labeled", str(unlabeled))
    work = tmp_path / "work-file"
    work.write_text("")
    one_line_error(run("evaluate", *args, "--known", *known_datasets, "--work", work), "--work", "folder")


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
    assert e["/eval/1/geometric/trial_0/world/path"].rows == round(trials["geometric"]["duration_s"] / 0.4)
