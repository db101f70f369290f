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


def _check_end(name: str, pt: np.ndarray, world: World, cfg: ReferenceConfig) -> None:
    """Raise ValueError when a path end lies outside the world or inside an inflated tree."""
    xmin, ymin, xmax, ymax = world.extent()
    if not (xmin - _TOL <= pt[0] <= xmax + _TOL and ymin - _TOL <= pt[1] <= ymax + _TOL):
        raise ValueError(f"{name} ({pt[0]:g}, {pt[1]:g}) is outside the world "
                         f"[{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] m")
    if not _clear(pt[None], pt[None], world, cfg)[0]:
        raise ValueError(f"{name} ({pt[0]:g}, {pt[1]:g}) is unreachable: it lies within an obstacle "
                         f"inflated by the robot radius {cfg.robot_radius:g} m")


class ReferenceField:
    """Cheapest paths to one goal from every start: one Dijkstra from `goal` over the reference grid.

    `rank` maps terrain names to the operator's preference (0 = most preferred). The labels are sampled at
    the centres of a `cfg.cell_m` grid; an edge between two cells costs its length times the mean of their
    per-metre costs, and edges passing within radius + robot_radius of a tree are removed. The goal, and each
    start asked for, are joined to the grid cells within 1.5 cells of them (and to each other when that
    close), so both ends appear exactly. Raises ValueError when the goal lies outside the world or in a tree.
    """

    def __init__(self, world: World, goal: tuple[float, float], rank: dict[str, int],
                 cfg: ReferenceConfig = ReferenceConfig()):
        self.world, self.cfg = world, cfg
        self.label_cost = _label_costs(world, rank, cfg)
        self.goal = np.asarray(goal, float)[:2]
        _check_end("goal", self.goal, world, cfg)
        xmin, ymin, xmax, ymax = world.extent()
        step = cfg.cell_m
        nx, ny = int(np.floor((xmax - xmin) / step + 1e-9)) + 1, int(np.floor((ymax - ymin) / step + 1e-9)) + 1
        self._origin, self._shape = (xmin, ymin), (ny, nx)
        gx, gy = np.meshgrid(xmin + step * np.arange(nx), ymin + step * np.arange(ny))
        self._node_xy = np.vstack([np.stack([gx.ravel(), gy.ravel()], 1), self.goal])  # the goal is node n
        self._cost = np.concatenate([self.label_cost[world.label_at(gx, gy)].ravel(),
                                     self.label_cost[world.label_at(*self.goal[:, None])]])
        n = nx * ny
        src, dst, _, _ = neighbour_pairs(ny, nx, cfg.connectivity)  # trees are checked per segment below
        keep = _clear(self._node_xy[src], self._node_xy[dst], world, cfg)
        src, dst = src[keep], dst[keep]
        weight = np.hypot(*(self._node_xy[dst] - self._node_xy[src]).T) * (self._cost[src] + self._cost[dst]) / 2
        near, w = self._joins(self.goal, self._cost[n])
        keep = np.isfinite(w)
        src, dst = np.concatenate([src, np.full(keep.sum(), n)]), np.concatenate([dst, near[keep]])
        weight = np.concatenate([weight, w[keep]])
        graph = coo_matrix((weight, (src, dst)), shape=(n + 1, n + 1)).tocsr()
        # Undirected, so the distance from the goal is the cost to it; pred[i] is i's next node towards it.
        self.dist, self.pred = dijkstra(graph, directed=False, indices=n, return_predecessors=True)
        self._goal_id = n

    def _joins(self, pt: np.ndarray, pt_cost: float) -> tuple[np.ndarray, np.ndarray]:
        """Grid cells within 1.5 cells of `pt` and the clear, non-zero edge weights to them (inf if blocked)."""
        step, (xmin, ymin), (ny, nx) = self.cfg.cell_m, self._origin, self._shape
        win = np.arange(-2, 3)
        ci, ri = int(np.rint((pt[0] - xmin) / step)), int(np.rint((pt[1] - ymin) / step))
        cc, rr = np.meshgrid(np.clip(ci + win, 0, nx - 1), np.clip(ri + win, 0, ny - 1))
        near = np.unique((rr * nx + cc).ravel())
        near = near[np.hypot(*(self._node_xy[near] - pt).T) <= 1.5 * step]
        q = self._node_xy[near]
        w = np.hypot(*(q - pt).T) * (pt_cost + self._cost[near]) / 2
        # The same rules as the grid's edges: through a tree is no edge, and neither is a zero-length one.
        w[~_clear(np.broadcast_to(pt, q.shape), q, self.world, self.cfg) | (w <= 0)] = np.inf
        return near, w

    def _first_step(self, start) -> tuple[np.ndarray, float, int]:
        """The start as xy, its cost to the goal and the node its cheapest path enters first."""
        s = np.asarray(start, float)[:2]
        _check_end("start", s, self.world, self.cfg)
        if np.array_equal(s, self.goal):
            return s, 0.0, self._goal_id
        s_cost = self.label_cost[self.world.label_at(s[0], s[1])]
        near, w = self._joins(s, s_cost)
        total = w + self.dist[near]
        gap = np.hypot(*(self.goal - s))
        # The direct edge the joins allow when start and goal are that close, trees permitting.
        if gap <= 1.5 * self.cfg.cell_m and _clear(s[None], self.goal[None], self.world, self.cfg)[0]:
            near = np.append(near, self._goal_id)
            total = np.append(total, gap * (s_cost + self._cost[self._goal_id]) / 2)
        if len(total) == 0:
            return s, float("inf"), -1
        i = int(np.argmin(total))
        return s, float(total[i]), int(near[i])

    def cost_from(self, start) -> float:
        """The reference search's cost of the cheapest path from `start` to the goal; inf if cut off."""
        return self._first_step(start)[1]

    def path_from(self, start) -> np.ndarray:
        """The cheapest path from `start` to the goal, (N, 2) world xy in m, both ends included exactly.
        Raises ValueError when the start lies outside the world or in a tree, or cannot reach the goal."""
        s, cost, node = self._first_step(start)
        if not np.isfinite(cost):
            raise ValueError(f"goal ({self.goal[0]:g}, {self.goal[1]:g}) is unreachable from start "
                             f"({s[0]:g}, {s[1]:g}): obstacles inflated by the robot radius cut it off")
        chain = [node]
        while chain[-1] != self._goal_id:
            chain.append(self.pred[chain[-1]])
        return np.vstack([s, self._node_xy[chain]])


def reference_path(world: World, start: tuple[float, float], goal: tuple[float, float], rank: dict[str, int],
                   cfg: ReferenceConfig = ReferenceConfig()) -> np.ndarray:
    """The cheapest path from `start` to `goal`, (N, 2) world xy in m, both ends included exactly; see
    ReferenceField, which serves many starts to one goal. Raises ValueError when start or goal lie outside the
    world or the goal cannot be reached."""
    _check_end("start", np.asarray(start, float)[:2], world, cfg)  # the start's error first, as ever
    return ReferenceField(world, goal, rank, cfg).path_from(start)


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
