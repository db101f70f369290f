"""The human reference path: preferred terrain followed, obstacles avoided, errors for impossible goals, and one
search from the goal serving every start."""

from __future__ import annotations

import time

import numpy as np
import pytest

from workbench.evaluate.metrics import aligned_fraction, densify, hausdorff
from workbench.evaluate.reference import ReferenceConfig, ReferenceField, path_cost, reference_path
from workbench.sim.simulate import SimConfig, plan
from workbench.sim.world import World

RANK = {"concrete": 0, "pebble_pavement": 0, "grass": 1, "marble_rocks": 2, "bush": 2}
START, GOAL = (0.0, 0.0), (20.0, 0.0)
LINE = np.array([START, GOAL])


@pytest.fixture(scope="module")
def worlds() -> dict[str, World]:
    return {e: plan(SimConfig(e), textured=False).world for e in ("env1", "env2", "env3")}


def _terrain_share(path, world: World) -> dict[str, float]:
    """Share of the path's length over each terrain."""
    p = densify(path, 0.02)
    mid, w = (p[1:] + p[:-1]) / 2, np.hypot(*np.diff(p, axis=0).T)
    names = np.array(world.terrains)[world.label_at(mid[:, 0], mid[:, 1])]
    return {t: float(w[names == t].sum() / w.sum()) for t in world.terrains}


def _clearance(path, world: World) -> float:
    """Smallest distance from the path to any tree's edge, m."""
    p = densify(path, 0.01)
    return min(float(np.hypot(*(p - [x, y]).T).min() - r) for x, y, r in world.obstacles)


def _toy(obstacles=()) -> World:
    """4 m x 2 m: concrete below y = 1, grass above, 1 cm cells."""
    labels = np.zeros((201, 401), np.uint8)
    labels[100:] = 1
    return World(("concrete", "grass"), labels, np.zeros((*labels.shape, 3), np.uint8), (0.0, 0.0), 0.01,
                 tuple(obstacles))


@pytest.mark.parametrize("env", ["env1", "env2", "env3"])
def test_ends_exactly_at_start_and_goal(worlds, env):
    path = reference_path(worlds[env], START, GOAL, RANK)
    assert path.ndim == 2 and path.shape[1] == 2
    assert tuple(path[0]) == START and tuple(path[-1]) == GOAL
    assert np.hypot(*np.diff(path, axis=0).T).max() < 0.25  # grid steps, no jumps


def test_env2_follows_the_pebble_pavement_band(worlds):
    world = worlds["env2"]
    path = reference_path(world, START, GOAL, RANK)
    assert _terrain_share(path, world)["pebble_pavement"] >= 0.9
    assert path[:, 1].max() > 2.0  # up to the band (inner edge y = 2.4) rather than across the grass
    assert path_cost(path, world, RANK) < path_cost(LINE, world, RANK)
    assert aligned_fraction(path, path, world, RANK) == 1.0


def test_env1_keeps_to_concrete_around_the_rocks(worlds):
    world = worlds["env1"]
    path = reference_path(world, START, GOAL, RANK)
    share = _terrain_share(path, world)
    assert share["concrete"] >= 0.9 and share["marble_rocks"] == 0.0


def test_equal_preferences_give_the_straight_line(worlds):
    world = worlds["env2"]
    path = reference_path(world, START, GOAL, dict.fromkeys(world.terrains, 0))
    assert hausdorff(path, LINE) < 0.3


def test_env3_keeps_clear_of_trees(worlds):
    world, cfg = worlds["env3"], ReferenceConfig()
    assert _clearance(reference_path(world, START, GOAL, RANK), world) >= cfg.robot_radius - 1e-6
    # Straight through the tree at (11, 5): the path must go round it with the robot's radius to spare.
    start, goal = (11.0, 3.0), (11.0, 7.0)
    around = reference_path(world, start, goal, RANK)
    assert _clearance(around, world) >= cfg.robot_radius - 1e-6
    assert path_cost(np.array([start, goal]), world, RANK) == float("inf")
    assert np.isfinite(path_cost(around, world, RANK))


def test_impossible_goals_raise(worlds):
    world = worlds["env3"]
    with pytest.raises(ValueError, match="unreachable"):
        reference_path(world, START, (11.0, 5.0), RANK)  # inside a tree
    with pytest.raises(ValueError, match="outside the world"):
        reference_path(world, START, (100.0, 0.0), RANK)
    with pytest.raises(ValueError, match="outside the world"):
        reference_path(world, (0.0, -50.0), GOAL, RANK)
    # A free goal walled in by a ring of trees.
    angles = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    ring = [(2.0 + 0.6 * np.cos(a), 1.0 + 0.6 * np.sin(a), 0.2) for a in angles]
    with pytest.raises(ValueError, match="unreachable from start"):
        reference_path(_toy(ring), (0.2, 0.2), (2.0, 1.0), {"concrete": 0, "grass": 0},
                       ReferenceConfig(robot_radius=0.1))


def test_reference_beats_other_paths_on_cost():
    world, rank = _toy(), {"concrete": 0, "grass": 1}
    start, goal = (0.2, 1.5), (3.8, 1.5)  # both on grass; concrete is a 0.5 m dip away
    path = reference_path(world, start, goal, rank)
    assert path[:, 1].min() < 1.0  # worth the detour: 3.6 m of grass costs 10.8, the dip ~ 5.6
    detour = np.array([start, (0.7, 0.95), (3.3, 0.95), goal])
    assert path_cost(path, world, rank) <= path_cost(detour, world, rank) + 1e-6
    assert path_cost(path, world, rank) < path_cost(np.array([start, goal]), world, rank)


def test_path_cost_per_rank():
    world = _toy()
    line = np.array([(0.5, 0.5), (1.5, 0.5)])  # 1 m of concrete
    assert path_cost(line, world, {"concrete": 0}) == pytest.approx(1.0)
    assert path_cost(line, world, {"concrete": 1}) == pytest.approx(3.0)
    assert path_cost(line, world, {"concrete": 7}) == pytest.approx(30.0)  # beyond the table: the last cost
    assert path_cost(line, world, {"grass": 0}) == pytest.approx(ReferenceConfig().unranked_cost)
    assert path_cost(line[:1], world, {"concrete": 0}) == 0.0


def test_start_equal_to_goal():
    path = reference_path(_toy(), (1.0, 1.0), (1.0, 1.0), {"concrete": 0})
    assert path.tolist() == [[1.0, 1.0], [1.0, 1.0]]


def test_eight_connectivity_and_config_checks(worlds):
    world = worlds["env2"]
    path = reference_path(world, START, GOAL, RANK, ReferenceConfig(connectivity=8))
    assert _terrain_share(path, world)["pebble_pavement"] >= 0.9
    with pytest.raises(ValueError, match="connectivity"):
        ReferenceConfig(connectivity=4)
    with pytest.raises(ValueError, match="positive"):
        ReferenceConfig(rank_cost=(1.0, 0.0))


def _jittered(n: int, seed: int = 0) -> list[tuple[float, float]]:
    """Trial starts: the world's start jittered by 0.15 m s.d., as the closed-loop trials are."""
    return [tuple(p) for p in np.add(START, np.random.default_rng(seed).normal(0.0, 0.15, (n, 2)))]


def test_field_serves_every_start(worlds):
    world = worlds["env2"]
    field = ReferenceField(world, GOAL, RANK)
    # A cell centre (START), jittered starts, one joined straight to the goal, and the goal itself.
    near_goal = (GOAL[0] - 0.1, GOAL[1] + 0.05)
    for start in [START, *_jittered(5), (7.3, 2.9), near_goal, GOAL]:
        path, fresh = field.path_from(start), reference_path(world, start, GOAL, RANK)
        assert tuple(path[0]) == tuple(start) and tuple(path[-1]) == GOAL
        assert path_cost(path, world, RANK) == pytest.approx(path_cost(fresh, world, RANK), rel=1e-9, abs=1e-12)
        assert np.isfinite(field.cost_from(start))
    assert field.path_from(near_goal).tolist() == [list(near_goal), list(GOAL)]
    assert field.cost_from(GOAL) == 0.0


def test_field_costs_are_symmetric(worlds):
    # Starts are joined to the grid outside the search, goals inside it, by the same rule: swapping the two
    # must give the same cost, which checks the one against the other.
    world = worlds["env3"]
    ends = [START, (11.0, 3.0), (11.0, 7.0), *_jittered(2, seed=1)]
    fields = {e: ReferenceField(world, e, RANK) for e in ends}
    for a in ends:
        for b in ends:
            assert fields[a].cost_from(b) == pytest.approx(fields[b].cost_from(a), rel=1e-9)


def test_field_errors():
    angles = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    world = _toy([(2.0 + 0.6 * np.cos(a), 1.0 + 0.6 * np.sin(a), 0.2) for a in angles])  # a ring of trees
    rank, cfg = {"concrete": 0, "grass": 0}, ReferenceConfig(robot_radius=0.1)
    with pytest.raises(ValueError, match="unreachable"):
        ReferenceField(world, (2.6, 1.0), rank, cfg)  # the goal inside a tree
    field = ReferenceField(world, (2.0, 1.0), rank, cfg)  # walled in by the ring
    assert field.cost_from((0.2, 0.2)) == float("inf")
    with pytest.raises(ValueError, match="unreachable from start"):
        field.path_from((0.2, 0.2))
    with pytest.raises(ValueError, match="outside the world"):
        field.path_from((0.2, -5.0))
    assert field.path_from((2.1, 1.1)).shape[1] == 2  # inside the ring it is reachable


def test_path_from_is_fast(worlds):
    field = ReferenceField(worlds["env3"], GOAL, RANK)
    best = float("inf")
    for start in _jittered(5):  # the fastest of five, so a busy machine does not fail it
        t0 = time.perf_counter()
        field.path_from(start)
        best = min(best, time.perf_counter() - t0)
    assert best <= 0.05
