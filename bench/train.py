"""Benchmark training PATERN⁻ on the sample logs: wall time, peak memory, per-epoch throughput per network.

Run: python bench/train.py          (target: <= 2 minutes on this 2-core machine)
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time

from timing import known_datasets  # bench/timing.py: scripts here run with bench/ on the path

from workbench.models.data import train_from_datasets
from workbench.models.preferences import parse


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        paths = known_datasets(tmp)
        stamps: list[tuple[str, float]] = []

        def log(msg: str) -> None:
            stamps.append((msg.split()[0], time.perf_counter()))

        t0 = time.perf_counter()
        model = train_from_datasets(paths, parse(["concrete", "grass", "marble_rocks"]), "bench", seed=args.seed,
                                    log=log)
        wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    training = model.meta.training
    assert training is not None
    hist = training.history
    print(f"train PATERN⁻ on the sample logs: {wall:.1f} s wall, peak RSS {peak:.0f} MiB "
          f"({training.n_train} train / {training.n_val} validation samples)")
    print(f"{'network':<8} {'epochs':>6} {'s/epoch':>8} {'samples/s':>10}  unit")
    units = {"f_vis": "triplets (3 patches each)", "f_pro": "triplets", "u_vis": "pairs", "u_pro": "samples"}
    prev = t0
    for name in ("f_vis", "f_pro", "u_vis", "u_pro"):
        times = [t for n, t in stamps if n == name]
        spans = [b - a for a, b in zip([prev] + times[:-1], times)]
        prev = times[-1]
        per_epoch = sorted(spans)[len(spans) // 2]  # median: the first epoch of f_vis also pays for warm-up
        n = hist[name]["history"][0]["samples"]
        print(f"{name:<8} {len(times):6d} {per_epoch:8.3f} {n / per_epoch:10.0f}  {units[name]}")
    m = model.meta.metrics
    print("validation: " + ", ".join(f"{k} {m[k]:.3f}" for k in ("knn_acc_vis", "knn_acc_pro", "rank_acc_vis",
                                                                  "u_agreement_mse")))


if __name__ == "__main__":
    main()
