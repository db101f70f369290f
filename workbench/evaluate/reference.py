"""The human reference trajectory: the cheapest path over a world's ground-truth terrain under the operator's
preference costs, found by graph search on a coarse grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from ..plan.costtogo import neighbour_pairs
from ..sim.world import World
from .metrics import densify

_TOL = 1e-9  # m; float slack on clearance checks so a path grazing the inflated disc still counts as clear


@dataclass(frozen=True)
class ReferenceConfig:
    cell_m: float = 0.1  # search grid cell, m
    # Cost per metre on terrain of rank 0, 1, 2, 3...; ranks beyond the tuple cost the last value. A
    # teleoperator keeps to preferred terrain unless the detour is ~3x longer per rank step.
    rank_cost: tuple[float, ...] = (1.0, 3.0, 10.0, 30.0)
    unranked_cost: float = 30.0  # cost per metre of terrain absent from the ranking
    robot_radius: float = 0.4  # obstacles are inflated by this and impassable, m
    connectivity: int = 16  # grid neighbours per cell: 8, or 16 (adds knight moves, for smoother headings)

    def __post_init__(self):
        if self.cell_m <= 0:
            raise ValueError(f"cell_m must be positive, not {self.cell_m:g}")
        if not self.rank_cost or min(self.rank_cost) <= 0 or self.unranked_cost <= 0:
            raise ValueError("terrain costs must be positive")
        if self.robot_radius < 0:
            raise ValueError(f"robot_radius must be non-negative, not {self.robot_radius:g}")
        if self.connectivity not in (8, 16):
            raise ValueError(f"connectivity must be 8 or 16, not {self.connectivity}")


def _label_costs(world: World, rank: dict[str, int], cfg: ReferenceConfig) -> np.ndarray:
    """Cost per metre of each label index of `world`."""
    if any(int(r) < 0 for r in rank.values()):
        raise ValueError(f"terrain ranks must be non-negative: {rank}")
    table = np.asarray(cfg.rank_cost, float)
    return np.array([table[min(int(rank[t]), len(table) - 1)] if t in rank else cfg.unranked_cost
                     for t in world.terrains])


def _clear(p: np.ndarray, q: np.ndarray, world: World, cfg: ReferenceConfig) -> np.ndarray:
    """Per segment p[i]-q[i]: whether it keeps outside every tree inflated by the robot radius."""
    ok = np.ones(len(p), bool)
    d = q - p
    dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-18)
    for ox, oy, rad in world.obstacles:  # a handful of trees; each test is vectorised over all segments
        c = np.array([ox, oy])
        t = np.clip(np.einsum("ij,ij->i", c - p, d) / dd, 0.0, 1.0)
        ok &= np.hypot(*(p + t[:, None] * d - c).T) >= rad + cfg.robot_radius - _TOL
    return ok


def reference_path(world: World, start: tuple[float, float], goal: tuple[float, float], rank: dict[str, int],
                   cfg: ReferenceConfig = ReferenceConfig()) -> np.ndarray:
    """The cheapest path from `start` to `goal`, (N, 2) world xy in m, both ends included exactly.

    `rank` maps terrain names to the operator's preference (0 = most preferred). The labels are sampled at
    the centres of a `cfg.cell_m` grid; an edge between two cells costs its length times the mean of their
    per-metre costs, and edges passing within radius + robot_radius of a tree are removed. Raises ValueError
    when start or goal lie outside the world or the goal cannot be reached.
    """
    label_cost = _label_costs(world, rank, cfg)
    xmin, ymin, xmax, ymax = world.extent()
    s, g = np.asarray(start, float)[:2], np.asarray(goal, float)[:2]
    for name, pt in (("start", s), ("goal", g)):
        if not (xmin - _TOL <= pt[0] <= xmax + _TOL and ymin - _TOL <= pt[1] <= ymax + _TOL):
            raise ValueError(f"{name} ({pt[0]:g}, {pt[1]:g}) is outside the world "
                             f"[{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m")
        if not _clear(pt[None], pt[None], world, cfg)[0]:
            raise ValueError(f"{name} ({pt[0]:g}, {pt[1]:g}) is unreachable: it lies within an obstacle "
                             f"inflated by the robot radius {cfg.robot_radius:g} m")
    if np.array_equal(s, g):
        return np.stack([s, g])

    step = cfg.cell_m
    nx, ny = int(np.floor((xmax - xmin) / step + 1e-9)) + 1, int(np.floor((ymax - ymin) / step + 1e-9)) + 1
    xs, ys = xmin + step * np.arange(nx), ymin + step * np.arange(ny)
    gx, gy = np.meshgrid(xs, ys)
    cost = label_cost[world.label_at(gx, gy)].ravel()
    node_xy = np.stack([gx.ravel(), gy.ravel()], 1)
    ids = np.arange(nx * ny).reshape(ny, nx)

    src, dst, _, _ = neighbour_pairs(ny, nx, cfg.connectivity)  # trees are checked per segment below

    # Start and goal are extra nodes joined to the grid cells around them, so they appear exactly.
    n = nx * ny
    s_id, g_id = n, n + 1
    reach = 1.5 * step
    win = np.arange(-2, 3)
    for pt, pid in ((s, s_id), (g, g_id)):
        ci, ri = int(np.rint((pt[0] - xmin) / step)), int(np.rint((pt[1] - ymin) / step))
        cc, rr = np.meshgrid(np.clip(ci + win, 0, nx - 1), np.clip(ri + win, 0, ny - 1))
        near = np.unique(ids[rr, cc].ravel())
        near = near[np.hypot(*(node_xy[near] - pt).T) <= reach]
        src = np.concatenate([src, np.full(len(near), pid)])
        dst = np.concatenate([dst, near])
    if np.hypot(*(g - s)) <= reach:
        src, dst = np.append(src, s_id), np.append(dst, g_id)
    node_xy = np.vstack([node_xy, s, g])
    end_cost = label_cost[world.label_at([s[0], g[0]], [s[1], g[1]])]
    cost = np.concatenate([cost, end_cost])

    p, q = node_xy[src], node_xy[dst]
    keep = _clear(p, q, world, cfg)
    src, dst = src[keep], dst[keep]
    weight = np.hypot(*(q[keep] - p[keep]).T) * (cost[src] + cost[dst]) / 2
    keep = weight > 0  # coincident start/goal and cell centre: csgraph would read a zero weight as no edge
    graph = coo_matrix((weight[keep], (src[keep], dst[keep])), shape=(n + 2, n + 2)).tocsr()

    dist, pred = dijkstra(graph, directed=False, indices=s_id, return_predecessors=True)
    if not np.isfinite(dist[g_id]):
        raise ValueError(f"goal ({g[0]:g}, {g[1]:g}) is unreachable from start ({s[0]:g}, {s[1]:g}): "
                         "obstacles inflated by the robot radius cut it off")
    chain = [g_id]
    while chain[-1] != s_id:
        chain.append(pred[chain[-1]])
    return node_xy[chain[::-1]].copy()


def path_cost(path, world: World, rank: dict[str, int], cfg: ReferenceConfig = ReferenceConfig()) -> float:
    """The per-metre terrain cost integrated along a polyline sampled every cell_m / 2; inf when it passes
    through an obstacle inflated by the robot radius (the reference search treats those as impassable)."""
    p = densify(path, cfg.cell_m / 2)
    if len(p) < 2:
        return 0.0
    if not _clear(p[:-1], p[1:], world, cfg).all():
        return float("inf")
    c = _label_costs(world, rank, cfg)[world.label_at(p[:, 0], p[:, 1])]
    return float(np.sum(np.hypot(*np.diff(p, axis=0).T) * (c[1:] + c[:-1]) / 2))
