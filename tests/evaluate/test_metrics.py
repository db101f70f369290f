"""Trajectory metrics: symmetric and directed Hausdorff distances, preference alignment, length, and scoring a
trial that reached the goal as ending at it."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import directed_hausdorff

from workbench.evaluate.metrics import (
    TrialMetrics,
    aligned_fraction,
    densify,
    directed_hausdorffs,
    hausdorff,
    path_length,
    trial_metrics,
)
from workbench.sim.world import Region, World, build_world

RANK = {"concrete": 0, "grass": 1}


@pytest.fixture(scope="module")
def world() -> World:
    """x in [0, 4], y in [0, 2]: concrete below y = 1, grass above, a mud patch over x > 3 and y < 0.5."""
    regions = (Region("grass", "band", ((-1.0, 1.5), (5.0, 1.5)), 1.0),
               Region("mud", "band", ((3.25, 0.0), (5.0, 0.0)), 1.0))
    return build_world("concrete", regions, (0.0, 0.0, 4.0, 2.0), 0.01, np.random.default_rng(0), textured=False)


def test_toy_world_layout(world):
    assert world.terrain_at(1.0, 0.5) == "concrete" and world.terrain_at(1.0, 1.5) == "grass"
    assert world.terrain_at(3.5, 0.2) == "mud"


def test_densify_keeps_vertices_and_bounds_spacing():
    path = np.array([(0.0, 0.0), (1.0, 0.0), (1.0, 0.0), (1.0, 0.33)])
    d = densify(path)
    assert np.hypot(*np.diff(d, axis=0).T).max() <= 0.05 + 1e-12
    for v in path:
        assert np.any(np.all(np.isclose(d, v), axis=1))
    assert path_length(d) == pytest.approx(path_length(path)) == pytest.approx(1.33)
    assert densify([(2.0, 3.0)]).shape == (1, 2)


def test_hausdorff_is_symmetric():
    short, long = np.array([(0.0, 0.0), (1.0, 0.0)]), np.array([(0.0, 0.0), (10.0, 0.0)])
    # The paper code's directed distance: zero, since the short path lies on the long one.
    assert directed_hausdorff(densify(short), densify(long))[0] == pytest.approx(0.0)
    assert hausdorff(short, long) == pytest.approx(9.0)
    assert hausdorff(long, short) == pytest.approx(9.0)


def test_hausdorff_of_identical_paths_is_zero():
    path = np.array([(0.0, 0.0), (3.0, 1.0), (5.0, -2.0)])
    assert hausdorff(path, path) == 0.0


def test_hausdorff_does_not_depend_on_sampling():
    corners = np.array([(0.0, 0.0), (2.0, 0.0), (2.0, 2.0)])
    t = np.linspace(0, 1, 137)
    dense = np.vstack([np.stack([2 * t, 0 * t], 1), np.stack([2 + 0 * t, 2 * t], 1)])
    other = np.array([(0.0, 0.5), (1.5, 0.5), (1.5, 2.5)])
    assert hausdorff(dense, corners) < 0.03
    assert hausdorff(dense, other) == pytest.approx(hausdorff(corners, other), abs=0.03)
    assert hausdorff(corners, other) == pytest.approx(np.sqrt(0.5), abs=0.03)  # corner (2, 0) to (1.5, 0.5)


def test_reference_is_fully_aligned(world):
    ref = np.array([(0.2, 0.9), (1.5, 1.1), (2.5, 0.95), (3.8, 1.05)])  # weaving across the boundary
    assert aligned_fraction(ref, ref, world, RANK) == 1.0
    assert aligned_fraction(densify(ref, 0.013), ref, world, RANK) > 0.95


def test_half_on_worse_terrain_is_half_aligned(world):
    ref = np.array([(0.0, 0.5), (3.0, 0.5)])  # concrete
    path = np.array([(0.0, 0.5), (1.0, 0.5), (1.0, 1.5), (2.0, 1.5)])  # 1.5 m concrete, 1.5 m grass
    assert aligned_fraction(path, ref, world, RANK) == pytest.approx(0.5, abs=0.02)


def test_better_than_reference_counts_as_aligned(world):
    ref = np.array([(0.0, 1.5), (3.0, 1.5)])  # grass
    assert aligned_fraction(np.array([(0.0, 0.5), (3.0, 0.5)]), ref, world, RANK) == 1.0


def test_unranked_terrain_is_worst(world):
    ref = np.array([(3.0, 1.5), (4.0, 1.5)])  # grass, the worst ranked terrain
    on_mud = np.array([(3.4, 0.2), (3.9, 0.2)])
    assert aligned_fraction(on_mud, ref, world, RANK) == 0.0
    assert aligned_fraction(on_mud, ref, world, {**RANK, "mud": 1}) == 1.0


def test_zero_length_path_is_judged_at_its_point(world):
    ref = np.array([(0.0, 0.5), (3.0, 0.5)])
    assert aligned_fraction(np.array([(1.0, 0.5)]), ref, world, RANK) == 1.0
    assert aligned_fraction(np.array([(1.0, 1.5), (1.0, 1.5)]), ref, world, RANK) == 0.0


def test_trial_metrics(world):
    ref = np.array([(0.0, 0.5), (3.0, 0.5)])
    path = np.array([(0.0, 0.5), (1.0, 0.5), (1.0, 1.5), (2.0, 1.5)])
    m = trial_metrics(path, ref, world, RANK, reached_goal=False, duration_s=12.5)
    assert isinstance(m, TrialMetrics)
    assert m.hausdorff_m == pytest.approx(hausdorff(path, ref))
    assert m.aligned_pct == pytest.approx(50.0, abs=2.0)
    assert m.path_length_m == pytest.approx(3.0) and m.duration_s == 12.5 and m.reached_goal is False
    assert m.hausdorff_m == max(m.hausdorff_driven_to_ref_m, m.hausdorff_ref_to_driven_m)
    # Not reached: the goal is not appended, so the metrics are the driven path's own.
    late = trial_metrics(path, ref, world, RANK, reached_goal=False, duration_s=12.5, goal=(3.0, 0.5))
    assert (late.hausdorff_m, late.path_length_m) == (m.hausdorff_m, m.path_length_m)


# An L-shaped reference over both terrains, ending at the goal; the trial's goal tolerance is 0.6 m.
REF = np.array([(0.2, 0.8), (2.5, 0.8), (2.5, 1.8)])
GOAL = tuple(REF[-1])


def test_reached_goal_is_scored_as_ending_at_it(world):
    short = np.array([REF[0], REF[1], (2.5, 1.25)])  # the reference exactly, stopped 0.55 m short of the goal
    assert np.hypot(*(short[-1] - GOAL)) == pytest.approx(0.55)
    m = trial_metrics(short, REF, world, RANK, reached_goal=True, duration_s=10.0, goal=GOAL)
    assert m.hausdorff_m < 0.06 and m.hausdorff_ref_to_driven_m < 0.06 and m.hausdorff_driven_to_ref_m < 0.06
    assert m.aligned_pct == 100.0
    assert m.path_length_m == pytest.approx(path_length(REF))
    # Scored as driven, the end gap floors the distance from the reference: the floor the rule removes.
    floor = trial_metrics(short, REF, world, RANK, reached_goal=True, duration_s=10.0)
    assert floor.hausdorff_m == pytest.approx(0.55, abs=0.03)
    assert floor.hausdorff_ref_to_driven_m == pytest.approx(0.55, abs=0.03) and floor.hausdorff_driven_to_ref_m < 1e-9
    assert floor.path_length_m == pytest.approx(path_length(REF) - 0.55)


def test_sideways_offset_is_seen_in_both_directions(world):
    ref = np.array([(0.5, 0.5), (3.5, 0.5)])
    to_ref, from_ref = directed_hausdorffs(ref + (0.0, 0.3), ref)
    assert to_ref == pytest.approx(0.3, abs=1e-9) and from_ref == pytest.approx(0.3, abs=1e-9)
    m = trial_metrics(ref + (0.0, 0.3), ref, world, RANK, reached_goal=False, duration_s=1.0)
    assert m.hausdorff_driven_to_ref_m == pytest.approx(0.3, abs=1e-9)
    assert m.hausdorff_ref_to_driven_m == pytest.approx(0.3, abs=1e-9) and m.hausdorff_m == pytest.approx(0.3)


def test_short_path_on_a_long_reference(world):
    ref = np.array([(0.0, 0.5), (3.5, 0.5)])
    m = trial_metrics(np.array([(0.0, 0.5), (1.0, 0.5)]), ref, world, RANK, reached_goal=False, duration_s=1.0)
    assert m.hausdorff_driven_to_ref_m < 1e-9  # it lies on the reference...
    assert m.hausdorff_ref_to_driven_m == pytest.approx(2.5)  # ...which goes on without it
    assert m.hausdorff_m == pytest.approx(2.5)


def test_symmetric_is_the_larger_directed_distance(world):
    rng = np.random.default_rng(3)
    for _ in range(20):
        a, b = rng.uniform(0, 2, (rng.integers(1, 6), 2)), rng.uniform(0, 2, (rng.integers(1, 6), 2))
        to_b, to_a = directed_hausdorffs(a, b)
        assert hausdorff(a, b) == hausdorff(b, a) == max(to_b, to_a)
        assert directed_hausdorffs(b, a) == (to_a, to_b)
        m = trial_metrics(a, b, world, RANK, reached_goal=True, duration_s=1.0, goal=b[-1])
        assert m.hausdorff_m == max(m.hausdorff_driven_to_ref_m, m.hausdorff_ref_to_driven_m)
