"""The evaluator's TrialRecorder, driven by hand-made worlds, plans and cost maps: entity paths, timelines,
step counts, the arcs' BEV geometry, and an atomic file."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.evaluate.closed_loop import Step
from workbench.plan.bev import BevConfig, BevProjector, bev_pixel
from workbench.plan.costmap import CostMap
from workbench.plan.dwa import PlannerConfig, plan
from workbench.sim.world import World
from workbench.viz.rrd import read_summary
from workbench.viz.trials import TrialRecorder


def _world() -> World:
    labels = np.zeros((200, 300), np.uint8)
    labels[:, 150:] = 1
    return World(("concrete", "grass"), labels, np.zeros((200, 300, 3), np.uint8), (0.0, -1.0), 0.01,
                 ((2.0, 0.5, 0.2),))


def _cmap() -> CostMap:
    cost = np.full((22, 45), 0.3, np.float32)
    fields = {"cost": cost, "utility": -np.log(cost), "phi": np.zeros((22, 45, 8), np.float32),
              "valid": np.ones((22, 45), bool), "coverage": np.ones((22, 45), np.float32),
              "forward": np.linspace(4.7, 0.3, 22), "left": np.linspace(4.7, -4.7, 45), "stride_m": 32 / 150}
    known = set(CostMap.__dataclass_fields__)  # the planning package may grow fields; fill the ones it has
    return CostMap(**{k: v for k, v in fields.items() if k in known})


def test_trials_are_logged_per_env_method_and_trial(tmp_path):
    out = tmp_path / "eval.rrd"
    rec = TrialRecorder(out)
    rec.world("env1", _world(), np.array([[0.0, 0.0], [3.0, 0.0]]))
    pose = (0.5, 0.0, 0.1)
    for method, frames in (("patern-", True), ("geometric", False)):
        for k in range(3):
            p = plan(pose, (0.5, 0.0), 0.4, lambda xy: np.hypot(xy[:, 0] - 3.0, xy[:, 1]), None,
                         PlannerConfig(n_v=4, n_w=5))
            rec.step(Step(method, "env1", 0, k, 0.4 * k, np.zeros((48, 64, 3), np.uint8) if frames else None,
                          np.full((749, 1476, 3), 90, np.uint8) if frames else None, _cmap() if frames else None, p,
                          pose, np.array([[0.0, 0.0], [0.5, 0.0]])))
    assert not out.exists()  # nothing on disk until it is complete
    rec.close()
    rrd = read_summary(out)
    e = rrd.entities
    assert {"Image"} <= e["/eval/env1/world/terrain"].archetypes and e["/eval/env1/world/terrain"].static
    assert "LineStrips2D" in e["/eval/env1/world/reference"].archetypes
    for path in ("camera", "bev/image", "bev/cost"):
        ent = e[f"/eval/env1/patern-/trial_0/{path}"]
        assert ent.archetypes == {"EncodedImage"} and ent.sequence["step"] == [0, 1, 2]
        assert ent.timelines == {"step", "sim_time"}  # rerun's wall-clock log_time is off
        assert ent.times["sim_time"] == [0, 400_000_000, 800_000_000]  # step k at 0.4 k s of its trial
    for path in ("world/path", "world/chosen", "world/candidates"):
        assert e[f"/eval/env1/geometric/trial_0/{path}"].rows == 3
    assert not any(p.startswith("/eval/env1/geometric/trial_0/bev") for p in e)  # no camera for the geometric planner
    assert rrd.blueprints == 1


def test_bev_pixel_is_the_projectors_mapping():
    from workbench.geometry import PinholeCamera, planar_pose
    from workbench.sim.camera import CameraRig

    rig = CameraRig()
    proj = BevProjector(rig.camera(), planar_pose(0, 0, 0, 0.5) @ rig.t_body_optical(0.5))
    fwd, left = np.array([0.5, 2.0, 4.0]), np.array([-1.0, 0.0, 2.5])
    np.testing.assert_allclose(np.stack(bev_pixel(BevConfig(), fwd, left)), np.stack(proj.pixel(fwd, left)))
    assert PinholeCamera  # imported for the projector's type


def test_an_aborted_recorder_leaves_nothing(tmp_path):
    out = tmp_path / "eval.rrd"
    with pytest.raises(RuntimeError):
        with TrialRecorder(out) as rec:
            rec.world("env1", _world(), np.zeros((2, 2)))
            raise RuntimeError("trial failed")
    assert not out.exists() and not list(tmp_path.iterdir())
