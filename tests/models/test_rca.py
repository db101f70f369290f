"""The RCA baseline on the sample logs: costs that follow the felt vibration, exact reloads, reproducible weights."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from scipy.stats import spearmanr

from workbench.cli import main
from workbench.datasets import load as load_dataset
from workbench.models import PaternModel, load
from workbench.models.rca import RcaConfig, ride_comfort_cost, train_rca_from_datasets

TERRAINS = ["concrete", "grass", "marble_rocks"]
RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"


@pytest.fixture(scope="module")
def rca(known_datasets) -> PaternModel:
    return train_rca_from_datasets([str(p) for p in known_datasets], RcaConfig(seed=0))


@pytest.fixture(scope="module")
def known(known_datasets):
    return load_dataset([str(p) for p in known_datasets])


def _per_terrain(values: np.ndarray, labels: np.ndarray) -> list[float]:
    return [float(values[labels == t].mean()) for t in TERRAINS]


def test_costs_follow_the_felt_vibration(rca, known):
    cost = rca.cost(np.asarray(known.patches[:, 0]))
    felt, _ = ride_comfort_cost(known.features, known.feature_names, RcaConfig(), rca.meta.rca["scale"])
    pred, true = _per_terrain(cost, known.labels), _per_terrain(felt, known.labels)
    assert spearmanr(pred, true).statistic == pytest.approx(1.0), (pred, true)
    assert max(pred) == pred[TERRAINS.index("marble_rocks")], pred
    assert ((cost > 0) & (cost <= 1)).all()
    m = rca.meta.metrics
    assert isinstance(m["u_mse_val"], float) and m["cost_spearman_val"] > 0
    assert {f"cost_pred.{t}" for t in TERRAINS} <= set(m)
    assert rca.meta.preferences == [TERRAINS] and set(rca.meta.clusters["vis"]) == set(TERRAINS)


def test_save_and_reload(rca, known, tmp_path):
    path = rca.save(tmp_path / "rca")
    again = load(path)
    assert again.meta.method == "rca" and again.feature_names == known.feature_names
    patches = np.asarray(known.patches[:, 0])
    assert np.array_equal(again.cost(patches), rca.cost(patches))
    assert np.array_equal(again.embed_features(known.features), rca.embed_features(known.features))


def test_same_seed_same_weights(known_datasets):
    paths = [str(p) for p in known_datasets]
    a, b, c = (train_rca_from_datasets(paths, RcaConfig(seed=s, epochs=4)) for s in (3, 3, 4))
    for name in a.modules():
        sa, sb, sc = (m.modules()[name].state_dict() for m in (a, b, c))
        assert all(torch.equal(sa[k], sb[k]) for k in sa), name
        assert not all(torch.equal(sa[k], sc[k]) for k in sa), name


def test_unlabeled_data_needs_no_labels(known_datasets, tmp_path):
    unlabeled = tmp_path / "concrete-unlabeled"
    assert main(["ingest", str(RECORDINGS / "concrete_day.mcap"), "--out", str(unlabeled), "--quiet"]) == 0
    model = train_rca_from_datasets([str(unlabeled), str(known_datasets[2])], RcaConfig(epochs=3))
    assert model.meta.n_unlabeled and model.meta.preferences == [["marble_rocks"]]
    assert set(model.meta.clusters["vis"]) == {"marble_rocks"}
    assert "cost_pred.marble_rocks" in model.meta.metrics and "cost_pred." not in model.meta.metrics


def test_missing_inertial_channels_are_named(known):
    names = [n for n in known.feature_names if not n.startswith("inertial.ang_vel")]
    keep = [known.feature_names.index(n) for n in names]
    with pytest.raises(ValueError, match=r"inertial\.ang_vel_x\.std, inertial\.ang_vel_y\.std"):
        ride_comfort_cost(known.features[:, keep], names, RcaConfig())
