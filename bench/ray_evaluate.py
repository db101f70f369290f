"""Benchmark `evaluate --executor ray` across machines: the same closed-loop trials with `--executor local --jobs 1`
and on a Ray cluster of 1 and of 2 nodes, the cluster started as a user starts machines (tests/ray_nodes.py:
`ray start --head --num-cpus 1`, then `ray start --address HEAD --num-cpus 1` as the second node; each node its own
raylet, object store and worker processes, on this host). Prints each run's wall time, the 2-vs-1 ratio, and
checks that every run's results are the local run's (scripts/compare_tables.py: every trial's every field and the
summaries, exactly).

Run: python bench/ray_evaluate.py [--rounds 2] [--trials 6] [--model M --known D...]
     (target: 2 nodes >= 1.7x faster than 1, every result identical; default model and datasets: `make demo`'s)

The trials: Geometric-Only and PATERN⁻ in environments 2-D and 3-D, --trials each, full routes (PATERN⁺ is left
out: it adapts in the command's own process before any trial, which no executor shares out). Each `evaluate` is
timed whole, as a user waits for it (its interpreter and imports, the inputs, worlds and models prepared in its
process, then the trials), and its trials' part apart (`provenance.trials_s`: on Ray, the worlds and models put in
the object store, what is left of the workers' start, which began beside the preparation, and the trials). A Ray
task runs on one thread; `--executor local --jobs 1` runs its trials in the command's process with torch and
OpenCV on every core, so one Ray node is slower than it. Starting and stopping the Ray nodes is outside
the timed part: a cluster's nodes are running before a command joins them. The arms alternate (local, 1 node,
2 nodes, then backwards); the work folder's labeled walks are made by an untimed first run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ray_scaling import load, pressure

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the tests' Ray nodes, beside workbench
from tests.ray_nodes import Nodes  # noqa: E402

CACHE = ROOT / "out" / "bench-cache" / "ray-evaluate"
DEMO = ROOT / "out" / "demo"
KNOWN = ("concrete", "grass", "marble_rocks")
ARMS = ("local", "ray-1", "ray-2")  # --executor local --jobs 1; a Ray cluster of 1 node; of 2 nodes


def evaluate(args: argparse.Namespace, json_out: Path, extra: list[str]) -> tuple[float, dict]:
    """(the command's wall s, its JSON) of one `workbench evaluate` run, as a user runs it."""
    cmd = [sys.executable, "-m", "workbench", "evaluate", "--model", args.model, "--known", *args.known,
           "--methods", "geometric,patern-", "--env", "2-D", "--env", "3-D", "--trials", str(args.trials),
           "--work", str(CACHE / "work"), "--json", str(json_out), "--force", "--quiet", *extra]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    t0 = time.perf_counter()
    res = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    if res.returncode != 0:
        raise SystemExit(f"evaluate failed ({' '.join(cmd)}):\n{res.stderr[-3000:]}")
    return wall, json.loads(json_out.read_text())


def compare(a: Path, b: Path) -> tuple[bool, str]:
    """scripts/compare_tables.py's verdict on two runs: (identical, its summary line)."""
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "compare_tables.py"), str(a), str(b)],
                         capture_output=True, text=True)
    return res.returncode == 0, res.stdout.strip().splitlines()[-1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=2, help="rounds of the three arms, alternating order (median)")
    ap.add_argument("--trials", type=int, default=6, help="trials per method and environment (default 6: 24)")
    ap.add_argument("--model", default=str(DEMO / "patern-"), help="the PATERN⁻ model (default make demo's)")
    ap.add_argument("--known", nargs="+", default=[str(DEMO / k) for k in KNOWN], help="its known datasets")
    args = ap.parse_args()
    missing = [p for p in [args.model, *args.known] if not Path(p).exists()]
    if missing:
        raise SystemExit(f"no such model or dataset: {', '.join(missing)} (run `make demo`, or give --model, --known)")
    CACHE.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, Nodes() as nodes:
        t = Path(tmp)
        evaluate(args, t / "warm.json", [])  # untimed: the work folder's walks, the page cache
        t0 = time.perf_counter()
        nodes.start()
        head_s = time.perf_counter() - t0
        second = None
        print(f"Ray head at {nodes.address} started in {head_s:.1f} s (untimed); load average {load()} "
              f"({os.cpu_count()} CPUs); CPU pressure: {pressure()}")
        print(f"{'arm':<8} {'round':>5} {'wall s':>7} {'trials s':>8}  {'load (1, 5, 15 min)':<20} "
              f"{'CPU pressure (10 s)':>8}  result vs local")
        walls: dict[str, list[float]] = {a: [] for a in ARMS}
        trials: dict[str, list[float]] = {a: [] for a in ARMS}
        reference: Path | None = None
        same_all = True
        for r in range(args.rounds):
            for arm in ARMS if r % 2 == 0 else reversed(ARMS):
                if arm == "ray-2" and second is None:
                    t0 = time.perf_counter()
                    second = nodes.start()
                    print(f"  (second node started in {time.perf_counter() - t0:.1f} s, untimed)", flush=True)
                elif arm == "ray-1" and second is not None:
                    nodes.stop(second)
                    second = None
                extra = ["--executor", "local", "--jobs", "1"] if arm == "local" else \
                    ["--executor", "ray", "--address", nodes.address]
                out = t / f"{arm}-{r}.json"
                wall, js = evaluate(args, out, extra)
                reference = reference or out  # round 1 starts with the local run: every other is compared with it
                verdict = "(the reference)"
                if out != reference:
                    same, line = compare(reference, out)
                    same_all &= same
                    verdict = f"{'identical' if same else 'DIFFERS'}: {line}"
                walls[arm].append(wall)
                trials[arm].append(js["provenance"]["trials_s"])
                print(f"{arm:<8} {r + 1:>5} {wall:7.1f} {js['provenance']['trials_s']:8.1f}  {load():<20} "
                      f"{pressure().split()[0]:>6} % {verdict}", flush=True)
        n = len(js["per_trial"])
        print(f"\n{n} trials (geometric, patern- x 2-D, 3-D x {args.trials}); medians of {args.rounds} round(s)")
        for what, runs in (("whole command", walls), ("trials' part ", trials)):
            med = {a: statistics.median(runs[a]) for a in ARMS}
            # The 1- and 2-node runs of a round are back to back: their ratio, round by round, is the least moved
            # by the neighbours' load drifting over the whole benchmark.
            paired = [one / two for one, two in zip(runs["ray-1"], runs["ray-2"])]
            print(f"{what}: local --jobs 1 {med['local']:.1f} s, Ray 1 node {med['ray-1']:.1f} s, 2 nodes "
                  f"{med['ray-2']:.1f} s; 2 nodes vs 1: {med['ray-1'] / med['ray-2']:.2f}x of the medians, "
                  f"{statistics.median(paired):.2f}x the median of each round's "
                  f"({', '.join(f'{p:.2f}' for p in paired)}) (target >= 1.7)")
        print(f"results: every Ray run {'identical to' if same_all else 'DIFFERS from'} --executor local's "
              f"(scripts/compare_tables.py)")
    print(f"load average after: {load()}; CPU pressure: {pressure()}")


if __name__ == "__main__":
    main()
