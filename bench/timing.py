"""What the benchmarks share: the median wall time of a call, after a warm-up call."""

from __future__ import annotations

import time

import numpy as np


def median_ms(fn, repeats: int) -> float:
    fn()  # warm-up: torch picks its kernels, caches fill, on the first call
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))
