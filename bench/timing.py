"""What the benchmarks share: the median wall time of a call, after a warm-up call; the sample logs' labeled
datasets."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np


def median_ms(fn, repeats: int) -> float:
    fn()  # warm-up: torch picks its kernels, caches fill, on the first call
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


ROOT = Path(__file__).resolve().parents[1]
KNOWN = {"concrete": "concrete_day.mcap", "grass": "grass_day.bag", "marble_rocks": "marble_rocks_day.mcap"}


def known_datasets(folder: str | Path) -> list[str]:
    """The known terrains' sample logs ingested into `folder`, one labeled dataset each (in KNOWN's order)."""
    from workbench.cli import main as cli

    paths = []
    for terrain, rec in KNOWN.items():
        out = Path(folder) / terrain
        cli(["ingest", str(ROOT / "recordings" / rec), "--terrain", terrain, "--out", str(out), "--quiet"])
        paths.append(str(out))
    return paths
