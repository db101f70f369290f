"""Trajectory metrics: symmetric Hausdorff distance, preference alignment, length."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import directed_hausdorff

from workbench.evaluate.metrics import (TrialMetrics, aligned_fraction, densify, hausdorff, path_length,
                                        trial_metrics)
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
