"""Benchmark training's determinism on a shared machine: `workbench train` on the sample logs, the same seed,
run two at a time (each pair beside the other), and the distinct model.safetensors that come out.

Run: python bench/determinism.py [--runs 20]     (target: 1 distinct file in 20 runs)
"""

from __future__ import annotations

import argparse
import hashlib
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from timing import known_datasets  # bench/timing.py: scripts here run with bench/ on the path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        data = known_datasets(tmp)
        prefs = Path(tmp) / "prefs.toml"
        prefs.write_text('order = ["concrete", "grass", "marble_rocks"]\n')
        hashes: Counter[str] = Counter()
        t0 = time.perf_counter()
        for pair in range(0, args.runs, 2):
            outs = [Path(tmp) / f"model-{pair + k}" for k in range(min(2, args.runs - pair))]
            procs = [subprocess.Popen([sys.executable, "-m", "workbench", "train", *data, "--preferences", str(prefs),
                                       "--out", str(out), "--seed", str(args.seed), "--quiet"]) for out in outs]
            if any(p.wait() != 0 for p in procs):
                sys.exit("a training failed")
            for out in outs:
                hashes[hashlib.sha256((out / "model.safetensors").read_bytes()).hexdigest()[:16]] += 1
            print(f"{pair + len(outs)}/{args.runs} runs: {len(hashes)} distinct weights file(s)", flush=True)
    wall = time.perf_counter() - t0
    print(f"{args.runs} trainings, two at a time, seed {args.seed}: {len(hashes)} distinct model.safetensors "
          f"({', '.join(f'{h} x{n}' for h, n in hashes.most_common())}); {wall:.0f} s")


if __name__ == "__main__":
    main()
