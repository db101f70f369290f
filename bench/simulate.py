"""Benchmark: simulated seconds per wall second on one core with the default camera, and MB per simulated minute.

Run: python bench/simulate.py [--duration S] [--scenario NAME]    (target: >= 5x real time on one core)
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"  # one core, as the target says; set before numpy loads

import argparse
import tempfile
import time
from pathlib import Path

import cv2

from workbench.sim.simulate import SimConfig, plan, simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--scenarios", nargs="+", default=["concrete", "marble_rocks", "env1"])
    ap.add_argument("--format", default="mcap")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print(f"{'scenario':<14} {'format':<9} {'sim s':>6} {'wall s':>7} {'x real time':>11} {'plan s':>7} {'MB/sim min':>10}")
    with tempfile.TemporaryDirectory() as tmp:
        for name in args.scenarios:
            config = SimConfig(name, duration=args.duration, seed=0, format=args.format)
            t0 = time.perf_counter()
            sim = plan(config)
            t_plan = time.perf_counter() - t0
            out = Path(tmp) / f"{name}.mcap"
            t0 = time.perf_counter()
            simulate(config, out)  # plans again: the figure is the whole command's cost
            wall = time.perf_counter() - t0
            mb_min = out.stat().st_size / 1e6 / (sim.duration / 60)
            print(f"{name:<14} {args.format:<9} {sim.duration:6.1f} {wall:7.2f} {sim.duration / wall:11.1f} "
                  f"{t_plan:7.2f} {mb_min:10.1f}")


if __name__ == "__main__":
    main()
