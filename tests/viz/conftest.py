"""Review fixtures: a short simulated walk, and a copy of the session model posing as a PATERN⁺ whose
adaptation names that walk, so decisions and side-by-side views are tested without running adapt."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def walk(make_recording) -> Path:
    return make_recording("pebble_pavement", duration=4, seed=3)


@pytest.fixture(scope="session")
def fake_plus(trained_model, walk, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("plus") / "patern+"
    shutil.copytree(trained_model, out)
    meta = json.loads((out / "model.json").read_text())
    meta["stage"] = "patern+"
    meta["adaptation"] = {
        "base_model": str(trained_model), "calibration": {"tau_u": 0.2, "vis_radius": {}},
        "clusters": [
            {"name": "novel-1≈concrete", "decision": "extrapolated", "reason": "feels like concrete",
             "assigned_terrain": "concrete", "time_ranges": [{"source": f"novel:{walk}", "start_s": 1.0, "end_s": 2.5}]},
            {"name": "novel-2", "decision": "no_match", "reason": "feels like nothing known", "assigned_terrain": None,
             "time_ranges": [{"source": f"novel:{walk}", "start_s": 2.6, "end_s": 3.5}]}]}
    (out / "model.json").write_text(json.dumps(meta))
    return out
