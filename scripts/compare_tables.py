"""Compare two `workbench evaluate --json` results trial by trial, field by field: what a speed-up of the closed
loop must leave unchanged (issue 31). Exact equality of every per-trial value, or within `--tolerance` for the
floating-point ones; the summaries too.

Run: python scripts/compare_tables.py BEFORE.json AFTER.json [--tolerance T]
Exit status 0 when they agree, 1 (every difference listed) when not.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

SUMMARIES = ("hausdorff_m", "hausdorff_driven_to_ref_m", "hausdorff_ref_to_driven_m", "aligned_pct", "reached_goal",
             "path_length_m", "degenerate")


def same(a: object, b: object, tol: float) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or math.isclose(a, b, rel_tol=0.0, abs_tol=tol)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k], tol) for k in a)
    return a == b


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--tolerance", type=float, default=0.0, help="largest difference allowed in a float (default 0)")
    args = ap.parse_args()
    runs = [json.load(open(p)) for p in (args.before, args.after)]
    trials = [{(t["method"], t["env"], t["trial"]): t for t in r["per_trial"]} for r in runs]
    diffs = [f"trials only in one: {sorted(set(trials[0]) ^ set(trials[1]))}"] if trials[0].keys() != trials[1].keys() \
        else []
    fields = 0
    for key in sorted(set(trials[0]) & set(trials[1])):
        a, b = trials[0][key], trials[1][key]
        for f in sorted(set(a) | set(b)):
            fields += 1
            if not same(a.get(f), b.get(f), args.tolerance):
                diffs.append(f"{'/'.join(map(str, key))} {f}: {a.get(f)!r} -> {b.get(f)!r}")
    for s in SUMMARIES:
        if not same(runs[0].get(s), runs[1].get(s), args.tolerance):
            diffs.append(f"summary {s} differs")
    print("\n".join(diffs))
    walls = [r.get("provenance", {}).get("wall_s") for r in runs]
    print(f"{len(trials[0])} trials, {fields} per-trial fields compared: {len(diffs)} difference(s); "
          f"wall {walls[0]} s -> {walls[1]} s")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
