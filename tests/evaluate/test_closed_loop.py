import numpy as np
import pytest

from workbench.evaluate.closed_loop import LoopConfig, run_trial
from workbench.evaluate.metrics import hausdorff, trial_metrics
from workbench.evaluate.worlds import build
from workbench.models.model import load


def _drive(world, model, seed=1):
    return run_trial(world.course, model, seed=seed, cfg=LoopConfig())


@pytest.fixture(scope="module")
def env1():
    return build("1", route_fraction=0.75)


def test_geometric_planner_drives_straight_to_the_goal(env1):
    trial = _drive(env1, None)
    assert trial.reached_goal
    assert np.hypot(*(trial.path[-1] - env1.goal)) <= LoopConfig().goal_tolerance_m
    assert hausdorff(trial.path, np.array([env1.start[:2], env1.goal])) < 1.0


def test_geometric_planner_keeps_clear_of_trees():
    world = build("3-D")
    trial = _drive(world, None)
    assert trial.reached_goal
    for ox, oy, r in world.sim.world.obstacles:
        assert np.hypot(trial.path[:, 0] - ox, trial.path[:, 1] - oy).min() > r


def test_patern_keeps_to_the_preferred_path_where_geometry_does_not(env1, trained_model):
    model = load(trained_model)
    learned, geometric = _drive(env1, model), _drive(env1, None)
    m_learned = trial_metrics(learned.path, env1.reference, env1.sim.world, env1.rank, learned.reached_goal,
                              learned.duration_s)
    m_geo = trial_metrics(geometric.path, env1.reference, env1.sim.world, env1.rank, geometric.reached_goal,
                          geometric.duration_s)
    assert learned.reached_goal
    assert m_learned.aligned_pct >= 95 > m_geo.aligned_pct
    again = _drive(env1, model)
    assert np.array_equal(again.path, learned.path)  # same seed, same drive
