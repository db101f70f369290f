"""The tutorials and "Using the workbench from Python" run as written (tests/docs/pages.py), so that they cannot rot;
what they tell the reader is checked against what the commands print and write."""

from __future__ import annotations

import filecmp
import json
import logging
import shutil

import pytest

from tests.docs.pages import ROOT, blocks, commands, link_samples, run_page
from workbench.cli import main

DOCS = ROOT / "docs"
TUTORIALS = DOCS / "tutorials"


def test_every_tutorial_has_commands_the_tests_run():
    pages = sorted(p.name for p in TUTORIALS.glob("*.md") if p.name != "index.md")
    assert pages == ["own-robot.md", "paper.md", "ray.md", "review.md", "train-adapt.md"]
    for name in pages:
        assert any(lang == "sh" and commands(body) for lang, _, body in blocks(TUTORIALS / name)), name


pytestmark = pytest.mark.slow  # each runs the pipeline's commands on the sample logs (10-60 s); CI runs them


def test_own_robot(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    link_samples(tmp_path)
    ran = {argv[0]: out for argv, out in run_page(TUTORIALS / "own-robot.md", tmp_path)}
    assert "/spot/camera/frontleft/image" in ran["inspect"] and "/vectornav" not in ran["inspect"]
    info = ran["info"]  # the page says: joints alone, labeled concrete
    assert "(joints; no feet, inertial)" in info and "terrain   concrete" in info
    assert (tmp_path / "out/tutorial/robot-concrete/info.json").is_file()


def test_ray(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    link_samples(tmp_path)
    ran = run_page(TUTORIALS / "ray.md", tmp_path)
    assert [argv[0] for argv, _ in ran] == ["ingest", "info"]
    # the page's claim: byte for byte what one process writes
    one = tmp_path / "out/tutorial/novel-one"
    assert main(["ingest", "recordings/pebble_pavement_day.mcap", "recordings/bush_day.mcap", "--out", str(one),
                 "--quiet"]) == 0
    jobs = tmp_path / "out/tutorial/novel-jobs"
    files = sorted(p.relative_to(one) for p in one.rglob("*") if p.is_file())
    assert files and files == sorted(p.relative_to(jobs) for p in jobs.rglob("*") if p.is_file())
    assert all(filecmp.cmp(one / f, jobs / f, shallow=False) for f in files)


@pytest.fixture(scope="module")
def learned(trained_model, known_datasets, tmp_path_factory):
    """train-adapt.md run in a fresh folder. Its `workbench train` is the session's model: the same datasets,
    ranking and seed, so the same bytes (README, "Determinism"), trained once per run rather than twice."""
    work = tmp_path_factory.mktemp("tutorial")
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(work)
        link_samples(work)

        def stand_in(argv: list[str]) -> bool:
            if argv[0] != "train":
                return False
            assert argv == ["train", "out/tutorial/concrete", "out/tutorial/grass", "out/tutorial/marble_rocks",
                            "--preferences", "examples/preferences.toml", "--out", "out/tutorial/patern-"]
            for mine, theirs in zip(argv[1:4], known_datasets):  # the page's data is the session's, byte for byte
                files = sorted(f.relative_to(theirs) for f in theirs.rglob("*") if f.is_file() and "info" not in f.name)
                assert files and all(filecmp.cmp(work / mine / f, theirs / f, shallow=False) for f in files)
            shutil.copytree(trained_model, work / "out/tutorial/patern-")
            return True

        ran = run_page(TUTORIALS / "train-adapt.md", work, stand_in=stand_in)
    return work, ran


def test_train_and_adapt(learned):
    work, ran = learned
    outputs = {(argv[0], argv[1]): out for argv, out in ran}
    model_info = outputs[("info", "out/tutorial/patern-")]
    for figure in ("triplet_acc_vis", "knn_acc_pro", "rank_acc_vis", "u_agreement_corr", "n_val"):
        assert figure in model_info  # every figure the page explains is printed
    assert "concrete > grass > marble_rocks" in model_info
    adapt_out = outputs[("adapt", "out/tutorial/patern-")]
    for line in ("samples are visually novel", "nearest known", "Φ_pro dist", "decision", "in retraining",
                 "in-sample metrics before", "in-sample metrics after"):
        assert line in adapt_out, line
    report = json.loads((work / "out/tutorial/adaptation.json").read_text())
    decided = {c["assigned_terrain"] for c in report["clusters"] if c["decision"] == "extrapolated"}
    assert decided == {"concrete", "marble_rocks"}  # the page: pebble pavement feels like concrete, bush like rocks


def test_review(learned, monkeypatch):
    work, _ = learned
    monkeypatch.chdir(work)
    ran = run_page(TUTORIALS / "review.md", work)
    assert (work / "out/tutorial/review.rrd").stat().st_size > 100_000
    assert "open it with:" in ran[0][1]


def test_paper(learned, monkeypatch):
    work, _ = learned
    monkeypatch.chdir(work)
    ran = run_page(TUTORIALS / "paper.md", work)
    out = ran[0][1]
    assert "Table I" in out and "Table II" in out and "Goal reached" in out
    result = json.loads((work / "out/tutorial/env2.json").read_text())
    assert {t["method"] for t in result["per_trial"]} == {"geometric", "patern-"}


def test_python_page(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    link_samples(tmp_path)
    namespace: dict = {}
    logger = logging.getLogger("workbench")
    try:
        run_page(DOCS / "python.md", tmp_path, namespace=namespace)
        logger.getChild("ingest").info("a note")  # the page's capture hears the library's loggers
        assert namespace["notes"] == ["a note"]
    finally:  # the page's logging settings are left to this test
        logger.removeHandler(namespace.get("handler"))
        logger.setLevel(logging.NOTSET)
    out = capsys.readouterr().out
    assert "mcap ros2" in out and "/vectornav/IMU" in out
    assert namespace["batch"]["patches"].shape == (16, 4, 64, 64, 3)
    assert namespace["ds"].terrains == ["concrete"]
    assert namespace["summary"] is not None and (tmp_path / "out/python/review.rrd").is_file()
    report = namespace["report"]  # adaptation saw every sample of the novel dataset the page ingested
    assert report.n_novel_samples == namespace["novel"][0].n_samples == len(namespace["load"]("out/python/novel")) > 0
    assert f"of {report.n_novel_samples} samples are visually novel" in out
    assert namespace["model"].meta.training.config["epochs"] == 3
