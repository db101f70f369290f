"""PATERN⁺ end to end: novel terrains get the preference of the known terrain they feel like, mud is reported
for an operator, a fresh log of a known terrain is not novel, and the retrained u_vis ranks the novel terrain."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.adapt.conftest import ROOT
from tests.cli_helpers import invoke, one_line_error
from workbench.cli import main
from workbench.datasets import load as load_dataset
from workbench.models import load

EXPECT = {  # novel source -> the known terrain it must end up ranked as (None: no_match)
    "pebble_pavement": "concrete", "bush": "marble_rocks", "grass_night": "grass", "mud": None,
    "concrete_night": "concrete", "concrete_shadows": "concrete",
}


def ranked_as(report: dict, source: Path) -> tuple[str | None, str]:
    """(assigned terrain, decision) of the cluster holding most of `source`'s novel samples."""
    hits = [c for c in report["clusters"] if str(source) in c["sources"]]
    assert hits, f"no cluster holds {source}"
    best = max(hits, key=lambda c: sum(t["end_s"] - t["start_s"] for t in c["time_ranges"] if t["source"] == str(source)))
    return best["assigned_terrain"], best["decision"]


def test_report_schema(adapted):
    _, report = adapted
    for c in report["clusters"]:
        for key in ("name", "sources", "time_ranges", "n_samples", "novelty_mean", "nearest_known", "distance",
                    "threshold", "decision", "assigned_terrain", "assigned_rank"):
            assert key in c, key
        assert c["decision"] in ("extrapolated", "no_match")
        assert (c["assigned_terrain"] is None) == (c["decision"] == "no_match")
    assert {"novel_fraction", "rank_acc_vis"} <= set(report["metrics_before"]) & set(report["metrics_after"])


def test_decisions(adapted, novel_sources, trained_model):
    _, report = adapted
    frac = {Path(s["source"]).name: s["novel_fraction"] for s in report["per_source"]}
    base = load(trained_model)
    for name, expected in EXPECT.items():
        src = novel_sources[name]
        if frac[name] <= 0.05:
            # Not visually novel at all: PATERN⁻ itself must already rank it as the expected terrain.
            assert expected is not None, f"{name} should have been flagged"
            ds = load_dataset(src)
            u = base.utility_vis(base.embed_patches(np.asarray(ds.patches[:, 0])))
            ref = {t: base.meta.clusters["vis"][t].centroid for t in ("concrete", "grass", "marble_rocks")}
            phi = base.embed_patches(np.asarray(ds.patches[:, 0]))
            nearest = min(ref, key=lambda t: np.linalg.norm(phi - np.array(ref[t]), axis=1).mean())
            assert nearest == expected, (name, nearest, float(u.mean()))
            continue
        terrain, decision = ranked_as(report, src)
        assert terrain == expected, (name, terrain, decision)
        assert decision == ("no_match" if expected is None else "extrapolated")
    assert frac["grass_fresh"] <= 0.05, "a fresh daylight log of a known terrain is not novel"
    assert any(c["decision"] == "no_match" for c in report["clusters"]) and report["needs_operator_label"]


def test_adapted_utility_keeps_the_base_models_level(adapted, trained_model, known_datasets):
    """anchor=base: the known data's mean utility is the base model's, so the planner weighs preferences as before."""
    out, _ = adapted
    ds = load_dataset([str(p) for p in known_datasets])
    means = [float(load(m).embed_views(np.asarray(ds.patches), ds.views)[1].mean()) for m in (trained_model, out)]
    assert means[1] == pytest.approx(means[0], abs=1e-3)
    assert load(out).meta.adaptation.anchor == "base"


def test_adapted_utility_ranks_the_novel_terrain(adapted, novel_sources, known_datasets):
    out, _ = adapted
    plus = load(out)
    assert plus.meta.stage == "patern+" and plus.meta.adaptation is not None and plus.meta.adaptation.clusters

    def utilities(path) -> np.ndarray:
        ds = load_dataset(path)
        return plus.utility_vis(plus.embed_patches(np.asarray(ds.patches[:, 0])))

    pebble = utilities(novel_sources["pebble_pavement"])
    known = {Path(p).name: utilities(p) for p in known_datasets}

    def above(a, b) -> float:
        return float(np.mean(a[:, None] > b[None, :]))

    assert above(pebble, known["grass"]) >= 0.95
    assert above(known["concrete"], known["grass"]) >= 0.95
    assert above(known["grass"], known["marble_rocks"]) >= 0.95
    assert above(known["concrete"], known["marble_rocks"]) >= 0.95


def test_decisions_reproducible_with_the_same_seed(adapted, trained_model, known_datasets, novel_sources, tmp_path):
    _, full = adapted
    reports = []
    for i in range(2):
        rep = tmp_path / f"r{i}.json"
        assert main(["adapt", str(trained_model), "--known", *map(str, known_datasets), "--novel",
                     *map(str, novel_sources.values()), "--dry-run", "--report", str(rep), "--quiet"]) == 0
        reports.append(json.loads(rep.read_text()))

    def key(r):
        return [(c["name"], c["n_samples"], c["decision"], c["assigned_terrain"]) for c in r["clusters"]]

    assert key(reports[0]) == key(reports[1]) == key(full)


def test_nothing_novel_writes_no_model(trained_model, known_datasets, novel_sources, tmp_path):
    out = tmp_path / "plus"
    res = subprocess.run([sys.executable, "-m", "workbench", "adapt", str(trained_model), "--known",
                          *map(str, known_datasets), "--novel", str(novel_sources["grass_fresh"]), "--out", str(out),
                          "--quiet"], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "nothing novel" in res.stdout and not out.exists()


def test_bad_input(trained_model, known_datasets, novel_sources, make_recording, tmp_path):
    known = list(map(str, known_datasets))
    out = tmp_path / "plus"
    novel = str(novel_sources["mud"])
    one_line_error(invoke("adapt", str(trained_model), "--known", *known, "--novel", novel, "--out", str(out),
                       "--threshold", "0"), "threshold")
    cfg = tmp_path / "bands.toml"
    cfg.write_text("[features]\nslow_bands = [0.5, 2.0, 6.0]\n")
    other = tmp_path / "other"
    assert main(["ingest", str(ROOT / "mud_day.mcap"), "--topics", str(cfg), "--out", str(other), "--quiet"]) == 0
    one_line_error(invoke("adapt", str(trained_model), "--known", *known, "--novel", str(other), "--out", str(out)),
                   "feature schemas")
    from tests.ingest import logtools as lt

    no_imu = lt.drop_topic(lt.IMU)(make_recording("mud", duration=6.0), tmp_path / "no_imu.mcap")
    one_line_error(invoke("adapt", str(trained_model), "--known", *known, "--novel", str(no_imu), "--out", str(out)),
                   "no_imu.mcap", "imu")
    one_line_error(invoke("adapt", str(tmp_path / "nomodel"), "--known", *known, "--novel", novel, "--out", str(out)),
                   "nomodel")
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_empty_novel_set_and_other_geometry(trained_model, known_datasets, tmp_path):
    from workbench.datasets import DatasetWriter
    from workbench.datasets.info import PatchInfo

    model = load(trained_model)
    ref = load_dataset(known_datasets[0])
    empty = tmp_path / "empty"
    with DatasetWriter(empty, 0, ref.info.n_views, ref.feature_names, dict(ref.info.features.groups), {}) as w:
        w.set_rows({"id": [], "source": np.zeros(0, np.int32), "time_s": np.zeros(0), "stamp_ns": np.zeros(0, np.int64),
                    "x": np.zeros(0), "y": np.zeros(0), "yaw": np.zeros(0), "speed": np.zeros(0), "terrain": [],
                    "features": np.zeros((0, model.n_features), np.float32)})
    out = tmp_path / "plus"
    one_line_error(invoke("adapt", str(trained_model), "--known", *map(str, known_datasets), "--novel", str(empty),
                       "--out", str(out)), "empty")
    coarse = tmp_path / "coarse"
    cfg = tmp_path / "coarse.toml"
    cfg.write_text("[sampling]\npx_per_m = 100.0\n")
    assert main(["ingest", str(ROOT / "mud_day.mcap"), "--topics", str(cfg), "--out", str(coarse), "--quiet"]) == 0
    one_line_error(invoke("adapt", str(trained_model), "--known", *map(str, known_datasets), "--novel", str(coarse),
                       "--out", str(out)), "patch geometry")
    assert not out.exists()


def test_damaged_known_patches_refused(trained_model, known_datasets, novel_sources, tmp_path):
    """adapt retrains on every known patch, so it hashes patches.npy against info.json before it starts."""
    known = tmp_path / "known"
    shutil.copytree(known_datasets[0], known)
    patches = known / "shards" / "00000" / "patches.npy"  # the recording's shard
    data = bytearray(patches.read_bytes())
    data[-1] ^= 0xFF
    patches.write_bytes(bytes(data))
    argv = ["adapt", str(trained_model), "--known", str(known), *map(str, known_datasets[1:]), "--novel",
            str(novel_sources["pebble_pavement"]), "--out", str(tmp_path / "plus"), "--quiet"]
    one_line_error(invoke(*argv), f"{patches}: sha256 differs from info.json")
    assert not (tmp_path / "plus").exists()


def test_every_novel_sample_is_accounted_for_in_retraining(adapted):
    """Per cluster: its seconds and metres, and where its samples went; an extrapolated cluster always trains."""
    _, report = adapted
    assert report["balance"] == "clusters" and report["novel_split"] == "train" and report["anchor"] == "base"
    assert isinstance(report["level_shift"], float)
    ranked = [c for c in report["clusters"] if c["assigned_rank"] is not None]
    assert ranked
    for c in report["clusters"]:
        assert c["n_train"] + c["n_val"] + c["n_dropped"] == (c["n_samples"] if c["assigned_rank"] else 0), c
        assert c["metres"] == pytest.approx(c["n_samples"] * 0.1, abs=1e-6)  # the ingest's 0.1 m spacing
        spans = sum(t["end_s"] - t["start_s"] for t in c["time_ranges"])
        assert c["seconds"] == pytest.approx(spans, abs=0.01) and c["seconds"] > 0
    for c in ranked:  # novel_split "train": every sample of an extrapolated cluster trains
        assert c["n_train"] == c["n_samples"] and c["n_val"] == c["n_dropped"] == 0
    small = [c["name"] for c in ranked if c["n_train"] < 50]
    assert [w.split(" ")[1] for w in report["warnings"]] == small
    assert all("record ≥" in w for w in report["warnings"])



def test_adapt_refuses_an_unknown_balance(trained_model, known_datasets, novel_sources, capsys):
    argv = ["adapt", str(trained_model), "--known", *map(str, known_datasets), "--novel",
            str(novel_sources["pebble_pavement"]), "--dry-run", "--balance", "sideways", "--quiet"]
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2 and "invalid choice: 'sideways'" in capsys.readouterr().err
