"""PATERN⁻ on the sample logs: accurate latent spaces and ranking, exact reloads, reproducible weights."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from safetensors.numpy import load_file

from tests.cli_helpers import invoke, one_line_error, run
from workbench.cli import main
from workbench.datasets import load as load_dataset
from workbench.models import load
from workbench.models.networks import n_parameters
from workbench.models.preferences import parse


def test_metrics_on_the_sample_logs(trained_model):
    meta = json.loads((trained_model / "model.json").read_text())
    m = meta["metrics"]
    for key in ("triplet_acc_vis", "triplet_acc_pro", "knn_acc_vis", "knn_acc_pro", "rank_acc_vis", "u_agreement_mse"):
        assert isinstance(m[key], float), key
    # The bar is 95 %; these logs reach 100 %, pinned with a small tolerance.
    assert m["knn_acc_vis"] >= 0.97 and m["knn_acc_pro"] >= 0.97
    assert m["rank_acc_vis"] >= 0.97
    assert m["triplet_acc_vis"] >= 0.95 and m["triplet_acc_pro"] >= 0.95
    assert m["u_agreement_mse"] < 0.3 and m["u_agreement_corr"] > 0.8
    assert set(meta["clusters"]["pro"]) == set(meta["clusters"]["vis"]) == {"concrete", "grass", "marble_rocks"}
    assert all(c["count"] > 20 and 0 <= c["spread"] < 1.0 for c in meta["clusters"]["pro"].values())
    assert [d["sha256"] for d in meta["datasets"]] and meta["versions"]["torch"]
    assert meta["preferences"] == [["concrete"], ["grass"], ["marble_rocks"]]


def test_architecture_sizes(trained_model):
    model = load(trained_model)
    assert 200_000 <= n_parameters(model.f_vis) <= 300_000
    assert 3_000 <= n_parameters(model.f_pro) <= 5_000
    phi = model.embed_patches(np.zeros((2, 64, 64, 3), np.uint8))
    assert phi.shape == (2, 8)
    assert (model.utility_vis(phi) >= 0).all()


def test_reload_reproduces_outputs_and_cost_follows_preferences(trained_model, known_datasets):
    a, b = load(trained_model), load(trained_model)
    ds = load_dataset([str(p) for p in known_datasets])
    patches = np.asarray(ds.patches[:, 0])
    assert np.array_equal(a.embed_patches(patches), b.embed_patches(patches))
    assert np.array_equal(a.embed_features(ds.features), b.embed_features(ds.features))
    cost = a.cost(patches)
    assert np.allclose(cost, np.exp(-a.utility_vis(a.embed_patches(patches))))
    by = {t: np.median(cost[ds.labels == t]) for t in ("concrete", "grass", "marble_rocks")}
    assert by["concrete"] < by["grass"] < by["marble_rocks"], by


def test_same_seed_same_weights(known_datasets, prefs_file, tmp_path):
    outs = []
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        out = tmp_path / name
        assert main(["train", *map(str, known_datasets), "--preferences", str(prefs_file), "--out", str(out),
                     "--epochs", "3", "--seed", str(seed), "--quiet"]) == 0
        outs.append(load_file(str(out / "model.safetensors")))
    a, b, c = outs
    assert a.keys() == b.keys()
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not all(np.array_equal(a[k], c[k]) for k in a)


def test_same_seed_same_bytes_two_trainings_at_a_time(known_datasets, prefs_file, tmp_path):
    # Two trainings at once share the cores: the bits must not depend on how the threads were scheduled.
    def start(name: str) -> subprocess.Popen:
        return subprocess.Popen([sys.executable, "-m", "workbench", "train", *map(str, known_datasets),
                                 "--preferences", str(prefs_file), "--out", str(tmp_path / name), "--epochs", "3",
                                 "--seed", "3", "--quiet"], stderr=subprocess.PIPE, text=True)

    for pair in (("a", "b"), ("c", "d")):
        procs = [start(name) for name in pair]
        for proc in procs:
            assert proc.wait(timeout=300) == 0, proc.communicate()[1]
    weights = {(tmp_path / n / "model.safetensors").read_bytes() for n in "abcd"}
    assert len(weights) == 1


def test_info_describes_the_model(trained_model):
    res = subprocess.run([sys.executable, "-m", "workbench", "info", str(trained_model), "--json"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    d = json.loads(res.stdout)
    assert d["kind"] == "model" and d["metrics"]["knn_acc_vis"] >= 0.95
    assert d["parameters"]["f_vis"] > 200_000


def test_grouped_preferences():
    p = parse(["concrete", ["dirt", "gravel"], "marble_rocks"])
    assert p.rank == {"concrete": 0, "dirt": 1, "gravel": 1, "marble_rocks": 2}


@pytest.mark.parametrize("prefs,fragment", [
    ('order = ["concrete", "grass", "marble_rocks", "lava"]', "lava"),
    ('order = ["concrete", "grass"]', "marble_rocks"),
    ('order = ["concrete", "grass", "concrete"]', "twice"),
    ('order = "concrete"', "order"),
    ('ordre = ["concrete"]', "ordre"),
    ('order = ["concrete", ', "TOML"),
])
def test_bad_preferences(known_datasets, tmp_path, prefs, fragment):
    p = tmp_path / "bad.toml"
    p.write_text(prefs + "\n")
    out = tmp_path / "m"
    one_line_error(invoke("train", *map(str, known_datasets), "--preferences", str(p), "--out", str(out)), "bad.toml",
                   fragment)
    assert not out.exists() and not [x for x in tmp_path.iterdir() if x.name.startswith(".")]


def test_bad_data(known_datasets, prefs_file, tmp_path, trained_model):
    from pathlib import Path

    root = Path(__file__).resolve().parents[2] / "recordings"
    unlabeled = tmp_path / "unlabeled"
    assert main(["ingest", str(root / "mud_day.mcap"), "--out", str(unlabeled), "--quiet"]) == 0
    one_line_error(invoke("train", str(unlabeled), "--preferences", str(prefs_file), "--out", str(tmp_path / "m")),
                   "no labeled samples")
    # Another feature schema: a dataset ingested with other PSD bands cannot join the others.
    cfg = tmp_path / "bands.toml"
    cfg.write_text("[features]\nslow_bands = [0.5, 2.0, 6.0]\n")
    other = tmp_path / "other"
    assert main(["ingest", str(root / "concrete_day.mcap"), "--terrain", "concrete", "--topics", str(cfg),
                 "--out", str(other), "--quiet"]) == 0
    one_line_error(invoke("train", str(other), *map(str, known_datasets[1:]), "--preferences", str(prefs_file),
                       "--out", str(tmp_path / "m")), "feature")
    one_line_error(invoke("train", *map(str, known_datasets), "--preferences", str(prefs_file), "--out",
                       str(trained_model)), "exists", "--force")
    one_line_error(run("train", str(tmp_path / "nope"), "--preferences", str(prefs_file), "--out",
                       str(tmp_path / "m")), "nope")
    assert not (tmp_path / "m").exists()
