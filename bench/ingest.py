"""Benchmark ingest: log seconds per second of one core for each sample log, against its decode floor measured in
the same run, and peak memory for a 1- vs a 10-minute log.

The floor is what any ingest of the log must do: open it and read every message, each decoded as the reader
decodes it, and decode each camera frame that the samples use, once (whatever number of samples use it; the
frames no sample uses are not decoded, as ingest decodes none of them). Ingest does less than the floor's
reading (it reads the 200 Hz IMU's fields, and the camera frames' stamps and image bytes, from the bytes) and more
besides: a second pass over the camera topic (its chunks decompressed, checked and split again), sampling,
features, warping, writing and hashing the dataset. Frames are decoded whole by both (the patches need rows 237-479
of 480): OpenCV's imdecode has no partial decode, and none of the libjpeg-turbo bindings on PyPI gives one on
x86-64 and aarch64 alike: PyTurboJPEG 2 calls a system libturbojpeg >= 3.0 (Debian 12 ships 2.1.5, whose API crops
only by lossless transform), simplejpeg 1.9 bundles libjpeg-turbo without a crop, turbojpeg 0.0.2 bundles
libturbojpeg 3 for x86-64 alone, without a crop either.

Each log is opened once before timing: message definitions are parsed and their deserializers generated once
per process (as for a worker ingesting many recordings of one robot). Floor and ingest alternate, best of
--repeat each; times are of CPU (this process, one thread), and wall beside them, with the load average: on a
shared machine the CPU figure is the one to read against the targets, on an idle one the two agree.

Where a log's floor itself is below 30x real time, no ingest of the same dataset bytes reaches 30x on it: the bench
prints, after the table, each such log's floor as x real time and what it is made of (the frames' decoding, the
rest reading).

Run: python bench/ingest.py [--skip-memory] [--repeat N]
Targets: >= 30x real time per core on each log; ingest / floor <= 1.2; peak memory 10 min / 1 min <= 1.3.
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

from workbench.ingest.calibration import calibrate
from workbench.ingest.config import IngestConfig
from workbench.ingest.patches import decode_image
from workbench.ingest.pipeline import Labels, ingest_recording
from workbench.ingest.samples import usable_samples
from workbench.ingest.streams import read_streams
from workbench.ingest.topics import resolve
from workbench.ros.reader import open_recording

ROOT = Path(__file__).resolve().parents[1]
TARGET = 30.0  # x real time per core, each log
FLOOR_WHY = ("OpenCV decodes JPEGs only whole, and no libjpeg-turbo binding on PyPI crops one on x86-64 and aarch64 "
             "alike (see the docstring)")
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


def used_frames(path: Path) -> tuple[str, list[int]]:
    """The camera topic and the log-order index of each frame some sample uses, as ingest plans them."""
    config = IngestConfig()
    with open_recording(path) as rec:
        roles = resolve(rec, config.topics, config.robot)
        streams = read_streams(rec, roles, config.robot)
        calib, _ = calibrate(streams, config.camera_fallback, config.ground_z)
        frames = usable_samples(streams, calib, config).plan.frames
    return roles.camera, sorted(int(streams.camera_log_order[f]) for f in np.unique(frames[frames >= 0]))


def decode_floor(path: Path, camera: str, frames: list[int]) -> tuple[float, float, float]:
    """(CPU, wall, CPU of the frames' decoding alone) seconds to read every message and decode each used frame
    once."""
    wanted, c0, w0, decoding = set(frames), time.process_time(), time.perf_counter(), 0.0
    with open_recording(path) as rec:
        k = 0
        for m in rec.messages():
            if m.topic == camera:
                if k in wanted:
                    d0 = time.process_time()
                    decode_image(m.msg, m.msgtype)
                    decoding += time.process_time() - d0
                k += 1
    return time.process_time() - c0, time.perf_counter() - w0, decoding


def ingest_time(path: Path, tmp: Path) -> tuple[float, float, float]:
    """(CPU, wall, log) seconds of one ingest."""
    out = tmp / f"ds-{path.name}"
    shutil.rmtree(out, ignore_errors=True)
    c0, w0 = time.process_time(), time.perf_counter()
    rep = ingest_recording(path, out, IngestConfig(), Labels(), "0")
    return time.process_time() - c0, time.perf_counter() - w0, rep.seconds


def load() -> str:
    return f"{os.getloadavg()[0]:.1f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--skip-memory", action="store_true", help="skip the 1- vs 10-minute memory comparison")
    ap.add_argument("--repeat", type=int, default=3, help="best of N timings per log")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    logs = sorted(p for p in (ROOT / "recordings").iterdir() if p.suffix in (".mcap", ".bag"))
    print(f"{'recording':<26} {'log s':>5} {'frames':>7} {'floor s':>7} {'ingest s':>8} {'x real time':>11} "
          f"{'ingest/floor':>12} {'wall: floor':>11} {'ingest':>6} {'x':>5}  load")
    tot, why = np.zeros(5), list[str]()
    with tempfile.TemporaryDirectory() as tmp:
        for path in logs:
            camera, frames = used_frames(path)  # also the untimed first open: definitions parsed, code generated
            before, floors, runs = load(), [], []
            for _ in range(args.repeat):  # alternating, so that a change of load touches both alike
                floors.append(decode_floor(path, camera, frames))
                runs.append(ingest_time(path, Path(tmp)))
            floor, floor_wall = min(f[0] for f in floors), min(f[1] for f in floors)
            cpu, wall, secs = min(r[0] for r in runs), min(r[1] for r in runs), runs[0][2]
            decoding = min(floors)[2]  # of the fastest floor
            if secs / floor < TARGET:
                why.append(f"{path.name}: floor {secs / floor:.1f}x real time (< {TARGET:g}x with no ingest at all): "
                           f"decoding its {len(frames)} frames whole is {decoding:.3f} s ({decoding / floor:.0%}) of "
                           f"it, reading its messages the rest; {FLOOR_WHY}")
            tot += (secs, floor, cpu, floor_wall, wall)
            print(f"{path.name:<26} {secs:5.1f} {len(frames):7d} {floor:7.3f} {cpu:8.3f} {secs / cpu:11.1f} "
                  f"{cpu / floor:12.2f} {floor_wall:11.3f} {wall:6.3f} {secs / wall:5.1f}  {before}-{load()}")
        secs, floor, cpu, floor_wall, wall = tot
        print(f"{'all':<26} {secs:5.1f} {'':>7} {floor:7.3f} {cpu:8.3f} {secs / cpu:11.1f} {cpu / floor:12.2f} "
              f"{floor_wall:11.3f} {wall:6.3f} {secs / wall:5.1f}")
        for line in why:  # where even the floor misses the target, no ingest of the same bytes can meet it
            print(line)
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
