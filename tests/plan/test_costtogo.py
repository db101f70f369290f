import numpy as np

from workbench.plan.costtogo import UNREACHABLE, CostToGo


def _grid(n=61, step=0.2):
    xs = np.arange(n) * step
    gx, gy = np.meshgrid(xs, xs)
    return CostToGo((n, n), (0.0, 0.0), step), gx, gy


def test_uniform_cost_gives_the_distance_to_the_goal():
    ctg, gx, gy = _grid()
    field = ctg.solve(np.ones(ctg.shape), np.zeros(ctg.shape, bool), (6.0, 6.0))
    d = np.hypot(gx - 6.0, gy - 6.0)
    assert field[30, 30] == 0
    assert np.abs(field / np.maximum(d, 1e-9) - 1)[d > 1].max() < 0.03  # 16-connectivity: within 3 %


def test_walls_are_walked_around_and_enclosed_cells_are_unreachable():
    ctg, gx, gy = _grid()
    blocked = (np.abs(gx - 3.0) < 0.15) & (gy < 10.0)  # a wall across most of the grid
    field = ctg.solve(np.ones(ctg.shape), blocked, (6.0, 1.0))
    start = ctg.lookup(np.array([[0.0, 1.0]]))[0]
    assert start > 2 * 6.0  # the way round the end of the wall, not through it
    assert (field[blocked] == UNREACHABLE).all()
    ring = (np.abs(np.hypot(gx - 10, gy - 10) - 1.0) < 0.25)
    ctg.solve(np.ones(ctg.shape), ring, (1.0, 1.0))
    assert ctg.lookup(np.array([[10.0, 10.0]]))[0] == UNREACHABLE


def test_cheap_ground_is_preferred_over_a_shorter_expensive_line():
    ctg, gx, gy = _grid()
    cost = np.full(ctg.shape, 5.0)
    cost[gy > 9.0] = 1.0  # a cheap strip along the top
    ctg.solve(cost, np.zeros(ctg.shape, bool), (12.0, 9.6))
    # From the strip's far end the strip wins over the straight expensive diagonal.
    assert ctg.lookup(np.array([[0.0, 9.6]]))[0] < 5.0 * 12.0 * 0.5


def test_solves_equal_scipys_undirected_graph_bit_for_bit_as_costs_and_walls_change():
    """The graph's layout is kept between solves (only the weights change): each field must be the one scipy
    gives for the plain undirected graph of that step's costs and walls."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    ctg, gx, gy = _grid(n=40)
    rng = np.random.default_rng(5)
    for k in range(6):
        cost = rng.uniform(0.2, 4.0, ctg.shape)
        blocked = np.hypot(gx - 3.0 - 0.2 * (k // 2), gy - 4.0) < 1.0  # the same walls twice, then moved
        field = ctg.solve(cost, blocked, (7.0, 7.0)).copy()
        b, c = blocked.ravel(), cost.ravel()
        ok = ~(b[ctg.src] | b[ctg.dst] | b[ctg.via].any(axis=1))
        w = ctg.length[ok] * (c[ctg.src[ok]] + c[ctg.dst[ok]]) / 2
        graph = csr_matrix((np.maximum(w, 1e-9), (ctg.src[ok], ctg.dst[ok])), shape=(c.size, c.size))
        want = dijkstra(graph, directed=False, indices=35 * 40 + 35).reshape(ctg.shape)
        assert np.array_equal(field, np.where(np.isfinite(want), want, UNREACHABLE))
        assert (field[blocked] == UNREACHABLE).all() and field[35, 35] == 0


def test_a_solve_near_the_robot_gives_the_whole_solves_values_there_bit_for_bit():
    """`near`: the search stops past the cells a planning step reads (the last solve's limit plus slack, the whole
    grid where that falls short); every lookup within the radius must be the whole solve's, as the robot walks
    toward the goal, the ground it sees changes cost, walls move, and it turns back (the limit falls short)."""
    whole, gx, gy = _grid(n=80)
    near, _, _ = _grid(n=80)
    rng = np.random.default_rng(7)
    goal, cost = (14.0, 14.0), np.full(whole.shape, 11.0)
    walk = [(1.0 + 0.4 * k, 1.5 + 0.3 * k) for k in range(20)] + [(2.0, 1.0), (9.0, 8.0)]
    short = 0
    for k, (x, y) in enumerate(walk):
        seen = np.hypot(gx - x - 2.0, gy - y - 2.0) < 2.0  # ground ahead, seen anew
        cost[seen] = rng.uniform(1.0, 11.0, seen.sum())
        blocked = np.hypot(gx - 8.0 - 0.2 * (k // 5), gy - 6.0) < 0.8
        a = whole.solve(cost, blocked, goal)
        b = near.solve(cost, blocked, goal, near=(x, y, 3.0))
        ang, r = rng.uniform(0, 2 * np.pi, 500), 3.0 * np.sqrt(rng.uniform(0, 1, 500))
        pts = np.stack([x + r * np.cos(ang), y + r * np.sin(ang)], 1)
        assert np.array_equal(whole.lookup(pts), near.lookup(pts))
        disc = np.hypot(gx - x, gy - y) <= 3.0
        assert np.array_equal(a[disc], b[disc])
        short += int((b == UNREACHABLE).sum() > (a == UNREACHABLE).sum())  # stopped short of the far side
    assert 2 <= near.full_solves < len(walk) // 2  # the first solve and the turn back searched everything
    assert short > len(walk) // 2
