"""Fuzz the readers and loaders: seeded mutations of short logs (MCAP ROS2 and ROS1, ROS1 bag, ROS2 bag folders of
both storages), of a dataset and of a model (bench/fuzz_cases.py), each run in a worker process with a
deadline. Prints the cases run per target and their outcomes:

    ok         read (a damaged input may read with warnings: what could be recovered was)
    error      a WorkbenchError whose first line names the mutated file or folder (the one-line error a user sees)
    bad-error  a WorkbenchError that does not name it, or runs to several lines
    traceback  any other exception (a bug: the CLI would print a traceback)
    hang       no answer within --timeout seconds (the worker is killed and replaced)
    crash      the worker died (a segfault, or the memory limit's kill)

Run:   nice -n 10 python bench/fuzz.py [--cases 10000] [--targets mcap,bag,...] [--workers 2] [--seed 0]
One:   python bench/fuzz.py --target mcap --case 123 --show   (runs it here, with its traceback; --save DIR keeps it)
Done when: >= 10 000 cases per reader, 0 tracebacks, 0 hangs (ingest: fewer, see --ingest-cases)."""

from __future__ import annotations

import os

for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(var, "1")

import argparse
import multiprocessing as mp
import random
import resource
import shutil
import sys
import tempfile
import time
import traceback
from collections import Counter
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from fuzz_cases import make_seeds, mutate  # noqa: E402

RECORDINGS = ("mcap", "mcap-ros1", "bag", "ros2-sqlite3", "ros2-mcap")
TARGETS = (*RECORDINGS, "dataset", "model", "ingest")
CLASSES = ("ok", "error", "bad-error", "traceback", "hang", "crash")
MEMORY_LIMIT = 4 << 30  # bytes of address space a worker may add: a damaged length allocates, never the machine


def read_recording(path: Path) -> None:
    """What `inspect` and a reader's user do: open, the summary table, every message decoded. An MCAP: `inspect`
    (its summary only), then a reader's open (every chunk checked) and its messages; a bag or ROS2 folder, whose
    open is the same for both (and costs most of a case): `inspect --verify`, which reads every message."""
    from workbench.ros.inspect import format_inspect, inspect_recording
    from workbench.ros.reader import open_recording

    is_mcap = path.is_file() and path.suffix == ".mcap"
    format_inspect(inspect_recording(path, verify=not is_mcap))
    if is_mcap:
        with open_recording(path) as rec:
            for _ in rec.messages():
                pass


def load_dataset(path: Path, verify: bool) -> None:
    """`workbench info [--verify]` and a training run's first reads."""
    import numpy as np

    from workbench.datasets import describe, format_describe, load

    d = load(path, verify=verify)
    format_describe(describe(d))
    np.asarray(d.features)
    d.patches[np.arange(len(d))]


def load_model(path: Path) -> None:
    """`workbench info MODEL` and the planning cost of one patch."""
    import numpy as np

    from workbench.models import load
    from workbench.models.describe import describe_model, format_model

    model = load(path)
    format_model(describe_model(model, str(path)))
    model.cost(np.zeros((1, 64, 64, 3), np.uint8))


def ingest(path: Path, out: Path) -> None:
    from workbench.ingest.config import IngestConfig
    from workbench.ingest.pipeline import Labels, ingest_recording

    ingest_recording(path, out, IngestConfig(), Labels(terrain="grass"), "0")


def run_case(target: str, seed: int, index: int, seeds: dict[str, Path], work: Path,
             show: bool = False) -> tuple[str, str]:
    """(outcome class, detail) of one case; its inputs are made under `work`, which is emptied first. `show`:
    print a traceback's full text."""
    from workbench.errors import WorkbenchError

    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    rng = random.Random(f"{seed}:{target}:{index}")
    src = seeds[target]
    dst = work / src.name
    done = mutate(src, dst, rng, rehash=target == "dataset" and rng.random() < 0.5)
    try:
        if target in RECORDINGS:
            read_recording(dst)
        elif target == "dataset":
            load_dataset(dst, verify=rng.random() < 0.3)
        elif target == "model":
            load_model(dst)
        else:
            ingest(dst, work / "out")
    except WorkbenchError as e:
        first, *rest = str(e).split("\n")
        named = str(work) in first
        extra_ok = all(line.startswith("  topics present: ") for line in rest)  # the missing-role listing
        return ("error" if named and extra_ok else "bad-error"), f"{'; '.join(done)} -> {str(e)[:400]}"
    except Exception as e:  # noqa: BLE001 (the point: anything else is a bug)
        if show:
            traceback.print_exc()
        tb = traceback.extract_tb(e.__traceback__)
        ours = [f for f in tb if "/workbench/" in f.filename] or tb
        where = f"{Path(ours[-1].filename).name}:{ours[-1].lineno}" if ours else "?"
        return "traceback", f"{type(e).__name__} at {where}: {str(e)[:200]} ({'; '.join(done)})"
    return "ok", "; ".join(done)


def _worker(conn, seeds: dict[str, Path], work: Path) -> None:
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    used = int(open("/proc/self/statm").read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    resource.setrlimit(resource.RLIMIT_AS, (used + MEMORY_LIMIT, hard))
    try:
        while (job := conn.recv()) is not None:
            target, seed, index = job
            conn.send(run_case(target, seed, index, seeds, work))
    except (EOFError, OSError):  # the bench itself stopped
        pass


class Pool:
    """Worker processes, one case at a time each; a worker past its deadline is killed (a hang) and replaced."""

    def __init__(self, n: int, seeds: dict[str, Path], root: Path, timeout: float):
        self.seeds, self.root, self.timeout = seeds, root, timeout
        # workers forked by a fresh server: forked from this process, which may have run torch already (the
        # seeds' model, a test session), a worker could wait forever on a thread pool's lock copied mid-use
        self.ctx = mp.get_context("forkserver")
        self.slots = [self._start(i) for i in range(n)]

    def _start(self, i: int) -> list:
        parent, child = self.ctx.Pipe()
        p = self.ctx.Process(target=_worker, args=(child, self.seeds, self.root / f"w{i}"), daemon=True)
        p.start()
        return [p, parent, None, 0.0]  # process, pipe, job, when it was sent

    def run(self, jobs: list[tuple[str, int, int]], on_result) -> None:
        todo = list(reversed(jobs))
        while todo or any(s[2] is not None for s in self.slots):
            for i, slot in enumerate(self.slots):
                p, conn, job, sent = slot
                if job is None and todo:
                    slot[2], slot[3] = todo.pop(), time.monotonic()
                    conn.send(slot[2])
                    continue
                if job is None:
                    continue
                if conn.poll(0.002):
                    try:
                        on_result(job, *conn.recv())
                        slot[2] = None
                    except EOFError:
                        on_result(job, "crash", f"worker exit code {p.join(1) or p.exitcode}")
                        self.slots[i] = self._start(i)
                elif time.monotonic() - sent > self.timeout or not p.is_alive():
                    hang = p.is_alive()
                    p.kill()
                    p.join()
                    on_result(job, "hang" if hang else "crash",
                              f"no answer in {self.timeout:g} s" if hang else f"exit code {p.exitcode}")
                    self.slots[i] = self._start(i)

    def close(self) -> None:
        for p, conn, job, _ in self.slots:
            if job is None:
                conn.send(None)
                p.join(5)
            if p.is_alive():  # in a case still (the bench was interrupted)
                p.kill()
                p.join()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", type=int, default=10_000, help="cases per target (default 10000)")
    ap.add_argument("--ingest-cases", type=int, default=500, help="cases for ingest (a second each; default 500)")
    ap.add_argument("--targets", default=",".join(TARGETS), help=f"comma-separated, of {', '.join(TARGETS)}")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--first", type=int, default=0, help="the first case index (to run another slice)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--timeout", type=float, default=20.0, help="seconds a case may take before it is a hang")
    ap.add_argument("--seeds", help="folder for the seed inputs (made there once; default: a temporary folder)")
    ap.add_argument("--target", help="with --case: run one case here")
    ap.add_argument("--case", type=int)
    ap.add_argument("--show", action="store_true", help="with --case: print the traceback, if any")
    ap.add_argument("--save", help="with --case: keep the mutated input in this folder")
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="workbench-fuzz-", dir="/dev/shm" if os.path.isdir("/dev/shm") else None))
    try:
        seed_dir = Path(args.seeds) if args.seeds else tmp / "seeds"
        seed_dir.mkdir(parents=True, exist_ok=True)
        t0 = time.monotonic()
        seeds = make_seeds(seed_dir)
        print(f"seeds ready in {time.monotonic() - t0:.1f} s under {seed_dir}", flush=True)
        if args.case is not None:
            return _one(args, seeds, Path(args.save) if args.save else tmp / "case")
        targets = args.targets.split(",")
        cases = {t: args.ingest_cases if t == "ingest" else args.cases for t in targets}
        results = run(targets, cases, seeds, tmp, args.seed, args.first, args.workers, args.timeout)
        return report(results, targets)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _one(args: argparse.Namespace, seeds: dict[str, Path], work: Path) -> int:
    outcome, detail = run_case(args.target, args.seed, args.case, seeds, work, show=args.show)
    print(f"{args.target} case {args.case}: {outcome}: {detail}")
    return 0 if outcome in ("ok", "error") else 1


Results = dict[str, tuple[Counter, dict[str, list[str]], float]]  # target -> outcomes, examples, seconds


def run(targets: list[str], cases: dict[str, int], seeds: dict[str, Path], root: Path, seed: int = 0, first: int = 0,
        workers: int = 2, timeout: float = 20.0, quiet: bool = False) -> Results:
    """Cases `first` to `first + cases[target]` of each target; what came out of each, with the cases that are
    neither ok nor an error (a line each)."""
    results: Results = {}
    pool = Pool(workers, seeds, root, timeout)
    try:
        for target in targets:
            n = cases[target]
            counts: Counter = Counter()
            examples: dict[str, list[str]] = {}
            t0 = time.monotonic()

            def on_result(job, outcome, detail, counts=counts, examples=examples, n=n):
                counts[outcome] += 1
                if outcome not in ("ok", "error"):
                    examples.setdefault(outcome, []).append(f"case {job[2]}: {detail}")
                done = sum(counts.values())
                if done % 500 == 0 and not quiet:
                    print(f"  {job[0]}: {done}/{n} " + " ".join(f"{c} {counts[c]}" for c in CLASSES if counts[c]),
                          flush=True)

            pool.run([(target, seed, i) for i in range(first, first + n)], on_result)
            results[target] = (counts, examples, time.monotonic() - t0)
    finally:
        pool.close()
    return results


def report(results: Results, targets: list[str]) -> int:
    print(f"\n{'target':<14}{'cases':>7}" + "".join(f"{c:>11}" for c in CLASSES) + f"{'seconds':>9}")
    for target in targets:
        counts, _, seconds = results[target]
        print(f"{target:<14}{sum(counts.values()):>7}" + "".join(f"{counts[c]:>11}" for c in CLASSES)
              + f"{seconds:>9.0f}")
    bad = 0
    for target in targets:
        for outcome, lines in results[target][1].items():
            bad += len(lines)
            print(f"\n{target} {outcome} ({len(lines)}):")
            for line in lines[:20]:
                print(f"  {line}")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
