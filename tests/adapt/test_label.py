"""`workbench label`: an operator's answer for a cluster adapt could not extrapolate, retrained as adapt retrains,
recorded in model.json; answers accumulate in order; bad answers are one-line errors that write nothing."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from workbench.adapt.answers import apply, check_answer
from workbench.cli import main
from workbench.datasets import load as load_dataset
from workbench.errors import WorkbenchError
from workbench.models import load
from workbench.models.data import is_base
from workbench.models.meta import ClusterReport, OperatorAnswer
from workbench.models.preferences import parse


def mud_cluster(report: dict, novel_sources: dict[str, Path]) -> dict:
    (mud,) = [c for c in report["clusters"]
              if str(novel_sources["mud"]) in c["sources"] and c["decision"] == "no_match"]
    return mud


@pytest.fixture(scope="module")
def labeled(adapted, novel_sources, tmp_path_factory) -> tuple[Path, dict, dict]:
    """(model, its model.json, the re-run's report) of the mud cluster labeled as marble rocks."""
    plus, report = adapted
    out = tmp_path_factory.mktemp("labeled") / "patern+labeled"
    rep = out.with_name("label.json")
    cluster = mud_cluster(report, novel_sources)["name"]
    assert main(["label", str(plus), "--cluster", cluster, "--as", "marble_rocks", "--by", "test operator",
                 "--out", str(out), "--report", str(rep), "--quiet"]) == 0
    return out, json.loads((out / "model.json").read_text()), json.loads(rep.read_text())


def test_a_labeled_mud_cluster_ranks_below_concrete_and_grass_on_a_fresh_recording(labeled, make_recording,
                                                                                    tmp_path):
    """u_vis was trained with every labeled mud view a margin of 1 below every concrete and grass view, and fresh
    samples of one terrain spread by a tenth of that or less, so a fresh mud sample that f_vis embeds with the mud
    it was trained on keeps the order. Not guaranteed is f_vis embedding every fresh patch there (no loss ties
    unseen patches to the cluster): 90 % leaves a tenth of the fresh samples for that. Measured: 100 % on four
    fresh mud recordings; unlabeled, PATERN⁺ ranks fresh mud below grass in 51-100 % of the pairs, by recording."""
    model = load(labeled[0])

    def u(scenario: str, seed: int, duration: float = 6.0) -> np.ndarray:
        out = tmp_path / scenario
        assert main(["ingest", str(make_recording(scenario, duration=duration, seed=seed)), "--out", str(out),
                     "--quiet"]) == 0
        return model.utility_vis(model.embed_patches(np.asarray(load_dataset(out).patches[:, 0])))

    mud = u("mud", 51, 8.0)  # seeds no other test or committed log uses; ~30 mud samples
    for other, seed in (("concrete", 52), ("grass", 53)):
        assert np.mean(mud[:, None] < u(other, seed)[None, :]) >= 0.9, other


def test_the_answer_is_recorded_and_the_rest_of_the_adaptation_kept(labeled, adapted, novel_sources):
    _, before = adapted
    out, meta, report = labeled
    mud = mud_cluster(before, novel_sources)
    ad = meta["adaptation"]
    k = mud["name"]
    assert ad["answers"] == [{"cluster": k, "terrain": "marble_rocks", "rank": None, "by": "test operator",
                              "replaced": k, "replaced_decision": "no_match"}]
    (now,) = [c for c in ad["clusters"] if c["name"] == f"{k}=marble_rocks"]
    assert (now["decision"], now["decided_by"], now["assigned_rank"]) == ("labeled", "operator", 3)
    assert f"{k}=marble_rocks" in meta["preferences"][2] and "marble_rocks" in meta["preferences"][2]
    assert k not in (report["needs_operator_label"] or [])
    # The re-run made the very clusters adapt made, and decided the others as it did.
    plus = load(adapted[0]).meta.adaptation
    labeled_ad = load(out).meta.adaptation
    assert plus is not None and labeled_ad is not None
    assert [(c.n_samples, c.time_ranges) for c in labeled_ad.clusters] == [(c.n_samples, c.time_ranges)
                                                                          for c in plus.clusters]
    assert [c.name for c in labeled_ad.clusters if c.name != now["name"]] == [c.name for c in plus.clusters
                                                                              if c.name != k]
    oos = labeled_ad.metrics_out_of_sample  # the held-out data was found again: the new model measured on it
    assert oos is not None and oos.after is not None and oos.truth is not None
    assert ad["seed"] == 0 and len(ad["base_sha256"]) == 64


def test_answers_accumulate_in_order():
    def cluster(name, terrain=None):
        return ClusterReport(name=name, sources=[], time_ranges=[], n_samples=9, novelty_mean=1, vis_distance_mean=2,
                             nearest_known="grass", distance=0.5, threshold=1, distances={}, feature_distance=1,
                             feature_guard=1, decision="extrapolated" if terrain else "no_match",
                             assigned_terrain=terrain)

    clusters = [cluster("novel-1≈grass", "grass"), cluster("novel-2")]
    base = parse(["concrete", "grass", "marble_rocks"])
    answers = [OperatorAnswer("novel-2", rank=4), OperatorAnswer("novel-1", terrain="concrete", by="ann")]
    ranking = apply(clusters, base, answers)
    assert ranking.to_json() == [["concrete", "novel-1=concrete"], ["grass"], ["marble_rocks"], ["novel-2"]]
    assert [(c.name, c.decision, c.assigned_rank) for c in clusters] == [("novel-1=concrete", "labeled", 1),
                                                                          ("novel-2", "labeled", 4)]
    # A later answer for a cluster replaces its earlier one; a group left empty goes.
    clusters = [cluster("novel-1≈grass", "grass"), cluster("novel-2")]
    ranking = apply(clusters, base, [*answers, OperatorAnswer("novel-2", terrain="marble_rocks")])
    assert ranking.to_json() == [["concrete", "novel-1=concrete"], ["grass"], ["marble_rocks", "novel-2=marble_rocks"]]
    # Its own group does not count: answering again "a new least-preferred group" keeps it one.
    own = parse(["concrete", "grass", "marble_rocks", "novel-2"])
    check_answer(OperatorAnswer("novel-2", rank=4), own, ["concrete", "grass", "marble_rocks"])
    with pytest.raises(WorkbenchError, match="1 to 3, or 4"):
        check_answer(OperatorAnswer("novel-2", rank=5), own, ["concrete", "grass", "marble_rocks"])


def _error(capsys, *argv) -> str:
    assert main(["label", *map(str, argv), "--quiet"]) == 1
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("workbench label: error: "), lines
    return lines[0]


def test_bad_answers_are_one_line_errors_and_write_nothing(adapted, trained_model, known_datasets, novel_sources,
                                                            tmp_path, capsys):
    plus, report = adapted
    out = tmp_path / "out"
    k = mud_cluster(report, novel_sources)["name"]
    names = [c["name"] for c in report["clusters"]]
    assert all(n in _error(capsys, plus, "--cluster", "novel-99", "--as", "grass", "--out", out) for n in names)
    assert "not a terrain of the model's ranking" in _error(capsys, plus, "--cluster", k, "--as", "mud", "--out", out)
    assert "novel cluster" in _error(capsys, plus, "--cluster", k, "--as", names[0], "--out", out)
    for answer in ((), ("--as", "grass", "--rank", "1")):
        assert "exactly one of --as" in _error(capsys, plus, "--cluster", k, *answer, "--out", out)
    for rank in ("0", "5"):  # 3 groups: 4 is a new least-preferred one, 5 is out of range
        assert "1 to 3, or 4" in _error(capsys, plus, "--cluster", k, "--rank", rank, "--out", out)
    assert "not a PATERN⁺ model" in _error(capsys, trained_model, "--cluster", k, "--as", "grass", "--out", out)
    out.mkdir()
    (out / "model.json").write_text("{}")
    assert "already exists" in _error(capsys, plus, "--cluster", k, "--as", "grass", "--out", out)
    # Inputs that are not the model's: a known dataset of other bytes, the novel sources in another order.
    other = [known_datasets[1], known_datasets[0], known_datasets[2]]
    line = _error(capsys, plus, "--cluster", k, "--as", "grass", "--known", *other, "--out", tmp_path / "o2")
    assert f"{known_datasets[1]}: not the dataset the model saw" in line
    novel = list(map(str, novel_sources.values()))
    line = _error(capsys, plus, "--cluster", k, "--as", "grass", "--novel", *novel[1:], novel[0], "--out",
                  tmp_path / "o2")
    assert f"{novel[1]}: not the novel source the model was adapted on" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"] and json.loads((out / "model.json").read_text()) == {}


def test_the_base_is_known_by_its_bytes(adapted, trained_model, tmp_path):
    """A review takes τ from a PATERN⁺ whose base it shows: the same model, even moved, and no other."""
    ad = load(adapted[0]).meta.adaptation
    assert ad is not None and is_base(ad, trained_model)
    moved = shutil.copytree(trained_model, tmp_path / "moved")
    assert is_base(ad, moved) and not is_base(ad, adapted[0]) and not is_base(ad, tmp_path / "none")
