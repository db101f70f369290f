"""Profile the closed-loop step of the Tables' trials: where each step's wall time goes (rendering the camera frame,
JPEG through and back, the BEV warp, the cost map, fusing it into the world grid, the cost-to-go, DWA planning and
the bookkeeping around them), for a learned method (a PATERN model) and for Geometric-Only.

Run: python bench/closed_loop.py [--model out/demo/patern-] [--env 2-D] [--trials 2] [--threads 2] [--baseline]
     (target: a learned step <= 50 ms median on 2 cores)

Each part's median ms per step (wall time, and the process's CPU time: on a loaded machine the wall time
waits for the cores, the CPU time much less) and its share of the method's wall time; the step's median (every
part of one step summed). Trials are the evaluation's own (`run_trial`, seeds `hash_seed(0, k)`), so the figures
are a Tables run's. The machine's load is printed beside them (`os.getloadavg`): on a shared machine they are not
idle figures.

`--baseline` also drives every trial the way the step was computed before issue 31's speed-ups (the whole
cost-to-go searched, every BEV column warped: kept here, behind the flag), each trial right after the new one in
the same process, checks that both drove the same path bit for bit and prints the ratio of the step medians.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import os
import sys
import time
from collections.abc import Iterator

import cv2
import numpy as np
import torch

from workbench.evaluate.closed_loop import Laps, run_trial
from workbench.evaluate.run import hash_seed
from workbench.evaluate.worlds import build
from workbench.models.model import load
from workbench.plan.bev import BevProjector
from workbench.plan.costmap import CostMap, TorchCosts
from workbench.plan.costtogo import CostToGo

PARTS = ("render", "jpeg", "bev_warp", "cost_map", "fusion", "cost_to_go", "dwa", "bookkeeping")


@contextlib.contextmanager
def before_issue_31() -> Iterator[None]:
    """The step as it was computed before: the cost-to-go searched over the whole grid at every step, and every
    BEV column warped (only the rows were cut)."""
    solve, project = CostToGo.solve, BevProjector.project
    CostToGo.solve = lambda self, cost, blocked, goal, near=None: solve(self, cost, blocked, goal)  # type: ignore
    BevProjector.project = lambda self, image, rows=None, cols=None: project(self, image, rows)  # type: ignore
    try:
        yield
    finally:
        CostToGo.solve, BevProjector.project = solve, project  # type: ignore


class DigestCosts(TorchCosts):
    """The torch backend, keeping a digest of every cost map it made (φ and cost): the code before and now must
    make the same maps, not only drive the same path."""

    def __init__(self, model):
        super().__init__(model)
        object.__setattr__(self, "digest", hashlib.sha256())

    def __call__(self, *args) -> CostMap:
        cm = super().__call__(*args)
        self.digest.update(cm.cost.tobytes() + cm.phi.tobytes())  # type: ignore[attr-defined]
        return cm


def step_ms(times: dict[str, list[float]]) -> np.ndarray:
    """Each step's time (its parts summed), ms."""
    return 1e3 * np.sum([times[p] for p in PARTS if times.get(p)], axis=0)


def report(name: str, laps: Laps, steps: int, wall: float, before: Laps | None = None) -> None:
    """The table of one method: median wall and CPU ms per step and the share of the wall time, per part (and the
    code before's, beside)."""
    parts = [p for p in PARTS if laps.times.get(p)]
    total = sum(sum(laps.times[p]) for p in parts)
    per_step, cpu_step = step_ms(laps.times), step_ms(laps.cpu)
    print(f"{name}: {steps} steps in {wall:.1f} s; step median {np.median(per_step):.1f} ms wall "
          f"(mean {np.mean(per_step):.1f}, p90 {np.percentile(per_step, 90):.1f}), {np.median(cpu_step):.1f} ms CPU")
    head = f"  {'part':<12} {'wall ms':>8} {'share':>7} {'CPU ms':>8}"
    print(head + (f" {'before: wall':>12} {'CPU':>7}" if before else ""))
    for p in parts:
        t, c = 1e3 * np.asarray(laps.times[p]), 1e3 * np.asarray(laps.cpu[p])
        old = f" {1e3 * np.median(before.times[p]):>12.2f} {1e3 * np.median(before.cpu[p]):>7.2f}" if before else ""
        print(f"  {p:<12} {np.median(t):>8.2f} {100 * t.sum() / total / 1e3:>6.1f}% {np.median(c):>8.2f}{old}")
    if before:
        old_wall, old_cpu = step_ms(before.times), step_ms(before.cpu)
        print(f"  before issue 31 (the same trials, each right after): step median {np.median(old_wall):.1f} ms wall, "
              f"{np.median(old_cpu):.1f} ms CPU; now {np.median(old_wall) / np.median(per_step):.2f}x as fast in "
              f"wall time, {np.median(old_cpu) / np.median(cpu_step):.2f}x in CPU time")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="out/demo/patern-", help="the learned method's model folder (make demo's)")
    ap.add_argument("--env", default="2-D", help="the environment (a table column: 1, 2-D, 2-N, 3-D, 3-N)")
    ap.add_argument("--world-seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=2, help="trials per method (seeds hash_seed(0, k))")
    ap.add_argument("--route-fraction", type=float, default=1.0, help="0.6: the quick tables' shorter routes")
    ap.add_argument("--threads", type=int, default=2, help="torch's and OpenCV's threads (the trials' default: the "
                    "process's cores)")
    ap.add_argument("--baseline", action="store_true", help="also drive each trial as before issue 31's speed-ups "
                    "(right after it, in this process) and check both drove the same path")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    world = build(args.env, args.world_seed, route_fraction=args.route_fraction)
    model = load(args.model)
    print(f"closed-loop steps, environment {args.env} (world {args.world_seed}), {args.trials} trial(s) per method, "
          f"{args.threads} thread(s); load average {os.getloadavg()[0]:.2f} at the start")
    for name, m in (("learned (" + args.model + ")", model), ("Geometric-Only", None)):
        laps, before, steps, wall = Laps(), Laps() if args.baseline else None, 0, 0.0
        for k in range(args.trials):
            costs = old_costs = None if m is None else DigestCosts(m)
            t0 = time.perf_counter()
            trial = run_trial(world.course, m, seed=hash_seed(0, k), laps=laps, costs=costs)
            wall += time.perf_counter() - t0
            steps += len(trial.commands)
            if before is not None:
                old_costs = None if m is None else DigestCosts(m)
                with before_issue_31():
                    old = run_trial(world.course, m, seed=hash_seed(0, k), laps=before, costs=old_costs)
                same = np.array_equal(old.path, trial.path) and np.array_equal(old.commands, trial.commands) and (
                    m is None or costs.digest.digest() == old_costs.digest.digest())  # type: ignore[union-attr]
                print(f"  trial {k}: {len(trial.commands)} steps, the same path and cost maps as before bit for bit: "
                      f"{same}")
                if not same:
                    raise SystemExit(f"trial {k} of {name} drove another path than before issue 31's code")
        report(name, laps, steps, wall, before)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
