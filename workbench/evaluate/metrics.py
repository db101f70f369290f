"""Trajectory metrics of a closed-loop trial against the human reference: Hausdorff distances (symmetric and
both directed), preference alignment, length."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import directed_hausdorff

from ..sim.world import World

STEP = 0.05  # resampling spacing, m: metrics must not depend on how densely a planner logged its path


def _points(path) -> np.ndarray:
    p = np.asarray(path, float).reshape(-1, 2)
    if len(p) == 0:
        raise ValueError("a path needs at least one point")
    return p


def densify(path, step: float = STEP) -> np.ndarray:
    """The polyline with points inserted so that no segment is longer than `step` (its vertices kept)."""
    p = _points(path)
    if len(p) > 1:  # repeated points carry no length and would give zero-length segments
        p = p[np.r_[True, np.any(np.diff(p, axis=0) != 0, axis=1)]]
    if len(p) == 1:
        return p.copy()
    seg = np.diff(p, axis=0)
    # The slack keeps a segment of exactly n steps from being cut into n + 1 by rounding.
    k = np.maximum(np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step - 1e-9).astype(int), 1)
    idx = np.repeat(np.arange(len(seg)), k)
    t = (np.arange(k.sum()) - np.repeat(np.cumsum(k) - k, k)) / k[idx]
    return np.vstack([p[idx] + t[:, None] * seg[idx], p[-1:]])


def path_length(path) -> float:
    p = _points(path)
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) if len(p) > 1 else 0.0


def directed_hausdorffs(a, b) -> tuple[float, float]:
    """(farthest point of `a` from `b`, farthest point of `b` from `a`), m, with both polylines resampled to
    ≤ 5 cm spacing. The first is zero for a short path lying on a long reference; the second is not."""
    da, db = densify(a), densify(b)
    return float(directed_hausdorff(da, db)[0]), float(directed_hausdorff(db, da)[0])


def hausdorff(a, b) -> float:
    """Symmetric Hausdorff distance between two polylines, m: the farthest any point of either lies from
    the other, with both resampled to ≤ 5 cm spacing."""
    # Both directions: the original paper code called directed_hausdorff twice with the same argument order,
    # so it reported only the directed distance, which is zero for a short path lying on a long reference.
    return max(directed_hausdorffs(a, b))


def label_ranks(world: World, rank: dict[str, int]) -> np.ndarray:
    """Rank per label index of `world`; terrain absent from `rank` is worse than every ranked one."""
    worst = max(len(set(rank.values())), max(rank.values(), default=-1) + 1)
    return np.array([rank.get(t, worst) for t in world.terrains], int)


def aligned_fraction(path, reference, world: World, rank: dict[str, int]) -> float:
    """Preference-aligned fraction of the distance `path` traverses, in [0, 1].

    `path` is resampled to ≤ 5 cm segments. Each segment is judged at its midpoint m: it is aligned when the
    rank of the terrain under m (0 = most preferred) is no worse (<=) than the rank of the terrain under the
    reference point nearest to m, the reference being resampled the same way and represented by its vertices
    and segment midpoints (so the reference itself scores exactly 1). The fraction is the summed length of
    aligned segments over the total length. Terrain absent from `rank` counts as the worst rank,
    len(distinct ranks) (or one past the largest rank, if ranks skip values). Terrain better than the
    reference's counts as aligned: the operator would not object to it. A path of zero length is judged at its
    single point: 1.0 if aligned, else 0.0.
    """
    p, r = densify(path), densify(reference)
    ranks = label_ranks(world, rank)
    ref_pts = np.vstack([r, (r[1:] + r[:-1]) / 2]) if len(r) > 1 else r
    if len(p) == 1:
        mid, w = p, np.ones(1)
    else:
        mid = (p[1:] + p[:-1]) / 2
        w = np.hypot(*np.diff(p, axis=0).T)
    _, nearest = cKDTree(ref_pts).query(mid)
    here = ranks[world.label_at(mid[:, 0], mid[:, 1])]
    there = ranks[world.label_at(ref_pts[nearest, 0], ref_pts[nearest, 1])]
    return float(np.sum(w * (here <= there)) / np.sum(w))


@dataclass
class TrialMetrics:
    hausdorff_m: float  # symmetric Hausdorff distance to the human reference, m: the larger directed one
    hausdorff_driven_to_ref_m: float  # farthest point of the driven path from the reference, m
    hausdorff_ref_to_driven_m: float  # farthest point of the reference from the driven path, m
    aligned_pct: float  # preference-aligned share of the distance travelled, 0-100
    reached_goal: bool  # the trial ended within tolerance of the goal
    path_length_m: float  # distance travelled, m
    duration_s: float  # trial wall time on the simulation clock, s


def trial_metrics(path, reference, world: World, rank: dict[str, int], reached_goal: bool,
                  duration_s: float, goal=None) -> TrialMetrics:
    """All metrics of one trial's driven `path` against the `reference` path in `world`.

    A trial that reached the goal is scored as ending at the goal: when `reached_goal` is true and `goal` is
    given, the goal point is appended to the driven path before every metric (Hausdorff distances, alignment
    and length). The reference ends exactly at the goal while a trial stops anywhere within the goal
    tolerance, so without this the distance could never fall below that end gap. A trial that did not reach
    the goal, or one scored without `goal`, is scored as driven.
    """
    p = _points(path)
    if reached_goal and goal is not None:
        p = np.vstack([p, np.asarray(goal, float).reshape(-1)[:2]])
    to_ref, from_ref = directed_hausdorffs(p, reference)
    return TrialMetrics(max(to_ref, from_ref), to_ref, from_ref, 100.0 * aligned_fraction(p, reference, world, rank),
                        bool(reached_goal), path_length(p), float(duration_s))
