"""Profile the closed-loop step of the Tables' trials: where each step's wall time goes (rendering the camera frame,
JPEG through and back, the BEV warp, the cost map, fusing it into the world grid, the cost-to-go, DWA planning and
the bookkeeping around them), for a learned method (a PATERN model) and for Geometric-Only.

Run: python bench/closed_loop.py [--model out/demo/patern-] [--env 2-D] [--trials 2] [--threads 2]
     (target: a learned step <= 50 ms median on 2 cores)

Each part's median ms per step and its share of the method's total time; the step's median (every part of one
step summed). Trials are the evaluation's own (`run_trial`, seeds `hash_seed(0, k)`), so the figures are a Tables
run's. The machine's load is printed beside them (`os.getloadavg`): on a shared machine they are not idle figures.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import cv2
import numpy as np
import torch

from workbench.evaluate.closed_loop import Laps, run_trial
from workbench.evaluate.run import hash_seed
from workbench.evaluate.worlds import build
from workbench.models.model import load

PARTS = ("render", "jpeg", "bev_warp", "cost_map", "fusion", "cost_to_go", "dwa", "bookkeeping")


def report(name: str, laps: Laps, steps: int, wall: float) -> None:
    """The table of one method: median ms per step and share of the total, per part."""
    parts = [p for p in PARTS if laps.times.get(p)]
    total = sum(sum(laps.times[p]) for p in parts)
    per_step = np.sum([laps.times[p] for p in parts], axis=0)
    print(f"{name}: {steps} steps in {wall:.1f} s; step median {1e3 * np.median(per_step):.1f} ms "
          f"(mean {1e3 * np.mean(per_step):.1f}, p90 {1e3 * np.percentile(per_step, 90):.1f})")
    print(f"  {'part':<12} {'median ms':>10} {'share':>7}")
    for p in parts:
        t = np.asarray(laps.times[p])
        print(f"  {p:<12} {1e3 * np.median(t):>10.2f} {100 * t.sum() / total:>6.1f}%")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default="out/demo/patern-", help="the learned method's model folder (make demo's)")
    ap.add_argument("--env", default="2-D", help="the environment (a table column: 1, 2-D, 2-N, 3-D, 3-N)")
    ap.add_argument("--world-seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=2, help="trials per method (seeds hash_seed(0, k))")
    ap.add_argument("--route-fraction", type=float, default=1.0, help="0.6: the quick tables' shorter routes")
    ap.add_argument("--threads", type=int, default=2, help="torch's and OpenCV's threads (the trials' default: the "
                    "process's cores)")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cv2.setNumThreads(args.threads)
    world = build(args.env, args.world_seed, route_fraction=args.route_fraction)
    model = load(args.model)
    print(f"closed-loop steps, environment {args.env} (world {args.world_seed}), {args.trials} trial(s) per method, "
          f"{args.threads} thread(s); load average {os.getloadavg()[0]:.2f} at the start")
    for name, m in (("learned (" + args.model + ")", model), ("Geometric-Only", None)):
        laps, steps, t0 = Laps(), 0, time.perf_counter()
        for k in range(args.trials):
            trial = run_trial(world.course, m, seed=hash_seed(0, k), laps=laps)
            steps += len(trial.commands)
        report(name, laps, steps, time.perf_counter() - t0)
    print(f"load average {os.getloadavg()[0]:.2f} at the end")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
