"""One sentence on what a tables JSON (`evaluate --json`) shows about PATERN⁺: the demo's closing line."""

from __future__ import annotations

import json
import sys

from workbench.evaluate.names import ENVS, ROW_NAMES


def sentence(tables: dict) -> str:
    """Where PATERN⁺ is the most preference-aligned of the rows run, and how it compares with PATERN⁻."""
    aligned = tables["aligned_pct"]
    plus, minus = aligned.get("patern+", {}), aligned.get("patern-", {})
    envs = [e for e in ENVS if e in plus]
    if not envs:
        return "PATERN⁺ was not run."
    degenerate = tables.get("degenerate", {})
    best = [e for e in envs if all(plus[e] >= v.get(e, -1) for m, v in aligned.items()
                                   if m != "patern+" and e not in degenerate.get(m, []))]
    beat = [e for e in envs if e in minus and plus[e] > minus[e]]
    parts = [f"PATERN⁺ is the most preference-aligned method in {len(best)} of the {len(envs)} environments it runs "
             f"in ({', '.join(best) or 'none'})",
             f"more aligned than PATERN⁻ in {len(beat)} ({', '.join(beat) or 'none'})"]
    worse = [f"{e}: {ROW_NAMES[m]} {v[e]:.0f}% vs {plus[e]:.0f}%" for e in envs if e not in best
             for m, v in aligned.items() if m != "patern+" and v.get(e, -1) > plus[e]][:3]
    tail = f"; behind in {'; '.join(worse)}" if worse else ""
    return f"{parts[0]}, and {parts[1]}{tail} (trials per cell: {tables.get('trials')})."


if __name__ == "__main__":
    with open(sys.argv[1], encoding="utf-8") as f:
        print(sentence(json.load(f)))
