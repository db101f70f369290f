"""Benchmark one planning step: ~500 candidate arcs rolled out and scored on the fused cost grid, against a
per-candidate Python loop in the same run; and the cost-to-go solve the closed loop adds per step.

Run: python bench/plan.py           (target: one planning step <= 10 ms for ~500 candidates)
"""

from __future__ import annotations

import numpy as np
from timing import median_ms  # bench/timing.py: scripts here run with bench/ on the path

from workbench.plan.costtogo import CostToGo
from workbench.plan.dwa import PlannerConfig, per_metre, plan, rollout, window
from workbench.plan.grid import CostGrid


def main() -> None:
    cfg = PlannerConfig()
    rng = np.random.default_rng(0)
    grid = CostGrid.empty((-8.0, -10.0, 28.0, 10.8), 0.2, 1.0)  # an evaluation world's extent
    grid.cost[:] = rng.uniform(0.05, 0.8, grid.cost.shape).astype(np.float32)
    obstacles = np.array([[6.0, 4.6, 0.4], [11.0, 5.0, 0.5], [15.5, 4.5, 0.4]])
    ctg = CostToGo(grid.cost.shape, grid.origin, grid.res)
    blocked = np.zeros(grid.cost.shape, bool)
    goal = (20.0, 0.0)
    t_ctg = median_ms(lambda: ctg.solve(per_metre(grid.cost, cfg), blocked, goal), 9)
    pose, vel = (3.0, 1.0, 0.2), (0.8, 0.1)

    def cost_at(xy):
        return grid.lookup(xy, 1.0)

    def step():
        return plan(pose, vel, 0.4, ctg.lookup, cost_at, cfg, obstacles)

    n = len(step().commands)
    t_plan = median_ms(step, 51)

    def loop_baseline():  # the same scoring, one candidate at a time
        best, best_j = -1, np.inf
        for i, cmd in enumerate(window(*vel, 0.4, cfg)):
            arc = rollout(pose, cmd[None], cfg)[0]
            if any(np.hypot(arc[:, 0] - ox, arc[:, 1] - oy).min() <= r + cfg.robot_radius for ox, oy, r in obstacles):
                continue
            j = float(ctg.lookup(arc[-1:, :2])[0]) + cfg.pref_weight * float(cost_at(arc[:, :2]).mean()) \
                * cmd[0] * cfg.horizon_s
            if j < best_j:
                best, best_j = i, j
        return best
    t_loop = median_ms(loop_baseline, 5)
    assert loop_baseline() == step().best, "the vectorised planner must choose what the loop chooses"
    print(f"planning step, {n} candidates x {cfg.n_points} states: {t_plan:.2f} ms median (target <= 10 ms)")
    print(f"per-candidate loop baseline: {t_loop:.1f} ms median; speed-up {t_loop / t_plan:.0f}x (same choice)")
    print(f"cost-to-go solve per closed-loop step ({grid.cost.shape[0]} x {grid.cost.shape[1]} cells at "
          f"{grid.res} m): {t_ctg:.1f} ms median")
    # The evaluation's reference path (the optimal path under the true ranking) on the shadowed world, once per
    # world and start: a timed test of it failed beside a second test worker, so its target lives here.
    from workbench.evaluate.reference import reference_path
    from workbench.sim.simulate import SimConfig
    from workbench.sim.simulate import plan as plan_sim

    world = plan_sim(SimConfig("env3"), textured=False).world
    rank = {"concrete": 0, "pebble_pavement": 0, "grass": 1, "marble_rocks": 2, "bush": 2}
    t_ref = median_ms(lambda: reference_path(world, (0.0, 0.0), (20.0, 0.0), rank), 3)
    print(f"reference path on env3 (start to goal): {t_ref:.0f} ms median (target <= 1000 ms)")


if __name__ == "__main__":
    main()
