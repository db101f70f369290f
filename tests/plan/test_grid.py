import numpy as np

from workbench.plan.costmap import CostMap
from workbench.plan.grid import CostGrid

R, C, S = 22, 45, 32 / 150
FWD, LEFT = 4.78 - S * np.arange(R), 4.71 - S * np.arange(C)


def _map(cost, coverage=None, valid=None) -> CostMap:
    cost = np.asarray(cost, np.float32)
    cov = np.ones((R, C), np.float32) if coverage is None else coverage
    val = np.ones((R, C), bool) if valid is None else valid
    return CostMap(cost, cost, np.zeros((R, C, 8), np.float32), val, cov, FWD, LEFT, S)


def _tile_world(x, y, yaw):
    f, l = np.meshgrid(FWD, LEFT, indexing="ij")
    return x + f * np.cos(yaw) - l * np.sin(yaw), y + f * np.sin(yaw) + l * np.cos(yaw)


def test_costs_land_at_their_world_positions_for_any_heading():
    for yaw in (0.0, 0.7, -2.0, 3.1):
        X, Y = _tile_world(3.0, -1.0, yaw)
        grid = CostGrid.empty((-10, -10, 20, 10), 0.1, 9.0)
        grid.update(_map(0.1 * X + 0.05 * Y + 1), 3.0, -1.0, yaw)
        q = np.stack([X[5:15, 10:30].ravel(), Y[5:15, 10:30].ravel()], -1)
        assert np.abs(grid.lookup(q, 9.0) - (0.1 * q[:, 0] + 0.05 * q[:, 1] + 1)).max() < 0.02
        assert grid.seen.sum() > 0 and (grid.cost[~grid.seen] == 9.0).all()


def test_unseen_tiles_leave_cells_unknown_and_outside_is_unknown():
    valid = np.zeros((R, C), bool)
    valid[10:, 20:25] = True
    grid = CostGrid.empty((-10, -10, 20, 10), 0.2, 1.0)
    grid.update(_map(np.full((R, C), 0.2), valid=valid), 0, 0, 0)
    assert grid.lookup(np.array([[FWD[15], LEFT[22]]]), 1.0)[0] == np.float32(0.2)
    assert grid.lookup(np.array([[FWD[2], LEFT[5]], [100.0, 0.0]]), 1.0).tolist() == [1.0, 1.0]


def test_a_whole_tile_beats_a_nearer_partial_one_and_nearer_beats_farther():
    grid = CostGrid.empty((-10, -10, 20, 10), 0.2, 1.0)
    point = np.array([[3.0, 0.0]])
    grid.update(_map(np.full((R, C), 0.3)), 0, 0, 0)  # seen whole from 3 m
    partial = np.full((R, C), 0.6, np.float32)
    grid.update(_map(np.full((R, C), 0.9), coverage=partial), 1.5, 0, 0)  # seen partly from 1.5 m: ignored
    assert grid.lookup(point, 1.0)[0] == np.float32(0.3)
    grid.update(_map(np.full((R, C), 0.1)), 1.0, 0, 0)  # seen whole from 2 m: replaces
    assert grid.lookup(point, 1.0)[0] == np.float32(0.1)
    grid.update(_map(np.full((R, C), 0.5)), -1.0, 0, 0)  # seen whole from 4 m: kept out
    assert grid.lookup(point, 1.0)[0] == np.float32(0.1)
