"""Cost-to-go over a grid: Dijkstra from the goal across per-metre costs, the global half of the planner (DWA
arcs are scored by their own cost plus the cost-to-go from where they end) and the search under the reference."""

from __future__ import annotations

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, dijkstra

UNREACHABLE = 1e6  # cost-to-go of cells cut off from the goal: finite, so that interpolation stays defined


def neighbour_pairs(ny: int, nx: int, connectivity: int = 16) -> tuple[np.ndarray, ...]:
    """Undirected edges between the cells of an ny x nx grid (row-major ids): (src, dst, length in cells, via),
    via (E, 2) the cells an edge sweeps past, so that no edge slips between or over blocked cells (a knight
    move would jump a one-cell wall). 16-connectivity adds knight moves, for headings between the compass
    directions."""
    if connectivity not in (8, 16):
        raise ValueError(f"connectivity must be 8 or 16, not {connectivity}")
    # (dy, dx) and the two cells each move sweeps past; half the moves: the rest are the same edges reversed.
    moves = {(0, 1): ((0, 0), (0, 1)), (1, 0): ((0, 0), (1, 0)), (1, 1): ((0, 1), (1, 0)),
             (1, -1): ((0, -1), (1, 0))}
    if connectivity == 16:
        moves.update({(1, 2): ((0, 1), (1, 1)), (2, 1): ((1, 0), (1, 1)), (1, -2): ((0, -1), (1, -1)),
                      (2, -1): ((1, 0), (1, -1))})
    rows, cols = np.mgrid[0:ny, 0:nx]
    src, dst, length, via = [], [], [], []
    for (dy, dx), sweep in moves.items():
        ok = (rows + dy < ny) & (cols + dx >= 0) & (cols + dx < nx)
        r, c = rows[ok], cols[ok]
        src.append(r * nx + c)
        dst.append((r + dy) * nx + c + dx)
        length.append(np.full(r.size, np.hypot(dy, dx)))
        via.append(np.stack([(r + vy) * nx + c + vx for vy, vx in sweep], 1))
    return np.concatenate(src), np.concatenate(dst), np.concatenate(length), np.concatenate(via)


class CostToGo:
    """Cost-to-go fields on a fixed grid (origin = world xy of cell (0, 0)'s centre, `step` m per cell)."""

    def __init__(self, shape: tuple[int, int], origin: tuple[float, float], step: float, connectivity: int = 16):
        self.shape, self.origin, self.step = shape, origin, step
        self.src, self.dst, length, self.via = neighbour_pairs(*shape, connectivity)
        self.length = length * step
        self.field = np.zeros(shape)
        self._blocked: np.ndarray | None = None  # the last blocked mask and the graph it leaves: obstacles
        self._graph: tuple[np.ndarray, ...] = ()  # rarely change between solves, the costs every step
        self._component = np.zeros(0, np.int32)  # each cell's connected component in that graph
        self._limit: float | None = None  # the search's limit for the next solve with `near` (None: unlimited)
        self.full_solves = 0  # solves that searched the whole grid (with `near`: its limit fell short)

    def _layout(self, blocked: np.ndarray) -> tuple[np.ndarray, ...]:
        """The open edges (src, dst, length) and their CSR layout in both directions (indptr, indices, and which
        edge each entry is): the graph's structure, so that a solve only fills in the weights."""
        b = blocked.ravel()
        ok = ~(b[self.src] | b[self.dst] | b[self.via].any(axis=1))
        src, dst = self.src[ok], self.dst[ok]
        rows, cols = np.concatenate([src, dst]), np.concatenate([dst, src])
        order = np.lexsort((cols, rows))
        indptr = np.concatenate([[0], np.cumsum(np.bincount(rows, minlength=b.size))]).astype(np.int32)
        edge = np.concatenate([np.arange(src.size)] * 2)[order]
        return src, dst, self.length[ok], indptr, cols[order].astype(np.int32), edge

    def solve(self, cost: np.ndarray, blocked: np.ndarray, goal: tuple[float, float],
              near: tuple[float, float, float] | None = None) -> np.ndarray:
        """The cheapest cost from every cell to the goal's cell, where an edge costs its length times the mean
        per-metre cost of its two cells; blocked cells (and cells cut off by them) get UNREACHABLE.

        `near` (x, y, radius): only `lookup`s within radius of (x, y) will follow (a planning step's reach), so
        the search stops at a limit just past the cells there (the last such solve's, plus slack) and cells
        beyond it are left UNREACHABLE; where the limit falls short of a reachable cell there, the whole grid
        is searched. Every value below the limit is the whole search's, bit for bit: Dijkstra settles cells in
        order of cost, and a cell's cost is the minimum over its cheaper neighbours alone."""
        c = cost.ravel()
        if self._blocked is None or not np.array_equal(blocked, self._blocked):
            self._blocked, self._graph = blocked.copy(), self._layout(blocked)
            n = self.shape[0] * self.shape[1]
            src, dst = self._graph[:2]
            self._component = connected_components(csr_matrix((np.ones(src.size), (src, dst)), shape=(n, n)),
                                                   directed=False)[1]
        src, dst, length, indptr, indices, edge = self._graph
        w = np.maximum(length * (c[src] + c[dst]) / 2, 1e-9)
        # Each undirected edge stored both ways: the same relaxations as directed=False, without its transpose.
        graph = csr_matrix((w[edge], indices, indptr), shape=(c.size, c.size))
        gc, gr = self.cell(np.asarray(goal, float))
        start = int(gr * self.shape[1] + gc)
        if near is None:
            field = dijkstra(graph, directed=True, indices=start)
            self.full_solves += 1
        else:
            cells = self._near_cells(near, start)
            field = None
            if self._limit is not None:
                field = dijkstra(graph, directed=True, indices=start, limit=self._limit)
                if not np.isfinite(field[cells]).all():
                    field = None
            if field is None:
                field = dijkstra(graph, directed=True, indices=start)
                self.full_solves += 1
            # Slack for the next solve: one metre of the dearest ground (a step moves the robot 0.4 m; where the
            # costs rise by more, that solve searches the whole grid). It sets the speed only, never a value.
            self._limit = float(field[cells].max(initial=0.0) + c.max(initial=0.0))
        field = field.reshape(self.shape)
        self.field = np.where(np.isfinite(field), field, UNREACHABLE)
        return self.field

    def _near_cells(self, near: tuple[float, float, float], start: int) -> np.ndarray:
        """Flat ids of the cells a `lookup` within near's radius of its point reads (the bilinear cells of any point
        in the disc) that the goal's cell `start` can reach."""
        x, y, radius = near
        r = radius + 2 * self.step
        h, w = self.shape
        c0, c1 = (int(np.clip(np.floor((v - self.origin[0]) / self.step), 0, w)) for v in (x - r, x + r + self.step))
        r0, r1 = (int(np.clip(np.floor((v - self.origin[1]) / self.step), 0, h)) for v in (y - r, y + r + self.step))
        rows, cols = np.mgrid[r0:r1, c0:c1]
        inside = np.hypot(self.origin[0] + cols * self.step - x, self.origin[1] + rows * self.step - y) <= r
        ids = (rows * w + cols)[inside]
        return ids[self._component[ids] == self._component[start]]

    def cell(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        col = np.clip(np.rint((xy[..., 0] - self.origin[0]) / self.step).astype(int), 0, self.shape[1] - 1)
        row = np.clip(np.rint((xy[..., 1] - self.origin[1]) / self.step).astype(int), 0, self.shape[0] - 1)
        return col, row

    def lookup(self, xy: np.ndarray) -> np.ndarray:
        """Cost-to-go at world points (..., 2), bilinear between cell centres."""
        fx = np.clip((xy[..., 0] - self.origin[0]) / self.step, 0, self.shape[1] - 1.001)
        fy = np.clip((xy[..., 1] - self.origin[1]) / self.step, 0, self.shape[0] - 1.001)
        c0, r0 = np.floor(fx).astype(int), np.floor(fy).astype(int)
        ax, ay = fx - c0, fy - r0
        f = self.field
        return ((1 - ay) * ((1 - ax) * f[r0, c0] + ax * f[r0, c0 + 1])
                + ay * ((1 - ax) * f[r0 + 1, c0] + ax * f[r0 + 1, c0 + 1]))
