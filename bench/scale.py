"""Benchmark the paper's data volume: H hours of known-terrain logs in 5-minute recordings (simulated once, cached),
ingested (one shard per recording), then PATERN⁻ trained on them; wall time, peak RSS and samples/s per stage.

Run: python bench/scale.py --hours 2   (and --hours 1; the 1-hour set is the first half of the 2-hour one)
Targets on 2 cores: ingest >= 30x real time per core; train peak RSS <= 4 GB and <= 1.3x the 1-hour run's; train
wall time printed (target <= 20 min).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TERRAINS = ("concrete", "grass", "marble_rocks")  # the paper's known terrains, in preference order
RECORDING_S = 300.0  # the paper's 5-minute trajectories
SEED0 = 1000  # seeds 1000+k: no test or sample log uses them


def recordings(cache: Path, hours: float) -> list[tuple[str, Path]]:
    """(terrain, path) of the recordings making `hours` of log, as many per terrain, simulated where missing."""
    per_terrain = math.ceil(hours * 3600 / RECORDING_S / len(TERRAINS))
    want = [(t, cache / f"{t}-s{SEED0 + k}-{RECORDING_S:g}s.mcap") for k in range(per_terrain) for t in TERRAINS]
    missing = [(t, p) for t, p in want if not p.exists()]
    if missing:
        cache.mkdir(parents=True, exist_ok=True)
        t0 = time.perf_counter()

        def make(item: tuple[str, Path]) -> None:
            terrain, path = item
            seed = int(path.name.split("-s")[1].split("-")[0])
            tmp = path.with_name(f".{path.name}.tmp.mcap")
            subprocess.run([sys.executable, "-m", "workbench", "simulate", terrain, "--seed", str(seed), "--duration",
                            f"{RECORDING_S:g}", "--out", str(tmp), "--quiet", "--force"], check=True)
            tmp.rename(path)

        with ThreadPoolExecutor(os.cpu_count() or 1) as pool:
            list(pool.map(make, missing))
        print(f"simulated {len(missing)} recordings of {RECORDING_S:g} s in {time.perf_counter() - t0:.0f} s "
              f"(cached in {cache})")
    return want


def timed(argv: list[str], stamp_lines: bool = False) -> tuple[float, int, list[tuple[float, str]]]:
    """Run a workbench command: wall s, peak RSS in KiB of it and its workers (GNU time), stderr lines stamped."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(["/usr/bin/time", "-f", "MAXRSS %M", sys.executable, "-m", "workbench", *argv],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lines: list[tuple[float, str]] = []
    assert proc.stderr is not None
    for line in proc.stderr:
        lines.append((time.perf_counter() - t0, line.rstrip("\n")))
    if proc.wait() != 0:
        sys.exit("\n".join(text for _, text in lines[-20:]))
    wall = time.perf_counter() - t0
    rss = next(int(text.split()[1]) for _, text in reversed(lines) if text.startswith("MAXRSS"))
    return wall, rss, lines


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--hours", type=float, default=2.0)
    ap.add_argument("--cache", type=Path, default=ROOT / "out" / "bench-cache" / "scale")
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "bench-scale", help="datasets and model go here")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="ingest's --jobs")
    ap.add_argument("--reuse", action="store_true", help="train on the datasets an earlier run left in --work")
    args = ap.parse_args()
    recs = recordings(args.cache, args.hours)
    log_s = len(recs) * RECORDING_S
    work = args.work / f"{args.hours:g}h"
    if not args.reuse:
        shutil.rmtree(work, ignore_errors=True)
    shutil.rmtree(work / "model", ignore_errors=True)
    work.mkdir(parents=True, exist_ok=True)
    cores = os.cpu_count() or 1
    print(f"{len(recs)} recordings, {log_s / 3600:g} h of log; {cores} cores; load average before "
          f"{os.getloadavg()[0]:.2f}")

    rows = []
    datasets = []
    ingest_wall, ingest_rss, n_samples = 0.0, 0, 0
    for terrain in TERRAINS:
        paths = [str(p) for t, p in recs if t == terrain]
        out = work / terrain
        if not args.reuse:
            wall, rss, _ = timed(["ingest", *paths, "--terrain", terrain, "--out", str(out), "--jobs",
                                  str(args.jobs), "--quiet"])
            ingest_wall, ingest_rss = ingest_wall + wall, max(ingest_rss, rss)
        n_samples += json.loads((out / "info.json").read_text())["n_samples"]
        datasets.append(str(out))
    if not args.reuse:
        rows.append(("ingest", ingest_wall, ingest_rss, f"{n_samples / ingest_wall:.0f} samples/s, "
                     f"{log_s / ingest_wall:.1f}x real time = {log_s / ingest_wall / cores:.1f}x per core"))

    prefs = work / "prefs.toml"
    prefs.write_text(f"order = {json.dumps(list(TERRAINS))}\n")
    wall, rss, lines = timed(["train", *datasets, "--preferences", str(prefs), "--out", str(work / "model")])
    epochs: dict[str, list[float]] = {}
    for t, text in lines:
        m = re.match(r"(\w+) epoch\s+\d+", text)
        if m:
            epochs.setdefault(m.group(1), []).append(t)
    meta = json.loads((work / "model" / "model.json").read_text())
    n_train = meta["training"]["n_train"]
    vis = epochs.get("f_vis", [])
    per_epoch = (vis[-1] - vis[0]) / (len(vis) - 1) if len(vis) > 1 else float("nan")
    rows.append(("train", wall, rss, f"{n_train} train samples; f_vis {len(vis)} epochs, {per_epoch:.0f} s each "
                 f"({n_train / per_epoch:.0f} triplets/s)"))
    spans, prev = {}, 0.0
    for name in ("f_vis", "f_pro", "u_vis", "u_pro"):
        if epochs.get(name):
            spans[name], prev = epochs[name][-1] - prev, epochs[name][-1]
    rest = wall - prev

    print(f"\n{'stage':<8} {'wall':>9} {'peak RSS':>10}  throughput")
    for stage, w, r, what in rows:
        print(f"{stage:<8} {w:8.1f}s {r / 1024 / 1024:9.2f}G  {what}")
    print("train time by network (s): " + ", ".join(f"{k} {v:.0f}" for k, v in spans.items())
          + f", loading + embedding + metrics + saving {rest:.0f}")
    print("validation: " + ", ".join(f"{k} {meta['metrics'][k]:.3f}" for k in
                                      ("knn_acc_vis", "knn_acc_pro", "rank_acc_vis", "u_agreement_mse")))
    print(f"load average after {os.getloadavg()[0]:.2f}")
    (work / "scale.json").write_text(json.dumps({"hours": args.hours, "recordings": len(recs), "samples": n_samples,
                                                 "stages": [dict(zip(("stage", "wall_s", "peak_rss_kib", "what"), r))
                                                            for r in rows], "train_spans_s": spans}, indent=1))


if __name__ == "__main__":
    main()
