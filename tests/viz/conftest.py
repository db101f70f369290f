"""Review fixtures: a short simulated walk, and a copy of the session model posing as a PATERN⁺ whose
adaptation names that walk, so decisions and side-by-side views are tested without running adapt."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from workbench.models.meta import Adaptation, CalibrationRecord, ClusterReport, TimeRange
from workbench.records import to_json


@pytest.fixture(scope="session")
def walk(make_recording) -> Path:
    return make_recording("pebble_pavement", duration=4, seed=3)


@pytest.fixture(scope="session")
def fake_plus(trained_model, walk, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plus") / "patern+"
    shutil.copytree(trained_model, out)
    meta = json.loads((out / "model.json").read_text())
    meta["stage"] = "patern+"
    def cluster(name, decision, terrain, start, end, reason):
        return ClusterReport(name=name, sources=[f"novel:{walk}"], time_ranges=[TimeRange(f"novel:{walk}", start, end)],
                             n_samples=10, novelty_mean=1.0, vis_distance_mean=3.0, nearest_known="concrete",
                             distance=0.3, threshold=1.0, distances={"concrete": 0.3}, feature_distance=0.5,
                             feature_guard=1.0, decision=decision, assigned_terrain=terrain,
                             assigned_rank=1 if terrain else None, reason=reason)

    meta["adaptation"] = to_json(Adaptation(
        base_model=str(trained_model), calibration=CalibrationRecord(0.2, {}),
        clusters=[cluster("novel-1≈concrete", "extrapolated", "concrete", 1.0, 2.5, "feels like concrete"),
                  cluster("novel-2", "no_match", None, 2.6, 3.5, "feels like nothing known")]))
    (out / "model.json").write_text(json.dumps(meta))
    return out
