"""How torch's CPU runtimes run: a team of exactly the threads asked for (a training's bits depend on its size),
whose threads sleep rather than spin while they wait, so that a machine shared with other work slows down in
proportion instead of thrashing."""

from __future__ import annotations

import os

# Read by the OpenMP (libgomp) and MKL runtimes when torch first loads them, so they are set as the package is
# imported, before any `import torch` of ours; a value already in the environment wins.
RUNTIME = {
    # libgomp's default spins a waiting thread on its core for a while: two trainings at once on 2 cores then
    # took 4.5x as long as one (bench/contention.py). Sleeping costs microseconds per parallel region.
    "OMP_WAIT_POLICY": "PASSIVE",
    # Never fewer threads than asked for: a conv's weight gradient sums per-thread partial sums, so its bits
    # depend on the team's size (Intel's reproducibility conditions for MKL ask for both set to FALSE).
    "OMP_DYNAMIC": "FALSE",
    "MKL_DYNAMIC": "FALSE",
}


def configure_runtime() -> None:
    """Set torch's CPU runtime (a fixed, sleeping thread team) before torch loads; `import workbench` calls it."""
    for key, value in RUNTIME.items():
        os.environ.setdefault(key, value)
