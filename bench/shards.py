"""Benchmark a dataset of many shards: `load` and `workbench info` on 100 shards (linked, not copied, from existing
datasets' shards, cycled), beside one shard loaded in the same process.

Run: python bench/shards.py [--from DATASET...] [--shards 100]
     (default: the 2-hour datasets of bench/scale.py if made, else the sample logs' known datasets)
Targets: load <= 2 s, `workbench info` <= 2 s (the whole command, Python's start included).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from timing import known_datasets  # bench/timing.py: scripts here run with bench/ on the path

from workbench.datasets import load
from workbench.datasets.shards import index_shards, place_shard, shard_folders, shard_name

ROOT = Path(__file__).resolve().parents[1]
SCALE = ROOT / "out" / "bench-scale" / "2h"


def median_s(fn, repeats: int = 5) -> float:
    fn()  # warm-up: imports, the page cache
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--from", dest="sources", nargs="+", type=Path)
    ap.add_argument("--shards", type=int, default=100)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(dir=ROOT / "out") as tmp:
        sources = args.sources or ([SCALE / t for t in ("concrete", "grass", "marble_rocks")]
                                   if (SCALE / "concrete" / "info.json").is_file() else
                                   [Path(p) for p in known_datasets(tmp)])
        pool = [f for s in sources for f in shard_folders(s)]
        ds = Path(tmp) / "many"
        names = [shard_name(i) for i in range(args.shards)]
        for i, name in enumerate(names):
            place_shard(pool[i % len(pool)], ds / name)
        index_shards(ds, names)
        one = median_s(lambda: load(pool[0]))
        many = median_s(lambda: load(ds))
        n = len(load(ds))
        info = median_s(lambda: subprocess.run([sys.executable, "-m", "workbench", "info", str(ds)], check=True,
                                               stdout=subprocess.DEVNULL), repeats=3)
        start = median_s(lambda: subprocess.run([sys.executable, "-m", "workbench", "--help"], check=True,
                                                stdout=subprocess.DEVNULL), repeats=3)
    print(f"{args.shards} shards ({n} samples) cycled from {len(pool)} shards of {', '.join(map(str, sources))}")
    print(f"{'what':<28} {'median':>8}")
    print(f"{'load, one shard':<28} {one:7.3f}s")
    print(f"{f'load, {args.shards} shards':<28} {many:7.3f}s  ({many / one:.0f}x one shard)")
    print(f"{'workbench info':<28} {info:7.3f}s  (of which `workbench --help`, Python's start: {start:.3f} s)")


if __name__ == "__main__":
    main()
