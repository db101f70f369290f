"""`evaluate`: argument parsing and output files around `evaluate.run.evaluate`."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

from ..errors import WorkbenchError
from ..evaluate.names import COST_BACKENDS, CROSS_WORLD, ENVS, MAX_ROUNDS, METHODS, SUPPLEMENT
from ..executors import EXECUTORS, make_executor
from ..files import check_out, probe_folder, write_text, writing
from .common import command, output_flags, progress_bar


def add_parsers(sub: argparse._SubParsersAction) -> None:
    e = command(sub, cmd_evaluate, help="closed-loop planning in the simulated worlds: the paper's Tables I and II")
    e.add_argument("--model", required=True, help="the PATERN⁻ model folder")
    e.add_argument("--known", nargs="+", required=True, metavar="DATASET",
                   help="the labeled known-terrain datasets it was trained on (for PATERN⁺ and the baselines)")
    e.add_argument("--env", action="append", metavar="ENV",
                   help=f"environment: {', '.join(ENVS)}, or 1/2/3 with --lighting (repeatable)")
    e.add_argument("--lighting", choices=("day", "night"), help="lighting for --env 2 or 3 (default day)")
    e.add_argument("--methods", default=",".join(METHODS), help=f"comma-separated, of {', '.join(METHODS)}")
    e.add_argument("--trials", type=int, help="trials per method and environment (default 5; --quick: 1)")
    e.add_argument("--paper-tables", action="store_true", help="every environment and method: the full tables")
    e.add_argument("--quick", action="store_true",
                   help="reduced run for CI: 1 trial, shorter routes (each still meeting every terrain of its world), "
                        "shorter labeled walks; training and adaptation as in the full run")
    e.add_argument("--trail", action="store_true",
                   help="the paper's long trail deployment (Q3): PATERN⁺, PATERN⁻ and Geometric-Only each walk a "
                        "procedural trail closed loop; interventions, alignment, distance, wall time")
    e.add_argument("--length-km", type=float, metavar="L",
                   help="--trail: the trail's length (default 4.8 km, the paper's 3 miles; --quick: 0.3, at most 0.5)")
    e.add_argument("--trail-seed", type=int, default=0, help="--trail: which trail (default 0)")
    e.add_argument("--work", default="out/evaluate-work",
                   help="folder for the recordings, datasets and models evaluation builds (reused when unchanged)")
    e.add_argument("--json", help="write the summary, every trial and the provenance as JSON")
    e.add_argument("--csv", help="write one row per trial as CSV")
    e.add_argument("--rrd", help="log every trial (frames, cost maps, plans, reference) to a rerun .rrd file; "
                   "--trail: the whole trail top-down with each method's path and interventions, and frames")
    e.add_argument("--seed", type=int, default=0, help="trial seeds derive from it")
    e.add_argument("--world-seed", type=int, default=0,
                   help="the worlds' layout detail and textures (default 0); PATERN⁺ adapts in the world scored")
    e.add_argument("--adapt-world-seed", type=int, metavar="SEED",
                   help="also score PATERN⁺ adapted on deployments in the world of this seed (its own row)")
    e.add_argument("--ablations", action="store_true",
                   help="also score PATERN⁺ with each deviation from the paper undone: rule=paper, no feature "
                        "guard, no keep_familiar, no f_pro jitter (a row each)")
    e.add_argument("--supplement", type=float, metavar="SECONDS",
                   help="also score PATERN⁺ adapted on its deployments plus, per novel terrain of each environment, "
                        "one unlabelled walk this long recorded away from the scored route (the paper's "
                        "supplementary data; its own row, PATERN⁺ (deployments + SECONDS s))")
    e.add_argument("--rounds", type=int, metavar="K",
                   help=f"adaptation rounds (1-{MAX_ROUNDS}; default 1): round k's PATERN⁺ is deployed, its runs "
                        "recorded, and round k+1 adapts on every deployment so far (a row each; a round whose "
                        "deployments hold nothing novel to it ends the rounds: later rows repeat it)")
    e.add_argument("--cost-backend", choices=COST_BACKENDS, default="torch",
                   help="the learned methods' cost maps in the scored trials: torch (default, the model) or onnx "
                        "(each model exported with `workbench export` to WORK/exports/ and run in onnxruntime)")
    e.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="where the trials run: local (this machine; default) or ray (a Ray task per trial, on a "
                        "local Ray instance or the cluster at --address; pip install 'workbench[ray]')")
    e.add_argument("--jobs", type=int, default=1,
                   help="trials at once: local worker processes (default 1: one after another, in this process), "
                        "or the CPUs of the local Ray instance")
    e.add_argument("--address", metavar="HOST:PORT", help="--executor ray: the Ray cluster's head (its GCS port)")
    output_flags(e, force="overwrite --json, --csv and --rrd", quiet="no progress")


def _check_work(work: str) -> None:
    """--work is a folder, or made where one can be: refused now, not when the first recording is written."""
    if Path(work).exists() and not Path(work).is_dir():
        raise WorkbenchError("--work must be a folder (or absent), not a file", work)
    probe_folder(Path(work), made=True)


def _envs(args: argparse.Namespace) -> list[str]:
    from ..evaluate.worlds import env_key

    if args.paper_tables or not args.env:
        if args.env and args.paper_tables:
            raise WorkbenchError("--paper-tables runs every environment; drop --env")
        if args.lighting:
            raise WorkbenchError(f"--lighting {args.lighting} applies to --env 2 or 3; give --env too")
        return list(ENVS)
    keys = [env_key(e, args.lighting) for e in args.env]
    return list(dict.fromkeys(keys))


def cmd_evaluate(args: argparse.Namespace) -> int:
    """Drive each method closed loop (camera frame -> BEV cost map -> DWA plan -> step) in the simulated evaluation
    worlds and score it against the human reference path: mean Hausdorff distance (Table I) and preference-aligned
    percentage (Table II)."""
    from ..evaluate.run import EvaluateConfig, cells, evaluate, quick
    from ..evaluate.tables import format_adaptations, format_tables, summary, to_csv

    if args.trail:
        return _cmd_trail(args)
    if args.length_km is not None or args.trail_seed != 0:
        raise WorkbenchError("--length-km and --trail-seed are for --trail")
    envs = _envs(args)
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    bad = [m for m in methods if m not in METHODS]
    if bad or not methods:
        raise WorkbenchError(f"unknown method(s) {', '.join(bad) or '(none given)'}; choose from {', '.join(METHODS)}")
    if args.paper_tables and args.methods != ",".join(METHODS):
        raise WorkbenchError("--paper-tables runs every method; drop --methods")
    if (args.ablations or args.adapt_world_seed is not None or args.supplement is not None or args.rounds) \
            and "patern+" not in methods:
        raise WorkbenchError("--ablations, --adapt-world-seed, --supplement and --rounds add PATERN⁺ rows; include "
                             "patern+ in --methods")
    if args.supplement is not None and not 0 < args.supplement <= 600:
        raise WorkbenchError(f"--supplement must be 0-600 s, not {args.supplement:g}")
    if not cells(envs, methods):
        raise WorkbenchError("nothing to run: PATERN⁺ is not evaluated in environment 1 (nothing there is novel)")
    for opt, suffix in (("json", ".json"), ("csv", ".csv"), ("rrd", ".rrd")):
        path = getattr(args, opt)
        if path:
            check_out(Path(path), args.force, file=True)
            if not path.endswith(suffix):
                raise WorkbenchError(f"--{opt} needs a file name ending in {suffix}", path)
    for p in [args.model, *args.known]:
        if not Path(p).exists():
            raise WorkbenchError("no such model or dataset", p)
    if args.trials is not None and args.trials < 1:
        raise WorkbenchError(f"--trials must be at least 1, not {args.trials}")
    if args.world_seed < 0 or (args.adapt_world_seed is not None and args.adapt_world_seed < 0):
        raise WorkbenchError("--world-seed and --adapt-world-seed must be non-negative")
    if args.adapt_world_seed == args.world_seed:
        raise WorkbenchError(f"--adapt-world-seed {args.adapt_world_seed} is the world evaluated (--world-seed); "
                             "give another")
    _check_work(args.work)
    cfg = EvaluateConfig(seed=args.seed, world_seed=args.world_seed, adapt_world_seed=args.adapt_world_seed,
                         ablations=args.ablations, cost_backend=args.cost_backend)
    cfg = quick(cfg) if args.quick else cfg
    if args.rounds is not None:
        cfg = replace(cfg, rounds=args.rounds)
    if args.supplement is not None:
        cfg = replace(cfg, suite=replace(cfg.suite, supplement_s=args.supplement))
    if args.trials is not None:
        cfg = replace(cfg, trials=args.trials)
    cfg.validate()
    if args.jobs < 1:
        raise WorkbenchError(f"--jobs must be at least 1, not {args.jobs}")
    executor = make_executor(args.executor, args.jobs, args.address)
    if args.rrd and (args.executor != "local" or args.jobs > 1):
        raise WorkbenchError("--rrd logs every step from this process: give it with --executor local --jobs 1")
    recorder = None
    if args.rrd:
        from ..viz.trials import TrialRecorder

        recorder = TrialRecorder(args.rrd)
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    bar = progress_bar(args.quiet, 1, "trials", "evaluate")

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.total = total
            bar.update(done - bar.n)
        elif log is not None:
            log(f"trial {done}/{total}")
    try:
        with writing(args.work):
            results, provenance = evaluate(envs, methods, args.model, args.known, Path(args.work), cfg, log=log,
                                           progress=progress, recorder=recorder, executor=executor)
    except BaseException:
        if recorder is not None:
            recorder.abort()  # no half-written review of a run that did not finish
        raise
    finally:
        if bar is not None:
            bar.close()
        getattr(executor, "close", lambda: None)()  # a Ray instance this command started
    if recorder is not None:
        recorder.close()
    s = summary(results)
    names = {CROSS_WORLD: f"PATERN⁺ adapted in world {args.adapt_world_seed}"}
    if (args.rounds or 1) > 1:
        names["patern+"] = "PATERN⁺ round 1"
    if args.supplement is not None:  # both rows say which data they adapted on
        names.update({"patern+": "PATERN⁺ (deployments)", SUPPLEMENT: f"PATERN⁺ (deployments + {args.supplement:g} s)"})
    print(format_tables(s, quick=args.quick, names=names))
    adaptations = format_adaptations(provenance["models"])
    if adaptations:
        print("What each PATERN⁺ adapted on and how well it ranks (u_vis pairs ranked as the operator would)")
        print(adaptations)
    if log is not None:
        log(f"{sum(len(v) for v in results.trials.values())} trials in {provenance['wall_s']:.0f} s "
            f"(recordings, datasets and models in {args.work})")
    if args.json:
        trials = [{"method": m, "env": e, "trial": k, **vars(t)} for (m, e) in results.cells()
                  for k, t in enumerate(results.trials[(m, e)])]
        write_text(args.json, json.dumps({**s, "per_trial": trials, "quick": args.quick, "provenance": provenance},
                                     indent=1, default=str, allow_nan=False) + "\n")
    if args.csv:
        write_text(args.csv, to_csv(results))
    for opt in ("json", "csv", "rrd"):
        if getattr(args, opt):
            print(f"wrote {getattr(args, opt)}")
    return 0


def _cmd_trail(args: argparse.Namespace) -> int:
    """`evaluate --trail`: every trail method on the same trail, a table, and the JSON."""
    from ..evaluate.trail_run import TRAIL_METHODS, TrailEvalConfig, evaluate_trail, format_trail, quick
    from ..sim.trail import Trail, TrailConfig

    for opt in ("paper_tables", "ablations", "env", "lighting", "csv", "trials", "adapt_world_seed", "supplement",
                "rounds"):
        if getattr(args, opt) not in (None, False):
            raise WorkbenchError(f"--{opt.replace('_', '-')} is not for --trail")
    if args.world_seed != 0:
        raise WorkbenchError("--world-seed is not for --trail; --trail-seed picks the trail")
    methods = list(TRAIL_METHODS) if args.methods == ",".join(METHODS) else \
        [m.strip() for m in args.methods.split(",") if m.strip()]
    bad = [m for m in methods if m not in TRAIL_METHODS]
    if bad or not methods:
        raise WorkbenchError(f"--trail runs {', '.join(TRAIL_METHODS)}; not {', '.join(bad) or '(none given)'}")
    if args.length_km is not None and not 0.01 <= args.length_km <= 100:
        raise WorkbenchError(f"--length-km must be 0.01-100, not {args.length_km:g}")
    if args.trail_seed < 0 or args.seed < 0:
        raise WorkbenchError("--trail-seed and --seed must be non-negative")
    for opt, suffix in (("json", ".json"), ("rrd", ".rrd")):
        path = getattr(args, opt)
        if path:
            check_out(Path(path), args.force, file=True)
            if not path.endswith(suffix):
                raise WorkbenchError(f"--{opt} needs a file name ending in {suffix}", path)
    for p in [args.model, *args.known]:
        if not Path(p).exists():
            raise WorkbenchError("no such model or dataset", p)
    _check_work(args.work)
    if args.executor != "local" or args.jobs < 1:
        raise WorkbenchError("--trail runs on --executor local, --jobs 1 or more (a method per process)")
    km = 4.8 if args.length_km is None else args.length_km
    cfg = TrailEvalConfig(trail=TrailConfig(length_m=km * 1000.0, seed=args.trail_seed), seed=args.seed,
                          cost_backend=args.cost_backend)
    if args.quick:
        cfg = quick(cfg, args.length_km)
    cfg.validate()
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    every = 0
    if args.rrd:
        from ..viz.trail_log import FRAME_EVERY, write_trail_rrd

        every = FRAME_EVERY
    with writing(args.work):
        result = evaluate_trail(methods, args.model, args.known, Path(args.work), cfg, jobs=args.jobs, log=log,
                                frames_every=every)
    paths = {r["method"]: r.pop("_path", None) for r in result["methods"]}
    frames = {r["method"]: r.pop("_frames", []) for r in result["methods"]}
    result["quick"] = bool(args.quick)
    print(format_trail(result, quick=args.quick), end="")
    if log is not None:
        log(f"the trail in {result['provenance']['wall_s']:.0f} s (recordings and models in {args.work})")
    if args.json:
        write_text(args.json, json.dumps(result, indent=1, default=str, allow_nan=False) + "\n")
        print(f"wrote {args.json}")
    if args.rrd:
        size = write_trail_rrd(args.rrd, Trail(cfg.trail), result["methods"], paths, frames)
        print(f"wrote {args.rrd} ({size / 2**20:.1f} MiB: every {every}th step's frames)")
    return 0
