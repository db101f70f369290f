"""Benchmark the torch stages on a shared machine: train PATERN⁻ on the sample logs and the cost map of one
frame, each alone, beside a busy loop and beside a second process doing the same ("its twin"), under the
package's runtime settings (workbench/threads.py: OMP_WAIT_POLICY=PASSIVE), under libgomp's default (spin, then
sleep) and with 1 thread. Each figure is a child process of its own, because the OpenMP runtime reads its
settings once, when torch loads.

Run: python bench/contention.py [--rounds 3]   (medians of interleaved rounds; target: beside one busy
process <= 3x the time alone)
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
# The environment before this process imports workbench (which sets the runtime settings for itself): what the
# children start from, so that the libgomp-default row really is libgomp's default.
ENV = dict(os.environ)
# name: (environment for the child, torch threads). The libgomp row loads torch before the package can set its
# settings, as a program that imported torch first would.
SETTINGS = {
    "workbench (PASSIVE, 2 threads)": ({}, 2),
    "libgomp default (spin, 2 threads)": ({"BENCH_TORCH_FIRST": "1"}, 2),
    "workbench, 1 thread": ({}, 1),
}
BUSY = [sys.executable, "-c", "while True: pass"]  # one core's worth of other work


def child(stage: str, threads: int, data: str) -> float:
    """Seconds for one run of `stage` in this process (the cost map: the median of 15 frames)."""
    sys.path.insert(0, str(ROOT / "bench"))
    if os.environ.get("BENCH_TORCH_FIRST"):
        importlib.import_module("torch")  # libgomp loads before workbench can set OMP_WAIT_POLICY
    importlib.import_module("workbench")  # its runtime settings, set before torch loads as in the command
    import torch

    if stage == "costmap":
        from costmap import scene
        from timing import median_ms

        from workbench.plan.costmap import CostMapConfig, cost_map, tile_valid_fraction
        torch.set_num_threads(threads)
        model, _, bev, proj = scene()
        cfg = CostMapConfig()
        frac = tile_valid_fraction(proj.valid, cfg)
        return median_ms(lambda: cost_map(model, bev, proj, cfg, frac), 15) / 1e3
    from timing import KNOWN

    from workbench.models.data import train_from_datasets
    from workbench.models.preferences import parse
    from workbench.models.training import TrainConfig
    t0 = time.perf_counter()
    train_from_datasets([str(Path(data) / t) for t in KNOWN], parse(list(KNOWN)), "bench", seed=0,
                        config=TrainConfig(threads=threads))
    return time.perf_counter() - t0


def measure(stage: str, env: dict, threads: int, data: str, beside: str | None) -> float:
    """Seconds of `stage` in a child process, alone or beside `beside`: "busy" (a busy loop) or "same" (another
    child running the same stage with the same settings, over and over: two torch processes sharing the cores)."""
    argv = [sys.executable, __file__, "--child", stage, "--threads", str(threads), "--data", data]
    env = {**ENV, **env}
    hog = None
    if beside == "busy":
        hog = subprocess.Popen(BUSY)
    elif beside == "same":
        hog = subprocess.Popen([*argv, "--forever"], env=env, stdout=subprocess.DEVNULL)
        time.sleep(3.0)  # past its start-up, into the work
    try:
        out = subprocess.run(argv, env=env, capture_output=True, text=True, check=True)
    finally:
        if hog:
            hog.kill()
            hog.wait()
    return float(json.loads(out.stdout.strip().splitlines()[-1])["seconds"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--child", choices=["train", "costmap"])
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--data", default="")
    ap.add_argument("--stages", default="costmap,train")
    ap.add_argument("--rounds", type=int, default=3, help="measurements per figure, interleaved; medians shown")
    ap.add_argument("--forever", action="store_true", help="(child) repeat the stage until killed")
    args = ap.parse_args()
    if args.child:
        while True:
            print(json.dumps({"seconds": child(args.child, args.threads, args.data)}), flush=True)
            if not args.forever:
                return
    sys.path.insert(0, str(ROOT / "bench"))
    from timing import known_datasets
    with tempfile.TemporaryDirectory() as tmp:
        known_datasets(tmp)
        print(f"{'stage':<8} {'settings':<34} {'alone':>9} {'beside a busy loop':>19} {'beside its twin':>16}")
        for stage in args.stages.split(","):
            unit, scale = ("ms", 1e3) if stage == "costmap" else ("s", 1.0)
            # Rounds interleave the settings, so that a slow spell of this shared machine hits them all alike.
            runs: dict[str, list[list[float]]] = {name: [] for name in SETTINGS}
            for _ in range(args.rounds):
                for name, (env, threads) in SETTINGS.items():
                    runs[name].append([measure(stage, env, threads, tmp, b) for b in (None, "busy", "same")])
            for name, rows in runs.items():
                alone, busy, same = (float(np.median(col)) for col in zip(*rows))
                print(f"{stage:<8} {name:<34} {alone * scale:7.1f}{unit:<2} {busy * scale:9.1f}{unit:<2} "
                      f"({busy / alone:4.1f}x) {same * scale:7.1f}{unit:<2} ({same / alone:4.1f}x)", flush=True)

if __name__ == "__main__":
    main()
