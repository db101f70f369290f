"""model.json as typed metadata: an old-version file loads with its keys, is written back with the documented keys,
and a malformed one is refused in one line naming the file."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from workbench.errors import WorkbenchError
from workbench.models.meta import Adaptation, LatentCluster, ModelMeta
from workbench.models.model import VERSION, PaternModel, load
from workbench.models.networks import Architecture
from workbench.records import to_json

N_FEATURES = 6

# A PATERN⁺ model.json as version 1 wrote it: f_vis without vis_pool / vis_padding (padded convolutions on the full
# patch), an adaptation from before `rule`, `keep_familiar` and `decided_by` existed, and a key this version does
# not know.
OLD = {
    "format": "workbench-model", "version": 1, "n_features": N_FEATURES, "stage": "patern+",
    "architecture": {"embed_dim": 8, "normalize_pro": True, "normalize_vis": True, "pro_hidden": 16,
                     "utility_hidden": 16, "vis_channels": [32, 64, 128]},
    "normalization": {"mean": [0.5] * N_FEATURES, "std": [2.0] * N_FEATURES},
    "preferences": [["concrete", "novel-1≈concrete"], ["grass"], ["marble_rocks"]],
    "base_preferences": [["concrete"], ["grass"], ["marble_rocks"]],
    "feature_names": [f"inertial.f{i}" for i in range(N_FEATURES)],
    "feature_groups": {"inertial": True, "joints": False, "feet": False},
    "metrics": {"rank_acc_vis": 0.98, "n_val": 40, "u_agreement_corr": None},
    "clusters": {"pro": {"concrete": {"centroid": [0.1] * 8, "spread": 0.05, "count": 30}},
                 "vis": {"concrete": {"centroid": [0.2] * 8, "spread": 0.04, "count": 30}}},
    "datasets": [{"path": "/data/concrete", "sha256": "ab" * 32, "n_samples": 99}],
    "training": {"config": {"seed": 0, "epochs": 40}, "history": {"f_vis": {"epochs": 3}}, "n_train": 60,
                 "n_val": 40},
    "versions": {"workbench": "0.0.9", "torch": "2.13.0", "numpy": "2.4.6"},
    "adaptation": {
        "base_model": "out/patern-", "mu": 1.0, "feature_guard": True,
        "calibration": {"tau_u": 0.39, "vis_radius": {"concrete": 0.36}},
        "clusters": [{"name": "novel-1≈concrete", "sources": ["pebble.mcap"],
                      "time_ranges": [{"source": "pebble.mcap", "start_s": 1.0, "end_s": 9.5}], "n_samples": 40,
                      "novelty_mean": 1.4, "vis_distance_mean": 3.0, "nearest_known": "concrete", "distance": 0.2,
                      "threshold": 1.0, "distances": {"concrete": 0.2}, "feature_distance": 0.8,
                      "feature_guard": 1.8, "decision": "extrapolated", "assigned_terrain": "concrete",
                      "assigned_rank": 1, "reason": "feels like concrete"}],
        "familiar": {"grass": 12}},
    "lab_notes": "kept as read",
}


def _old_model(tmp_path):
    arch = Architecture(vis_pool=1, vis_padding=2)  # the layout version 1 had
    torch.manual_seed(0)
    model = PaternModel(arch, N_FEATURES, ModelMeta([["concrete"]], OLD["feature_names"]))
    model.save(tmp_path / "m")
    (tmp_path / "m" / "model.json").write_text(json.dumps(OLD))
    return tmp_path / "m", model


def test_an_old_version_model_loads_typed(tmp_path):
    path, made = _old_model(tmp_path)
    model = load(path)
    m = model.meta
    assert model.file_version == 1 and model.arch.vis_pool == 1 and model.arch.vis_padding == 2
    assert np.allclose(model.mean, 0.5) and np.allclose(model.std, 2.0)
    assert m.stage == "patern+" and m.preferences[0] == ["concrete", "novel-1≈concrete"]
    assert m.clusters["pro"]["concrete"] == LatentCluster([0.1] * 8, 0.05, 30)
    assert m.metrics["u_agreement_corr"] is None  # undefined when written: null, as the file has it
    assert m.training is not None and m.training.n_train == 60 and m.datasets[0].n_samples == 99
    ad = m.adaptation
    assert isinstance(ad, Adaptation)
    # Keys newer than the file take what that version did: the workbench rule, familiar samples not kept.
    assert (ad.rule, ad.keep_familiar, ad.clusters[0].decided_by) == ("workbench", False, "")
    assert ad.clusters[0].time_ranges[0].end_s == 9.5 and ad.calibration.tau_u == 0.39
    assert m.extra == {"lab_notes": "kept as read"}
    patches = np.random.default_rng(0).integers(0, 256, (3, 64, 64, 3), dtype=np.uint8)
    assert np.array_equal(model.cost(patches), made.cost(patches))  # the weights are the ones written


def test_saving_writes_the_documented_keys(tmp_path):
    path, _ = _old_model(tmp_path)
    load(path).save(tmp_path / "again")
    again = json.loads((tmp_path / "again" / "model.json").read_text())
    assert again["version"] == VERSION and again["architecture"]["vis_pool"] == 1
    assert set(OLD) <= set(again), set(OLD) - set(again)
    assert again["adaptation"]["clusters"][0]["assigned_terrain"] == "concrete"
    assert again["clusters"] == OLD["clusters"] and again["lab_notes"] == "kept as read"
    assert again["metrics"]["u_agreement_corr"] is None  # NaN is written as null, as before


@pytest.mark.parametrize("change, words", [
    (lambda d: d.pop("feature_names"), "feature_names"),
    (lambda d: d["normalization"].update(mean=[0.0] * 2), "n_features"),
    (lambda d: d["adaptation"]["clusters"][0].pop("decision"), "decision"),
    (lambda d: d["clusters"]["pro"]["concrete"].update(count="many"), "count"),
])
def test_a_malformed_model_json_is_one_line_naming_the_file(tmp_path, change, words):
    path, _ = _old_model(tmp_path)
    meta = json.loads((path / "model.json").read_text())
    change(meta)
    (path / "model.json").write_text(json.dumps(meta))
    with pytest.raises(WorkbenchError, match=words) as e:
        load(path)
    assert str(e.value).startswith(str(path)) and "\n" not in str(e.value)


def test_to_json_is_what_save_writes(tmp_path):
    meta = ModelMeta([["a"], ["b"]], ["x"], metrics={"m": float("nan")})
    out = to_json(meta)
    assert out["metrics"] == {"m": None} and "adaptation" not in out and out["stage"] == "patern-"


def test_nan_weights_are_refused_on_save_and_on_load(tmp_path):
    path, model = _old_model(tmp_path)
    with torch.no_grad():
        model.u_vis.net[0].weight[0, 0] = float("nan")
    with pytest.raises(WorkbenchError, match="NaN or infinite weights"):
        model.save(tmp_path / "nan")
    assert not (tmp_path / "nan").exists()
    # A file written elsewhere with NaN in it: refused on load, naming the tensor.
    from safetensors.torch import load_file, save_file

    tensors = load_file(str(path / "model.safetensors"))
    tensors["u_vis.net.0.weight"][0, 0] = float("nan")
    save_file(tensors, str(path / "model.safetensors"))
    with pytest.raises(WorkbenchError, match="u_vis.net.0.weight") as e:
        load(path)
    assert str(e.value).startswith(str(path))


def test_a_pattern_model_without_a_ranking_is_refused(tmp_path):
    path, _ = _old_model(tmp_path)
    meta = json.loads((path / "model.json").read_text())
    meta["preferences"] = []
    (path / "model.json").write_text(json.dumps(meta))
    with pytest.raises(WorkbenchError, match="preferences: needs `order") as e:
        load(path)
    assert str(e.value).startswith(str(path))


def test_equal_weights_give_equal_bytes(tmp_path):
    _, model = _old_model(tmp_path)
    for k in range(3):  # safetensors' metadata map has no fixed order: one key keeps the header fixed
        model.save(tmp_path / f"copy{k}")
    first = (tmp_path / "copy0" / "model.safetensors").read_bytes()
    assert all((tmp_path / f"copy{k}" / "model.safetensors").read_bytes() == first for k in (1, 2))


def test_a_pattern_plus_records_its_inputs_relative_to_its_folder(tmp_path):
    """Base model, novel sources (inside the clusters' SOURCE:recording names too) and held-out data: relative to
    the model folder in the file, absolute once loaded."""
    path, _ = _old_model(tmp_path)
    meta = json.loads((path / "model.json").read_text())
    novel, held = tmp_path / "data" / "novel", tmp_path / "data" / "held"
    ad = meta["adaptation"]
    ad["base_model"] = str(tmp_path / "patern-")
    ad["novel_sources"] = [{"source": str(novel), "sha256": "cd" * 32}]
    ad["clusters"][0]["sources"] = [f"{novel}:recordings/pebble.mcap"]
    ad["clusters"][0]["time_ranges"][0]["source"] = f"{novel}:recordings/pebble.mcap"
    before = {"n_samples": 10, "rank_acc_vis": 0.9}
    ad["metrics_out_of_sample"] = {"datasets": [{"path": str(held), "sha256": "ef" * 32}], "before": before}
    (path / "model.json").write_text(json.dumps(meta))
    (tmp_path / "models").mkdir()
    load(path).save(tmp_path / "models" / "plus")
    raw = json.loads((tmp_path / "models" / "plus" / "model.json").read_text())["adaptation"]
    assert raw["base_model"] == "../../patern-" and raw["novel_sources"][0]["source"] == "../../data/novel"
    assert raw["clusters"][0]["time_ranges"][0]["source"] == "../../data/novel:recordings/pebble.mcap"
    assert raw["metrics_out_of_sample"]["datasets"][0]["path"] == "../../data/held"
    back = load(tmp_path / "models" / "plus").meta.adaptation
    assert back is not None and back.base_model == str(tmp_path / "patern-")
    assert back.clusters[0].sources == [f"{novel}:recordings/pebble.mcap"]
    assert back.metrics_out_of_sample is not None and back.metrics_out_of_sample.datasets[0].path == str(held)
