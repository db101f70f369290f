import numpy as np
import pytest

from workbench.evaluate.metrics import densify
from workbench.evaluate.worlds import ENV_SCENARIOS, build, terrains_met


@pytest.mark.parametrize("env", list(ENV_SCENARIOS))
def test_quick_routes_meet_every_terrain_of_their_world(env):
    w = build(env, route_fraction=0.6)
    route = np.asarray(w.sim.scenario.route, float)
    met = terrains_met(w.sim.world, route, 1.0 - w.route_fraction, w.goal)
    assert met == set(w.sim.world.terrains)
    assert 0.6 <= w.route_fraction <= 1.0
    # Checked from the labels themselves: the straight line from the start to the goal, or the route from
    # there, crosses each terrain (environment 3's bush lies between the path and the goal).
    straight = densify([w.start[:2], w.goal])
    seg = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))])
    rest = densify(np.vstack([w.start[:2], route[seg > (1 - w.route_fraction) * seg[-1]]]))
    pts = np.vstack([straight, rest])
    labels = {w.sim.world.terrains[i] for i in w.sim.world.label_at(pts[:, 0], pts[:, 1])}
    assert labels == set(w.sim.world.terrains)


def test_env3_quick_start_moves_back_to_meet_the_bush():
    w = build("3-D", route_fraction=0.6)
    assert "bush" in w.sim.world.terrains and w.route_fraction > 0.6


def test_each_trial_is_scored_from_its_own_start():
    w = build("2-D", route_fraction=0.6)
    start = (w.start[0] + 0.2, w.start[1] - 0.1)
    ref = w.reference_from(start)
    assert np.allclose(ref[0], start) and np.allclose(ref[-1], w.goal)


def test_another_world_seed_is_another_world():
    a, b = build("3-D", world_seed=0), build("3-D", world_seed=1)
    assert a.world_seed == 0 and b.world_seed == 1
    assert not np.array_equal(a.sim.world.labels, b.sim.world.labels) or \
        not np.array_equal(a.sim.world.texture, b.sim.world.texture)
