"""Benchmark ingest: log seconds per wall second on one core, the ratio to the decode floor measured in the
same run (read every message + decode every camera frame), and peak memory for a 1- vs a 10-minute log.

Run: python bench/ingest.py [--skip-memory]
Targets: >= 30x real time on one core; ingest / floor <= 1.5; peak memory 10 min / 1 min <= 1.3.
"""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"  # one core, as the targets say; set before numpy loads

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from workbench.ingest.config import IngestConfig
from workbench.ingest.pipeline import Labels, ingest_recording
from workbench.ros.reader import open_recording

ROOT = Path(__file__).resolve().parents[1]
CHILD = """
import resource, sys, tempfile, cv2
cv2.setNumThreads(1)
from pathlib import Path
from workbench.cli import main
from workbench.datasets import load
out = Path(tempfile.mkdtemp()) / "ds"
assert main(["ingest", sys.argv[1], "--out", str(out), "--terrain", "concrete", "--quiet"]) == 0
print(len(load(out)), resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""  # the whole `workbench ingest` command, merge included, in a fresh process


def decode_floor(path: Path) -> float:
    t0 = time.perf_counter()
    with open_recording(path) as rec:
        for m in rec.messages():
            if m.msgtype.endswith("CompressedImage"):
                cv2.imdecode(np.frombuffer(bytes(m.msg.data), np.uint8), cv2.IMREAD_COLOR)
    return time.perf_counter() - t0


def ingest_time(path: Path, tmp: Path) -> tuple[float, float]:
    out = tmp / f"ds-{path.name}"
    shutil.rmtree(out, ignore_errors=True)
    t0 = time.perf_counter()
    rep = ingest_recording(path, out, IngestConfig(), Labels(), "0")
    return time.perf_counter() - t0, rep.seconds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--skip-memory", action="store_true", help="skip the 1- vs 10-minute memory comparison")
    ap.add_argument("--repeat", type=int, default=3, help="best of N timings per log")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    logs = sorted(p for p in (ROOT / "recordings").iterdir() if p.suffix in (".mcap", ".bag"))
    print(f"{'recording':<28} {'log s':>6} {'floor s':>8} {'ingest s':>9} {'x real time':>11} {'ingest/floor':>12}")
    tot_log = tot_ing = tot_floor = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for path in logs:
            floor = min(decode_floor(path) for _ in range(args.repeat))
            runs = [ingest_time(path, Path(tmp)) for _ in range(args.repeat)]
            wall, secs = min(r[0] for r in runs), runs[0][1]
            tot_log, tot_ing, tot_floor = tot_log + secs, tot_ing + wall, tot_floor + floor
            print(f"{path.name:<28} {secs:6.1f} {floor:8.3f} {wall:9.3f} {secs / wall:11.1f} {wall / floor:12.2f}")
        print(f"{'all':<28} {tot_log:6.1f} {tot_floor:8.3f} {tot_ing:9.3f} {tot_log / tot_ing:11.1f} "
              f"{tot_ing / tot_floor:12.2f}")
        if args.skip_memory:
            return
        peaks = {}
        for minutes in (1, 10):
            rec = Path(tmp) / f"concrete-{minutes}min.mcap"
            subprocess.run([sys.executable, "-m", "workbench", "simulate", "concrete", "--out", str(rec), "--duration",
                            str(60 * minutes), "--jpeg-quality", "50", "--quiet"], check=True)
            res = subprocess.run([sys.executable, "-c", CHILD, str(rec)], check=True, capture_output=True, text=True)
            n, kib = map(int, res.stdout.split())
            peaks[minutes] = kib / 1024
            print(f"{minutes:2d}-minute log ({rec.stat().st_size / 1e6:.0f} MB, {n} samples): peak RSS {kib / 1024:.0f} MiB")
            rec.unlink()
        print(f"peak memory 10 min / 1 min: {peaks[10] / peaks[1]:.2f}")


if __name__ == "__main__":
    main()
