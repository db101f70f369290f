"""How much novel terrain is enough: PATERN⁺ adapted on one contiguous walk of L metres per novel terrain of an
environment (recorded off the scored route, after a 3 s standstill), for L = 1 … 32 m, with and without
label-balanced retraining. Per point: samples trained on, out-of-sample ranking accuracy and mean costs on fresh
labeled walks of the environment's terrains, and the closed-loop aligned % of the adapted model.

Run: python bench/adapt_budget.py --model out/demo/patern- --known out/demo/{concrete,grass,marble_rocks} \
        [--envs 2-D,3-D] [--metres 1,2,4,8,16,32] [--trials 2] [--png docs/adapt_budget.png] [--json FILE]
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np

from workbench.adapt.choices import BALANCE
from workbench.adapt.pipeline import AdaptConfig, adapt
from workbench.errors import WorkbenchError
from workbench.evaluate.closed_loop import LoopConfig, run_trial
from workbench.evaluate.deploy import off_route_walk
from workbench.evaluate.metrics import trial_metrics
from workbench.evaluate.reference import ReferenceConfig
from workbench.evaluate.run import hash_seed
from workbench.evaluate.suite import Suite, SuiteConfig, world_terrains
from workbench.evaluate.worlds import ENV_SCENARIOS, OPERATOR_TRUTH, build
from workbench.files import write_text


def point(suite: Suite, env: str, metres: float, balance: str, trials: int, world_seed: int) -> dict:
    world = build(env, world_seed, OPERATOR_TRUTH, 1.0, ReferenceConfig())
    novel = sorted(set(world.sim.world.terrains) - suite.known_terrains)
    walks = []
    for i, t in enumerate(novel):
        seed = 20000 + 100 * list(ENV_SCENARIOS).index(env) + i  # one walk per terrain; its first L metres
        rec = suite.work / "budget" / f"{t}-{world.lighting}-{seed}-{metres:g}m.mcap"
        meta = rec.with_suffix(".json")

        def make(t=t, seed=seed, rec=rec, meta=meta) -> None:
            w = off_route_walk(t, world.lighting, seed, rec, metres=metres, standstill_s=suite.cfg.standstill_s)
            write_text(meta, json.dumps(w) + "\n")
        suite.once(rec, {"budget": t, "m": metres, "seed": seed, "lighting": world.lighting}, make)
        walks.append(json.loads(meta.read_text()))
    truth = OPERATOR_TRUTH.restricted(suite.known_terrains | world_terrains())
    t0 = time.perf_counter()
    walked = {t: round(sum(w["walked_m"].get(t, 0.0) for w in walks), 2) for t in novel}
    try:
        plus, report = adapt(suite.model_path, suite.known, [w["recording"] for w in walks],
                             AdaptConfig(balance=balance), heldout=[str(p) for p in suite.heldout(world)], truth=truth)
    except WorkbenchError as e:  # e.g. a walk so short that no camera frame saw any of its patches
        return {"env": env, "world_seed": world_seed, "metres": metres, "balance": balance, "walked_m": walked,
                "n_novel_samples": 0, "n_train_extrapolated": 0, "clusters": [], "retrained": False,
                "rank_acc_before": None, "rank_acc_after": None, "cost_after": {}, "aligned_pct": None, "trials": 0,
                "adapt_s": round(time.perf_counter() - t0, 1), "error": str(e)}
    oos = report.metrics_out_of_sample
    assert oos is not None
    after = oos.after if oos.after is not None else oos.before
    aligned = []
    if plus is not None:
        for k in range(trials):
            trial = run_trial(world.course, plus, seed=hash_seed(0, k), cfg=suite.loop)
            aligned.append(trial_metrics(trial.path, world.reference_from(trial.start), world.sim.world, world.rank,
                                         trial.reached_goal, trial.duration_s, goal=world.goal).aligned_pct)
    ranked = [c for c in report.clusters if c.assigned_rank is not None]
    return {"env": env, "world_seed": world_seed, "metres": metres, "balance": balance,
            "walked_m": walked,
            "n_novel_samples": report.n_novel_samples, "n_train_extrapolated": sum(c.n_train or 0 for c in ranked),
            "clusters": [(c.name, c.n_samples, c.decision) for c in report.clusters], "retrained": plus is not None,
            "rank_acc_before": oos.before.rank_acc_vis, "rank_acc_after": after.rank_acc_vis,
            "cost_after": after.cost_by_terrain, "aligned_pct": float(np.mean(aligned)) if aligned else None,
            "trials": len(aligned), "adapt_s": round(time.perf_counter() - t0, 1)}


def table(points: list[dict]) -> str:
    head = f"{'env':<5} {'m':>4} {'balance':<8} {'novel':>5} {'trained':>7} {'acc before':>10} {'acc after':>9} " \
           f"{'aligned':>8}  mean cost after"
    rows = [head]
    for p in points:
        al = "-" if p["aligned_pct"] is None else f"{p['aligned_pct']:.1f}%"
        acc = "-" if p["rank_acc_after"] is None else f"{p['rank_acc_after']:.2f}"
        before = "-" if p["rank_acc_before"] is None else f"{p['rank_acc_before']:.2f}"
        costs = ", ".join(f"{t} {c:.3f}" for t, c in p["cost_after"].items())
        rows.append(f"{p['env']:<5} {p['metres']:>4g} {p['balance']:<8} {p['n_novel_samples']:>5} "
                    f"{p['n_train_extrapolated']:>7} {before:>10} {acc:>9} {al:>8}  {costs or p.get('error', '')}")
    return "\n".join(rows)


def plot(points: list[dict], png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for (env, bal) in sorted({(p["env"], p["balance"]) for p in points}):
        ps = [p for p in points if p["env"] == env and p["balance"] == bal]
        m = [p["metres"] for p in ps]
        style = "-o" if bal == "clusters" else "--s"
        acc = [np.nan if p["rank_acc_after"] is None else p["rank_acc_after"] for p in ps]  # no samples: a gap
        axes[0].plot(m, acc, style, label=f"{env} balance={bal}")
        axes[1].plot(m, [p["aligned_pct"] if p["aligned_pct"] is not None else np.nan for p in ps], style,
                     label=f"{env} balance={bal}")
    empty = sorted({p["metres"] for p in points if p["n_novel_samples"] == 0})
    for ax, title in zip(axes, ("out-of-sample ranking accuracy (after)", "closed-loop aligned %")):
        for m in empty:  # a walk so short that no camera frame saw any of its patches
            ax.axvline(m, color="grey", lw=0.8, ls=":")
            ax.annotate("no sample", (m, 0.5), xycoords=("data", "axes fraction"), rotation=90, fontsize=8,
                        color="grey", ha="right")
        ax.set_xscale("log", base=2)
        ax.set_xlabel("metres of contiguous novel terrain walked (per terrain)")
        ax.set_title(title)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    png.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png, dpi=110)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model")
    ap.add_argument("--known", nargs="+")
    ap.add_argument("--envs", default="2-D,3-D")
    ap.add_argument("--world-seed", type=int, default=0)
    ap.add_argument("--metres", default="1,2,4,8,16,32")
    ap.add_argument("--balance", default=",".join(BALANCE))
    ap.add_argument("--trials", type=int, default=2, help="closed-loop trials per point")
    ap.add_argument("--work", default="out/adapt-budget")
    ap.add_argument("--png", help="draw the curves here")
    ap.add_argument("--json", help="write every point here")
    ap.add_argument("--replot", metavar="JSON", help="only draw --png from the points of an earlier --json")
    args = ap.parse_args()
    if args.replot:
        points = json.loads(Path(args.replot).read_text())
        print(table(points))
        if args.png:
            plot(points, Path(args.png))
        return
    if not args.model or not args.known:
        ap.error("--model and --known are needed (unless --replot)")
    log = functools.partial(print, file=sys.stderr, flush=True)
    suite = Suite(Path(args.work), args.model, args.known, OPERATOR_TRUTH, SuiteConfig(), LoopConfig(), log)
    points = []
    for env in args.envs.split(","):
        for m in (float(x) for x in args.metres.split(",")):
            for bal in args.balance.split(","):
                p = point(suite, env, m, bal, args.trials, args.world_seed)
                log(json.dumps(p))
                points.append(p)
    print(table(points))
    if args.json:
        write_text(args.json, json.dumps(points, indent=1) + "\n")
    if args.png:
        plot(points, Path(args.png))
        print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
