"""`evaluate --cost-backend onnx`: a closed-loop trial driven by the exported graph in onnxruntime drives the path the
torch model drives."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.errors import WorkbenchError
from workbench.evaluate.closed_loop import LoopConfig, run_trial
from workbench.evaluate.run import EvaluateConfig
from workbench.evaluate.worlds import build
from workbench.export.artifact import export
from workbench.export.runtime import OnnxCosts
from workbench.models.model import load


def test_an_onnx_trial_drives_the_torch_trials_path(trained_model, tmp_path):
    """Costs agree to ~2e-7, far below the gaps between the planner's arc scores, so the same arcs are chosen at
    every step: the paths are equal, not just close (a difference here is a backend bug, or a knife-edge tie)."""
    world = build("2-D", route_fraction=0.2)  # ~26 steps over grass and pebble pavement (novel to the model)
    export(trained_model, tmp_path / "artifact")
    model = load(trained_model)
    seen = []

    class Recorder:
        def world(self, *args):
            pass

        def step(self, s):
            seen.append(s.cmap)

    torch_trial = run_trial(world.course, model, seed=1, cfg=LoopConfig())
    onnx_trial = run_trial(world.course, model, seed=1, cfg=LoopConfig(), costs=OnnxCosts(tmp_path / "artifact"),
                           recorder=Recorder())
    assert torch_trial.reached_goal and onnx_trial.reached_goal
    assert len(torch_trial.path) > 10
    assert np.array_equal(onnx_trial.path, torch_trial.path)
    assert np.array_equal(onnx_trial.commands, torch_trial.commands)
    assert all(c.phi.shape[-1] == 0 and c.valid.any() for c in seen)  # the onnx backend's maps were the ones used


def test_the_cost_backend_is_checked():
    with pytest.raises(WorkbenchError, match="cost backend"):
        EvaluateConfig(cost_backend="tensorrt").validate()
