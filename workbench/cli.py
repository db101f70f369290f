"""The `workbench` command: a thin argparse layer over the package's plain functions."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

from . import __version__
from .cliutil import check_out, progress_bar, write_atomic
from .errors import WorkbenchError


def cmd_simulate(args: argparse.Namespace) -> int:
    from .sim.scenarios import SCENARIOS
    from .sim.simulate import SimConfig, plan, simulate

    if args.list:
        width = max(map(len, SCENARIOS))
        for name, sc in SCENARIOS.items():
            print(f"{name:<{width}}  {sc.description}")
        return 0
    if not args.scenario or not args.out:
        raise WorkbenchError("simulate needs SCENARIO and --out PATH (or --list)")
    out = Path(args.out)
    check_out(out, args.force, file=True)
    fmt = args.format or ("bag" if out.suffix == ".bag" else "mcap")
    if (fmt == "bag") != (out.suffix == ".bag") or out.suffix not in (".bag", ".mcap"):
        # Readers go by the suffix: a bag named .mcap (or the reverse) could not be read back.
        raise WorkbenchError(f"a {fmt} recording needs the suffix {'.bag' if fmt == 'bag' else '.mcap'}", out)
    config = SimConfig(args.scenario)
    if args.config:
        from .config import from_dict, load_toml

        try:
            config = from_dict(SimConfig, load_toml(args.config), config)
        except ValueError as e:
            raise WorkbenchError(str(e), args.config) from None
    overrides = {"scenario": args.scenario, "format": fmt}
    if args.seed is not None:  # flags win over the --config file, which wins over the defaults
        overrides["seed"] = args.seed
    if args.lighting is not None:
        overrides["lighting"] = args.lighting
    if args.duration is not None:
        overrides["duration"] = args.duration
    if args.shadows:
        overrides["shadows"] = True
    if args.jpeg_quality is not None:
        if not 1 <= args.jpeg_quality <= 100:
            raise WorkbenchError(f"--jpeg-quality must be 1-100, not {args.jpeg_quality}")
        overrides["rig"] = dataclasses.replace(config.rig, jpeg_quality=args.jpeg_quality)
    config = dataclasses.replace(config, **overrides)
    try:
        sim = plan(config)
    except ValueError as e:
        raise WorkbenchError(str(e)) from None
    bar = progress_bar(args.quiet, sim.duration, "sim s", f"simulate {config.scenario}")

    def progress(frac: float) -> None:
        if bar is not None:
            bar.update(frac * sim.duration - bar.n)

    try:
        simulate(config, out, progress=progress, sim=sim)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(f"wrote {out} ({out.stat().st_size / 1e6:.1f} MB, {config.format}, {config.scenario}, "
              f"{config.lighting}, seed {config.seed})")
    return 0


def cmd_inspect(args: argparse.Namespace) -> int:
    from .ros.inspect import format_inspect, format_summary, inspect_recording

    infos = [inspect_recording(path) for path in args.recordings]
    if args.json:
        print(json.dumps(infos[0] if len(infos) == 1 else infos, indent=2, default=str))
    elif len(infos) == 1:
        print(format_inspect(infos[0]))
    else:
        print(format_summary(infos))
    damaged = False
    for info in infos:
        for w in info["warnings"]:
            print(f"workbench inspect: warning: {info['path']}: {w}", file=sys.stderr)
            # A damaged recording is shown as far as it could be read; the exit status says it is damaged.
            damaged |= w.startswith("truncated")
    return 1 if damaged else 0


def cmd_ingest(args: argparse.Namespace) -> int:
    from .config import from_dict, load_toml
    from .ingest.config import IngestConfig
    from .ingest.labels import check_terrain_name, read_label_ranges
    from .ingest.pipeline import Labels, ingest
    from .ros.reader import open_recording

    if args.terrain is not None and args.labels:
        raise WorkbenchError("give --terrain or --labels, not both")
    config = IngestConfig()
    if args.topics:
        try:
            config = from_dict(IngestConfig, load_toml(args.topics))
        except ValueError as e:
            raise WorkbenchError(str(e), args.topics) from None
    if args.jobs < 1:
        raise WorkbenchError(f"--jobs must be at least 1, not {args.jobs}")
    if args.terrain is not None:
        labels = Labels(terrain=check_terrain_name(args.terrain))
    elif args.labels:
        labels = Labels(ranges=tuple(read_label_ranges(args.labels)), path=args.labels)
    else:
        labels = Labels()
    check_out(Path(args.out), args.force)
    total = 0.0
    for path in args.recordings:  # fail fast on unreadable inputs, and size the progress bar in log seconds
        rec = open_recording(path)
        total += (rec.end_ns - rec.start_ns) / 1e9 if rec.start_ns is not None else 0.0
    bar = progress_bar(args.quiet, total, "log s", "ingest")

    def on_shard(rep) -> None:
        if not args.quiet:
            per = ", ".join(f"{k or 'unlabeled'} {v}" for k, v in rep.per_terrain.items())
            msg = f"  {rep.path}: {rep.n_samples} samples ({per})"
            (bar.write if bar is not None else print)(msg)
        for w in rep.warnings:  # even with --quiet: a warning says the data is not what the log promised
            msg = f"workbench ingest: warning: {rep.path}: {w}"
            bar.write(msg, file=sys.stderr) if bar is not None else print(msg, file=sys.stderr)

    def progress(stage: str, frac: float) -> None:
        if bar is not None:
            bar.update(frac * total - bar.n)

    try:
        reports = ingest(args.recordings, args.out, config, labels, jobs=args.jobs, force=args.force,
                         on_shard=on_shard, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        per: dict[str | None, int] = {}
        dropped: dict[str, int] = {}
        for rep in reports:
            for k, v in rep.per_terrain.items():
                per[k] = per.get(k, 0) + v
            for k, v in rep.dropped.items():
                dropped[k] = dropped.get(k, 0) + v
        n = sum(r.n_samples for r in reports)
        print(f"wrote {args.out}: {n} samples from {len(reports)} recordings ({sum(r.seconds for r in reports):.1f} s of log)")
        for k, v in sorted(per.items(), key=lambda kv: (kv[0] is None, kv[0] or "")):
            print(f"  {k or 'unlabeled':<20} {v:6d}")
        if dropped:
            print("  dropped poses: " + "; ".join(f"{k}: {v}" for k, v in sorted(dropped.items())))
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    path = Path(args.path)
    if not path.exists():
        raise WorkbenchError("no such dataset or model", path)
    if path.is_file():
        raise WorkbenchError("a file, not a dataset or model folder (for a recording, use `workbench inspect`)", path)
    if (path / "model.json").is_file():
        from .models import load as load_model
        from .models.describe import describe_model, format_model

        d = describe_model(load_model(args.path), args.path)
        print(json.dumps(d, indent=2, default=str) if args.json else format_model(d))
        return 0
    from .datasets import load
    from .datasets.info import describe, format_describe

    d = describe(load(args.path))
    print(json.dumps(d, indent=2, default=str) if args.json else format_describe(d))
    return 0


def cmd_train(args: argparse.Namespace) -> int:
    from .models.preferences import read_preferences
    from .models.train_cli import train_from_datasets

    prefs = read_preferences(args.preferences)
    out = Path(args.out)
    check_out(out, args.force)
    if args.epochs is not None and args.epochs < 1:
        raise WorkbenchError(f"--epochs must be at least 1, not {args.epochs}")
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    model = train_from_datasets(args.datasets, prefs, args.preferences, seed=args.seed, epochs=args.epochs, log=log)
    model.save(out, force=args.force)
    if not args.quiet:
        print(f"wrote {out}")
        for k, v in model.meta["metrics"].items():
            print(f"  {k:<18} {v:.4f}" if isinstance(v, float) else f"  {k:<18} {v}")
    return 0


def cmd_adapt(args: argparse.Namespace) -> int:
    from .adapt.pipeline import AdaptConfig, adapt
    from .adapt.report import format_report
    from .models.preferences import read_preferences

    if not args.out and not args.dry_run:
        raise WorkbenchError("adapt needs --out MODEL_PLUS (or --dry-run)")
    if args.heldout and not args.truth:
        raise WorkbenchError("--heldout needs --truth PREFS.toml, the true ranking of the held-out terrains")
    if args.truth and not args.heldout:
        raise WorkbenchError("--truth goes with --heldout DATASET... (the labeled data it ranks)")
    truth = read_preferences(args.truth) if args.truth else None
    out = Path(args.out) if args.out else None
    if out is not None:
        check_out(out, args.force)
    if args.report:
        check_out(Path(args.report), True)
    log = None if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    cfg = AdaptConfig(mu=args.threshold, seed=args.seed, rule=args.rule, feature_guard=not args.no_feature_guard,
                      keep_familiar=not args.no_keep_familiar)
    plus, report = adapt(args.model, args.known, args.novel, cfg, log=log, retrain=not args.dry_run,
                         heldout=args.heldout, truth=truth)
    print(format_report(report))
    if args.dry_run:
        print("dry run: decisions only, no model written")
    elif plus is None:
        if not report["clusters"]:
            print("nothing novel: the model already covers these logs; no model written")
        else:
            print("no cluster could be extrapolated; no model written")
        if args.force:
            from .models import load as load_model

            load_model(args.model).save(out, force=True)
            print(f"wrote {out} (unchanged, --force)")
    else:
        plus.save(out, force=args.force)
        print(f"wrote {out} (PATERN⁺)")
    if args.report:
        write_atomic(args.report, json.dumps(report, indent=1, default=str, allow_nan=False) + "\n")
    return 0


def cmd_review(args: argparse.Namespace) -> int:
    from .viz.review import ReviewConfig, review_recording

    if bool(args.out) == bool(args.spawn):
        raise WorkbenchError("review needs --out FILE.rrd or --spawn (one of them)")
    source = Path(args.source)
    if not source.exists():
        raise WorkbenchError("no such recording or dataset", source)
    out = Path(args.out) if args.out else None
    if out is not None:
        check_out(out, args.force, file=True)
        if out.suffix != ".rrd":
            raise WorkbenchError("a review is written as a rerun .rrd file; give a name ending in .rrd", out)
    models = [args.model] + ([args.compare] if args.compare else [])
    bar = progress_bar(args.quiet, 1.0, "", "review")
    progress = (lambda f: bar.update(f - bar.n)) if bar is not None else None
    try:
        if (source / "info.json").is_file():
            from .viz.dataset_review import review_dataset

            s = review_dataset(str(source), models, out, known_paths=args.known, spawn=args.spawn)
        else:
            s = review_recording(str(source), models, out, ReviewConfig(rate_hz=args.rate), known_paths=args.known,
                                 spawn=args.spawn, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(s.describe())
        for note in s.notes:
            print(f"  note: {note}")
    if out is not None:
        print(f"open it with: {_rerun_command()} {out}")
    return 0


def _rerun_command() -> str:
    """`rerun` if it is on PATH, else the viewer installed beside this Python (the project's .venv)."""
    import shutil

    if shutil.which("rerun"):
        return "rerun"
    beside = Path(sys.executable).parent / "rerun"
    if not beside.exists():
        return "rerun"
    try:
        return str(beside.absolute().relative_to(Path.cwd()))
    except ValueError:
        return str(beside)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="workbench",
        description="Offline, log-driven workbench for preference-aligned terrain navigation on legged robots.")
    p.add_argument("--version", action="version", version=f"workbench {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    s = sub.add_parser("simulate", help="write a Spot-like recording of a walk over a simulated terrain world",
                       description="Write a Spot-like recording (MCAP or ROS1 bag) of a walk over a terrain world.")
    s.add_argument("scenario", nargs="?", help="scenario name (see --list)")
    s.add_argument("--out", help="output recording path (.mcap or .bag)")
    s.add_argument("--list", action="store_true", help="list the scenarios and exit")
    s.add_argument("--format", choices=("mcap", "mcap-ros1", "bag"),
                   help="mcap: ROS2 CDR (default); mcap-ros1: ROS1 profile; bag: ROS1 bag (default for .bag)")
    s.add_argument("--duration", type=float, help="seconds to record (default: the scenario's)")
    s.add_argument("--seed", type=int, help="random seed (default 0)")
    s.add_argument("--lighting", choices=("day", "overcast", "night"), help="default: day")
    s.add_argument("--shadows", action="store_true", help="cast tree shadows over the ground")
    s.add_argument("--jpeg-quality", type=int, help="JPEG quality of camera frames (default 70)")
    s.add_argument("--config", help="TOML file overriding simulator settings (tables rig, robot, rates, topics)")
    s.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    s.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    s.set_defaults(func=cmd_simulate)

    i = sub.add_parser("inspect", help="summarise a recording: format, duration, topics, rates, metadata",
                       description="Summarise a recording like `mcap info` / `ros2 bag info`.")
    i.add_argument("recordings", nargs="+", metavar="REC",
                   help="an .mcap file, a ROS1 .bag, or a ROS2 bag folder; several give one line each")
    i.add_argument("--json", action="store_true", help="print JSON instead of a table (a list for several)")
    i.set_defaults(func=cmd_inspect)

    g = sub.add_parser("ingest", help="recordings -> a labeled, paired vision/proprio dataset",
                       description="Turn recordings into a dataset of footprint patches paired with proprioceptive "
                                   "features, one shard per recording merged in input order.")
    g.add_argument("recordings", nargs="+", metavar="REC", help=".mcap, .bag or ROS2 bag folder")
    g.add_argument("--out", required=True, help="dataset folder to create")
    g.add_argument("--terrain", help="label every sample with this terrain (a log on one terrain)")
    g.add_argument("--labels", help="CSV of start,end,terrain (seconds from each recording's start)")
    g.add_argument("--topics", help="TOML: [topics] role = name overrides; also [sampling], [features], "
                                    "[camera_fallback], [gaps] tables")
    g.add_argument("--jobs", type=int, default=1, help="recordings processed in parallel (default 1)")
    g.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    g.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    g.set_defaults(func=cmd_ingest)

    n = sub.add_parser("info", help="describe a dataset or a model",
                       description="Describe a dataset (samples per terrain, feature groups, sources) or a model "
                                   "(ranking, networks, metrics, clusters, provenance).")
    n.add_argument("path", help="a dataset or model folder")
    n.add_argument("--json", action="store_true", help="print JSON")
    n.set_defaults(func=cmd_info)

    t = sub.add_parser("train", help="train PATERN⁻ from labeled datasets and an operator's ranking",
                       description="Train f_vis, f_pro (triplet loss), u_vis (margin ranking) and u_pro (MSE to u_vis).")
    t.add_argument("datasets", nargs="+", metavar="DATASET", help="labeled dataset folders (from ingest)")
    t.add_argument("--preferences", required=True, help='TOML: order = ["concrete", "grass", "marble_rocks"]')
    t.add_argument("--out", required=True, help="model folder to create")
    t.add_argument("--epochs", type=int, help="cap on every network's epochs (default: early stopping within 40 per "
                                             "encoder and 150 per utility; a low cap leaves the utilities unfit)")
    t.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    t.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    t.add_argument("--quiet", action="store_true", help="no per-epoch progress or summary")
    t.set_defaults(func=cmd_train)

    a = sub.add_parser("adapt", help="PATERN⁺: detect novel terrain, extrapolate its preference, retrain",
                       description="Find visually novel samples in new data, cluster how they feel, give each cluster "
                                   "the preference of the known terrain it feels like (or report no_match), retrain.")
    a.add_argument("model", help="a PATERN⁻ model folder (from train)")
    a.add_argument("--known", nargs="+", required=True, metavar="DATASET", help="the labeled datasets it knows")
    a.add_argument("--novel", nargs="+", required=True, metavar="SOURCE",
                   help="unlabeled datasets or recordings (ingested with the model's configuration)")
    a.add_argument("--out", help="PATERN⁺ model folder to create")
    a.add_argument("--dry-run", action="store_true", help="report novelty and decisions; retrain nothing")
    a.add_argument("--report", help="also write the report as JSON here")
    a.add_argument("--threshold", type=float, default=1.0, help="μ: extrapolation distance in Φ_pro (default 1.0)")
    a.add_argument("--seed", type=int, default=0, help="random seed for clustering and retraining (default 0)")
    a.add_argument("--rule", choices=("paper", "workbench"), default="workbench",
                   help="paper: novel by (u_vis-u_pro)² alone, extrapolated within μ alone; workbench (default): "
                        "also the Φ_vis distance, and the feature guard")
    a.add_argument("--no-feature-guard", action="store_true",
                   help="extrapolate within μ alone, without checking the features (the paper's rule has none)")
    a.add_argument("--no-keep-familiar", action="store_true",
                   help="retrain on the extrapolated novel samples only, not the new logs' familiar ones")
    a.add_argument("--heldout", nargs="+", metavar="DATASET",
                   help="labeled datasets adaptation never sees: both models are measured on them (needs --truth)")
    a.add_argument("--truth", metavar="PREFS.toml",
                   help="the true ranking of the held-out terrains (TOML, as train --preferences)")
    a.add_argument("--force", action="store_true", help="overwrite --out; write it even if nothing is novel")
    a.add_argument("--quiet", action="store_true", help="no progress")
    a.set_defaults(func=cmd_adapt)

    r = sub.add_parser("review", help="write a rerun review: camera, BEV cost maps, plans, latent spaces, time series",
                       description="Review a recording frame by frame (camera, BEV, cost maps and planned "
                                   "trajectories, utilities and novelty, latent spaces, adaptation decisions) for "
                                   "one model or two side by side, or a dataset (patches per terrain, latent "
                                   "spaces), as a rerun recording.")
    r.add_argument("source", metavar="SOURCE", help="a recording (.mcap, .bag, ROS2 bag folder) or a dataset folder")
    r.add_argument("--model", required=True, help="a model folder (PATERN⁻ or PATERN⁺)")
    r.add_argument("--compare", metavar="MODEL_PLUS", help="a second model shown side by side (e.g. PATERN⁺)")
    r.add_argument("--known", nargs="+", metavar="DATASET",
                   help="known datasets for the latent spaces (default: the model's training datasets, if found)")
    r.add_argument("--out", help="the .rrd file to write (open it with `rerun FILE.rrd`)")
    r.add_argument("--spawn", action="store_true", help="stream to a newly spawned rerun viewer instead of a file")
    r.add_argument("--rate", type=float, default=1.0,
                   help="BEV, cost maps and plans per second of log (default 1; the camera is logged at its own rate)")
    r.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    r.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    r.set_defaults(func=cmd_review)

    from .evaluate.cli import add_parser as add_evaluate

    add_evaluate(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return args.func(args)
    except WorkbenchError as e:
        print(f"workbench {args.command}: error: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"workbench {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `workbench inspect ... | head`: the reader left, nothing more to say
        sys.stderr.close()
        return 0
