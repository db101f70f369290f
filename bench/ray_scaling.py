"""Benchmark `--executor ray`: the same ingest on a local Ray instance of 1 and of 2 workers (wall-time ratio, and
the bytes against `--executor local`), and a 100-recording fleet of short logs (wall time, recordings/s, shards).

Run: python bench/ray_scaling.py [--rounds 2]     (target: 2 workers >= 1.7x faster than 1, the same bytes)
Recordings are simulated once into out/bench-cache/ray/. Each Ray instance is started before its timed ingest.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import statistics
import tempfile
import time
from functools import partial
from pathlib import Path

from workbench.errors import WorkbenchError
from workbench.executors import Local
from workbench.executors.ray_cluster import RayExecutor
from workbench.ingest.config import IngestConfig
from workbench.ingest.fleet import ingest, ingest_shard
from workbench.ingest.pipeline import Labels, ingest_recording
from workbench.sim.simulate import SimConfig, simulate

ROOT = Path(__file__).resolve().parents[1]
CACHE = ROOT / "out" / "bench-cache" / "ray"
LONG = [("concrete", 1), ("grass", 2), ("marble_rocks", 3), ("concrete", 4)]  # (scenario, seed), 60 s each
FLEET, DISTINCT = 100, 10  # recordings in the fleet; distinct 5 s walks among them (each copied under its own name)


def _simulate(job: tuple[str, int, float, str]) -> str:
    scenario, seed, duration, path = job
    simulate(SimConfig(scenario, duration=duration, seed=seed), Path(path))
    return path


def long_recordings() -> list[Path]:
    paths = [CACHE / f"{s}-{seed}-60s.mcap" for s, seed in LONG]
    todo = [(s, seed, 60.0, str(p)) for (s, seed), p in zip(LONG, paths) if not p.exists()]
    for _ in Local(2).map(_simulate, todo):  # two at a time: ~1.5 min per log on one core
        pass
    return paths


def fleet_recordings() -> list[Path]:
    """DISTINCT short walks that each ingest to some samples (a walk too short to pass over any patch it saw
    would fail the fleet), copied to FLEET recordings."""
    folder = CACHE / "fleet"
    paths = [folder / f"rec-{i:03d}.mcap" for i in range(FLEET)]
    if all(p.exists() for p in paths):
        return paths
    folder.mkdir(parents=True, exist_ok=True)
    walks: list[Path] = []
    seed = 100
    with tempfile.TemporaryDirectory() as tmp:
        while len(walks) < DISTINCT:
            scenario = ("concrete", "grass")[len(walks) % 2]
            walk = CACHE / f"walk-{scenario}-{seed}-5s.mcap"
            if not walk.exists():
                simulate(SimConfig(scenario, duration=5.0, seed=seed), walk)
            try:
                ingest_recording(walk, Path(tmp) / walk.stem, IngestConfig(), Labels(), "0")
                walks.append(walk)
            except WorkbenchError:
                pass
            seed += 1
    for i, p in enumerate(paths):
        shutil.copyfile(walks[i % DISTINCT], p)
    return paths


def digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def _clocked(fn, task) -> tuple[object, float, float]:
    """In the worker: the task's result, its wall and its CPU seconds."""
    t0, c0 = time.perf_counter(), time.process_time()
    result = fn(task)
    return result, time.perf_counter() - t0, time.process_time() - c0


class Clocked:
    """An executor that also adds up how long its tasks ran (wall and CPU seconds, in the workers)."""

    def __init__(self, inner):
        self.inner, self.name, self.busy, self.cpu = inner, inner.name, 0.0, 0.0

    @property
    def workers(self) -> int:
        return self.inner.workers

    def map(self, fn, tasks, shared=None):
        for i, r in self.inner.map(partial(_clocked, fn), tasks, shared):
            if isinstance(r, tuple):
                r, wall, cpu = r
                self.busy, self.cpu = self.busy + wall, self.cpu + cpu
            yield i, r


def timed(paths: list[Path], out: Path, executor) -> tuple[float, float, float]:
    """(wall s, tasks' wall s added up, tasks' CPU s added up) of the ingest."""
    clocked = Clocked(executor)
    t0 = time.perf_counter()
    ingest(paths, out, IngestConfig(), Labels(), executor=clocked, force=True)
    return time.perf_counter() - t0, clocked.busy, clocked.cpu


def on_ray(workers: int, paths: list[Path], out: Path) -> tuple[float, tuple[float, float, float]]:
    """(start-up s, timed(...)) on a fresh local Ray instance of `workers` CPUs. Start-up is the instance and its
    workers, each having imported ingest's modules (`RayExecutor.warm`), as a cluster's would be running."""
    t0 = time.perf_counter()
    with RayExecutor(workers=workers) as ray:
        ray.warm(ingest_shard, min(workers, len(paths)))
        start = time.perf_counter() - t0
        return start, timed(paths, out, ray)


def row(executor: str, workers: int, rnd: str, start: str, t: tuple[float, float, float], log_s: float) -> str:
    """One run: its wall time, log seconds per wall second, tasks running at once on average (their wall time
    added up over the run's), and the share of a core each task got (CPU over wall: below 1, other work
    on the machine took the rest)."""
    wall, busy, cpu = t
    return (f"{executor:<9} {workers:>7} {rnd:>5} {start:>8} {wall:7.1f} {log_s / wall:12.1f} {busy / wall:9.2f} "
            f"{cpu / busy if busy else 0:10.2f}")


HEADER = (f"{'executor':<9} {'workers':>7} {'round':>5} {'start s':>8} {'wall s':>7} {'log s/wall s':>12} "
          f"{'at once':>9} {'core share':>10}")


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def pressure() -> str:
    """The share of the last 10 s some runnable task waited for a CPU (Linux PSI): other work on the machine."""
    try:
        some = Path("/proc/pressure/cpu").read_text().split()[1]
    except (OSError, IndexError):
        return "n/a"
    return f"{some.removeprefix('avg10=')} % of the last 10 s"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rounds", type=int, default=2, help="interleaved rounds of 1 and 2 workers (median)")
    ap.add_argument("--skip-fleet", action="store_true")
    args = ap.parse_args()
    CACHE.mkdir(parents=True, exist_ok=True)
    long = long_recordings()
    fleet = [] if args.skip_fleet else fleet_recordings()
    print(f"load average before: {load()} ({os.cpu_count()} CPUs); CPU pressure: {pressure()}")
    log_s = 60.0 * len(long)
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        print(f"\ningest of {len(long)} x 60 s recordings ({log_s:.0f} log s)")
        print(HEADER)
        walls: dict[int, list[float]] = {1: [], 2: []}
        whole: dict[int, list[float]] = {1: [], 2: []}  # start-up and ingest: what one command would take
        hashes = {}
        for r in range(args.rounds):
            for w in (1, 2):
                start, run = on_ray(w, long, t / f"ray{w}-{r}")
                walls[w].append(run[0])
                whole[w].append(start + run[0])
                hashes[f"ray{w}-{r}"] = digest(t / f"ray{w}-{r}")
                shutil.rmtree(t / f"ray{w}-{r}")
                print(row("ray", w, str(r + 1), f"{start:.1f}", run, log_s), flush=True)
        # The same work on local processes, 1 and 2 at a time: how far two tasks at once can go on this machine
        # at all (two vCPUs need not give twice one), whatever the executor.
        # (Local(1) runs its tasks in this process, one after another.)
        local_walls: dict[int, list[float]] = {1: [], 2: []}
        local_hashes = []
        for r in range(args.rounds):
            for w in (1, 2):
                run = timed(long, t / "local", Local(w))
                local_walls[w].append(run[0])
                local_hashes.append(digest(t / "local"))
                shutil.rmtree(t / "local")
                print(row("local", w, str(r + 1), "-", run, log_s), flush=True)
        local = local_hashes[0]
        one, two = statistics.median(walls[1]), statistics.median(walls[2])
        lone, ltwo = statistics.median(local_walls[1]), statistics.median(local_walls[2])
        print(f"median wall: 1 worker {one:.1f} s, 2 workers {two:.1f} s; speed-up {one / two:.2f}x (target >= 1.7)")
        w1, w2 = statistics.median(whole[1]), statistics.median(whole[2])
        print(f"with each instance's start-up (a whole command that starts its own): 1 worker {w1:.1f} s, "
              f"2 workers {w2:.1f} s; speed-up {w1 / w2:.2f}x")
        print(f"local processes: 1 at a time {lone:.1f} s, 2 {ltwo:.1f} s; speed-up {lone / ltwo:.2f}x "
              f"(this machine's ceiling for two at once)")
        same = all(h == local for h in [*hashes.values(), *local_hashes])
        print(f"bytes: every Ray and local run {'identical to' if same else 'DIFFERS from'} the first local one "
              f"({len(local)} files from {_size(long) / 1e6:.1f} MB of recordings)")
        if fleet:
            print(f"\nfleet of {len(fleet)} x 5 s recordings ({DISTINCT} distinct walks)")
            print(HEADER)
            fleet_s = 5.0 * len(fleet)
            start, run = on_ray(2, fleet, t / "fleet-ray")
            print(row("ray", 2, "-", f"{start:.1f}", run, fleet_s), flush=True)
            shards = len(list((t / "fleet-ray" / "shards").iterdir()))
            print(f"  {len(fleet) / run[0]:.2f} recordings/s, {shards}/{len(fleet)} shards", flush=True)
            run = timed(fleet, t / "fleet-local", Local(2))
            print(row("local", 2, "-", "-", run, fleet_s))
            shards = len(list((t / "fleet-local" / "shards").iterdir()))
            print(f"  {len(fleet) / run[0]:.2f} recordings/s, {shards}/{len(fleet)} shards", flush=True)
            same = digest(t / "fleet-ray") == digest(t / "fleet-local")
            print(f"bytes: Ray fleet {'identical to' if same else 'DIFFERS from'} --executor local")
    print(f"\nload average after: {load()}; CPU pressure: {pressure()}")


def _size(paths) -> int:
    return sum(p.stat().st_size for p in paths if p.is_file())


if __name__ == "__main__":
    main()
