"""What an operator's label does to u_vis: on fresh recordings, the share of (mud, X) pairs that u_vis ranks mud below.

Run: python bench/label.py MODEL... [--seeds 61 62 63 71] [--duration 15]
e.g. python bench/label.py out/demo/patern- out/demo/patern+ out/demo/patern+labeled
Issue 12's bar: after `workbench label ... --cluster novel-4 --as marble_rocks`, mud below concrete and grass in
>= 95 % of the pairs, and level with marble rocks (about half the pairs either way).
Each seed simulates and ingests a fresh recording of each terrain (seeds no sample log or test uses).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

from workbench.cli import main as cli

TERRAINS = ("mud", "concrete", "grass", "marble_rocks")


def fresh(tmp: Path, seed: int, duration: float) -> dict[str, Path]:
    out = {}
    for t in TERRAINS:
        rec = tmp / f"{t}-{seed}.mcap"
        cli(["simulate", t, "--seed", str(seed), "--duration", str(duration), "--out", str(rec), "--quiet"])
        cli(["ingest", str(rec), "--terrain", t, "--out", str(tmp / f"{t}-{seed}"), "--quiet"])
        out[t] = tmp / f"{t}-{seed}"
    return out


def below(u: dict[str, np.ndarray], other: str) -> float:
    """Share of (mud, other) sample pairs with u_vis(mud) < u_vis(other)."""
    return float(np.mean(u["mud"][:, None] < u[other][None, :]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--seeds", nargs="+", type=int, default=[61, 62, 63, 71])
    ap.add_argument("--duration", type=float, default=15.0)
    args = ap.parse_args()
    from workbench.datasets import load as load_dataset
    from workbench.models import load

    models = {m: load(m) for m in args.models}
    print(f"{'seed':>4}  {'model':<28} {'mud<concrete':>12} {'mud<grass':>10} {'mud<marble':>10}  samples")
    with tempfile.TemporaryDirectory() as d:
        for seed in args.seeds:
            sets = {t: load_dataset(p) for t, p in fresh(Path(d), seed, args.duration).items()}
            for name, model in models.items():
                # View 0: ingest fills the valid views first, so it is always a real patch.
                u = {t: model.utility_vis(model.embed_patches(np.asarray(ds.patches[:, 0]))) for t, ds in sets.items()}
                n = "/".join(str(len(u[t])) for t in TERRAINS)
                print(f"{seed:>4}  {name:<28} {below(u, 'concrete'):>12.1%} {below(u, 'grass'):>10.1%} "
                      f"{below(u, 'marble_rocks'):>10.1%}  {n}")


if __name__ == "__main__":
    main()
