import numpy as np

from workbench.plan.dwa import PlannerConfig, clear_of, plan, rollout, window


def test_candidates_span_the_dynamic_window():
    cfg = PlannerConfig()
    cmds = window(0.5, 0.0, 0.4, cfg)
    assert len(cmds) == cfg.n_v * cfg.n_w == 500
    assert np.isclose(cmds[:, 0].min(), 0.1) and np.isclose(cmds[:, 0].max(), 0.9)
    assert np.isclose(cmds[:, 1].min(), -0.8) and np.isclose(cmds[:, 1].max(), 0.8)


def test_arcs_are_exact_unicycle_motion():
    cfg = PlannerConfig(horizon_s=np.pi, n_points=4)
    arcs = rollout((1.0, 2.0, np.pi / 2), np.array([[1.0, 0.0], [1.0, 1.0]]), cfg)
    assert np.allclose(arcs[0, -1], [1.0, 2.0 + np.pi, np.pi / 2])
    assert np.allclose(arcs[1, -1, :2], [-1.0, 2.0])  # half a circle of radius 1, turning left
    assert np.allclose(np.hypot(arcs[1, :, 0] + 0.0, arcs[1, :, 1] - 2.0), 1.0)


def test_arcs_through_obstacles_are_infeasible():
    cfg = PlannerConfig()
    cmds = np.array([[1.0, 0.0], [1.0, 0.8]])
    arcs = rollout((0.0, 0.0, 0.0), cmds, cfg)
    assert clear_of(arcs, np.array([[2.0, 0.0, 0.3]]), cfg.robot_radius).tolist() == [False, True]


def _ctg(xy):  # straight-line distance to (10, 0)
    return np.hypot(10.0 - xy[..., 0], xy[..., 1])


def test_goes_to_the_goal_and_keeps_to_cheap_ground():
    cfg = PlannerConfig()
    p = plan((0.0, 0.0, 0.0), (1.0, 0.0), 0.4, _ctg, None, cfg)
    assert p.command[0] >= 0.9 and abs(p.command[1]) < 0.05  # nothing in the way: straight on, fast
    # Expensive ground straight ahead, cheap to the left: the preference term turns it left.

    def cost(xy):
        return np.where(xy[..., 1] > 0.3, 0.05, 0.8)

    p = plan((0.0, 0.0, 0.0), (1.0, 0.0), 0.4, _ctg, cost, cfg)
    assert p.command[1] > 0.1
    assert np.isinf(p.total[~p.feasible]).all()


def test_a_blocked_robot_has_no_feasible_plan():
    cfg = PlannerConfig()
    p = plan((0.0, 0.0, 0.0), (0.0, 0.0), 0.4, _ctg, None, cfg, obstacles=np.array([[0.0, 0.0, 1.0]]))
    assert p.best == -1 and p.command == (0.0, 0.0)
