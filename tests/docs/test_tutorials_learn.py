"""The learning tutorials run as written, one after another in one folder as a reader follows them: train and
adapt, then the review and the paper's tables of those models (tests/docs/pages.py). A file of their own, so that
the test workers share the pages' minutes."""

from __future__ import annotations

import filecmp
import json
import shutil

import pytest

from tests.docs.pages import TUTORIALS, link_samples, run_page

pytestmark = pytest.mark.slow  # the pipeline's commands on the sample logs; CI runs them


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
    summary = ran[0][1]
    assert "with PATERN⁻ (patern-) vs PATERN⁺ (patern+)" in summary
    assert "frames with BEV, cost maps and plans" in summary
    assert "open it with:" in summary


def test_paper(learned, monkeypatch):
    work, _ = learned
    monkeypatch.chdir(work)
    ran = run_page(TUTORIALS / "paper.md", work)
    out = ran[0][1]
    assert "Table I" in out and "Table II" in out and "Goal reached" in out
    result = json.loads((work / "out/tutorial/env2.json").read_text())
    assert {t["method"] for t in result["per_trial"]} == {"geometric", "patern-"}
