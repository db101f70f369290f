"""`simulate`, `inspect`, `ingest` and `info`: recordings made, summarised and turned into datasets, and what a
dataset or model holds."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path
from typing import Any

from ..errors import WorkbenchError
from ..executors import EXECUTORS
from ..files import check_out
from ..ingest.robot import PRESETS as ROBOTS
from ..ros.topics import DEFAULT_PROFILE, PROFILES
from .common import command, output_flags, progress_bar


def add_parsers(sub: argparse._SubParsersAction) -> None:
    s = command(sub, cmd_simulate,
                help="write a robot's recording (Spot, Go2, Jackal) of a walk over a simulated terrain world")
    s.add_argument("scenario", nargs="?", help="scenario name (see --list)")
    s.add_argument("--out", help="output recording path (.mcap or .bag)")
    s.add_argument("--list", action="store_true", help="list the scenarios and exit")
    s.add_argument("--format", choices=("mcap", "mcap-ros1", "bag"),
                   help="mcap: ROS2 CDR (default); mcap-ros1: ROS1 profile; bag: ROS1 bag (default for .bag)")
    s.add_argument("--profile", choices=tuple(PROFILES),
                   help="what is recorded and how it is named: paper (ROS1 Spot driver, VectorNav IMU, JPEG camera; "
                        "default), spot_ros2 (/spot/ topics, raw mono8 camera, feet without terrain, no IMU; mcap "
                        "only), go2 (Unitree Go2: its joint names, foot forces in /lowstate, its camera; mcap only) "
                        "or jackal (Clearpath Jackal: four wheels, /imu/data, no feet); the robot's camera and body "
                        "come with it")
    s.add_argument("--duration", type=float, help="seconds to record (default: the scenario's)")
    s.add_argument("--seed", type=int, help="random seed (default 0)")
    s.add_argument("--lighting", choices=("day", "overcast", "night"), help="default: day")
    s.add_argument("--shadows", action="store_true", help="cast tree shadows over the ground")
    s.add_argument("--jpeg-quality", type=int, help="JPEG quality of camera frames (default 70)")
    s.add_argument("--config", help="TOML file overriding simulator settings (profile, tables rig, robot, rates, "
                                    "topics)")
    output_flags(s, force="overwrite --out if it exists", quiet="no progress bar or summary")

    i = command(sub, cmd_inspect, help="summarise a recording: format, duration, topics, rates, metadata")
    i.add_argument("recordings", nargs="+", metavar="REC",
                   help="an .mcap file, a ROS1 .bag, or a ROS2 bag folder; several give one line each")
    i.add_argument("--json", action="store_true", help="print JSON instead of a table (a list for several)")
    i.add_argument("--verify", action="store_true",
                   help="also decompress every MCAP chunk and check its CRC (bags: read every message); without it "
                        "an indexed MCAP is summarised from its summary and message indexes, like `mcap info`")

    g = command(sub, cmd_ingest, help="recordings -> a labeled, paired vision/proprio dataset")
    g.add_argument("recordings", nargs="+", metavar="REC", help=".mcap, .bag or ROS2 bag folder")
    g.add_argument("--out", required=True, help="dataset folder to create")
    g.add_argument("--terrain", help="label every sample with this terrain (a log on one terrain)")
    g.add_argument("--labels", help="CSV of start,end,terrain (seconds from each recording's start)")
    g.add_argument("--topics", help="TOML: [topics] role = name overrides; also [robot], [sampling], [features], "
                                    "[camera_fallback], [gaps] tables")
    g.add_argument("--robot", metavar="NAME|FILE.toml",
                   help=f"whose log: a preset ({', '.join(ROBOTS)}; default spot) or a TOML file with a [robot] "
                        "table (joints, joint_fields, groups, feet_type, feet_field, feet, body_frame; preset = NAME "
                        "starts from a preset); replaces the --topics file's [robot]")
    g.add_argument("--jobs", type=int, default=1,
                   help="recordings processed at once (default 1; with --executor ray, default: the cluster's CPUs)")
    g.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local: this machine's processes (default); ray: a Ray cluster, one task per recording (pip "
                        "install 'workbench[ray]'; every worker must see the output folder)")
    g.add_argument("--address", help="with --executor ray: the cluster to join (default: start a local one)")
    g.add_argument("--resume", action="store_true",
                   help="keep the shards an earlier, failed or stopped ingest of the same --out left complete and "
                        "verified (same recording, settings and labels), and make the rest")
    g.add_argument("--append", action="store_true",
                   help="add the recordings as new shards of the dataset already at --out (ingested with the same "
                        "settings); its shards are linked into the new version, not copied")
    output_flags(g, force="overwrite --out if it exists", quiet="no progress bar or summary")

    m = command(sub, cmd_merge, help="combine datasets into one (their shards linked, never copied)")
    m.add_argument("datasets", nargs="+", metavar="DATASET", help="dataset folders, in order")
    m.add_argument("--out", required=True, help="dataset folder to create")
    output_flags(m, force="overwrite --out if it exists", quiet="no summary")

    n = command(sub, cmd_info, help="describe a dataset or a model")
    n.add_argument("path", help="a dataset or model folder")
    n.add_argument("--json", action="store_true", help="print JSON")
    n.add_argument("--verify", action="store_true",
                   help="for a dataset, also hash patches.npy against info.json (every load checks the sizes and the "
                        "other files' hashes)")


def cmd_simulate(args: argparse.Namespace) -> int:
    """Write a Spot-like recording (MCAP or ROS1 bag) of a walk over a terrain world."""
    from ..sim.scenarios import SCENARIOS
    from ..sim.simulate import SimConfig, plan, simulate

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
    # Flags win over the --config file, which wins over the defaults; a flag's value is checked here, so that
    # what the configuration's own check then finds wrong came from the file.
    if args.seed is not None and args.seed < 0:
        raise WorkbenchError(f"--seed must be non-negative, not {args.seed}")
    if args.duration is not None and not 0 < args.duration <= 3600:
        raise WorkbenchError(f"--duration must be between 0 and 3600 s, not {args.duration:g}")
    if args.jpeg_quality is not None and not 1 <= args.jpeg_quality <= 100:
        raise WorkbenchError(f"--jpeg-quality must be 1-100, not {args.jpeg_quality}")

    def with_flags(c: SimConfig) -> SimConfig:
        overrides: dict[str, Any] = {"scenario": args.scenario, "format": fmt}
        for flag in ("seed", "lighting", "duration", "profile"):
            if getattr(args, flag) is not None:
                overrides[flag] = getattr(args, flag)
        if args.shadows:
            overrides["shadows"] = True
        if args.jpeg_quality is not None:
            overrides["rig"] = dataclasses.replace(c.rig, jpeg_quality=args.jpeg_quality)
        return dataclasses.replace(c, **overrides)

    if args.config:
        from ..config import load_config, load_toml

        # The profile (the flag's, else the file's) picks the robot's camera and body the file's tables change.
        profile = args.profile or load_toml(args.config).get("profile", DEFAULT_PROFILE)
        base = SimConfig.for_profile(args.scenario, profile if profile in PROFILES else DEFAULT_PROFILE)
        config = load_config(SimConfig, args.config, base, adjust=with_flags)
    else:
        config = with_flags(SimConfig.for_profile(args.scenario, args.profile or DEFAULT_PROFILE))
    sim = plan(config)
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
    """Summarise a recording like `mcap info` / `ros2 bag info`; of several, each one's line or its error, in
    order, and exit status 1 if any could not be read."""
    from ..ros.inspect import format_inspect, format_summary, inspect_recording
    from ..ros.recording import is_damage

    if len(args.recordings) == 1:  # its error is the command's
        infos = [inspect_recording(args.recordings[0], verify=args.verify)]
    else:
        infos = [_inspect_one(path, args.verify) for path in args.recordings]
    if args.json:
        print(json.dumps(infos[0] if len(infos) == 1 else infos, indent=2, default=str))
    elif len(infos) == 1:
        print(format_inspect(infos[0]))
    else:
        print(format_summary(infos))
    failed = False
    for info in infos:
        if "error" in info:
            print(f"workbench inspect: error: {info['path']}: {info['error']}", file=sys.stderr)
            failed = True
        for w in info.get("warnings", []):
            print(f"workbench inspect: warning: {info['path']}: {w}", file=sys.stderr)
            # A damaged recording is shown as far as it could be read (truncated, chunks lost, a summary that
            # disagrees with the file); the exit status says it is damaged.
            failed |= is_damage(w)
    return 1 if failed else 0


def _inspect_one(path: str, verify: bool) -> dict[str, Any]:
    """inspect_recording's dict, or {"path", "error"}: the one-line error, without the path it starts with."""
    from ..files import os_error_text
    from ..ros.inspect import inspect_recording

    try:
        return inspect_recording(path, verify=verify)
    except WorkbenchError as e:
        text, prefix = str(e), f"{e.path}: "
        return {"path": path, "error": text[len(prefix):] if e.path is not None and text.startswith(prefix) else text}
    except OSError as e:  # what the OS refused (a file that cannot be read), as main() words it
        return {"path": path, "error": os_error_text(e)}


def cmd_ingest(args: argparse.Namespace) -> int:
    """Turn recordings into a dataset of footprint patches paired with proprioceptive features, one shard per
    recording in input order."""
    from ..executors import make_executor
    from ..ingest.config import load_ingest_config
    from ..ingest.fleet import ingest
    from ..ingest.labels import check_terrain_name, read_label_ranges
    from ..ingest.pipeline import Labels
    from ..ros.reader import open_recording

    if args.terrain is not None and args.labels:
        raise WorkbenchError("give --terrain or --labels, not both")
    config = load_ingest_config(args.topics, args.robot)
    if args.jobs < 1:
        raise WorkbenchError(f"--jobs must be at least 1, not {args.jobs}")
    executor = make_executor(args.executor, args.jobs, args.address)
    if args.terrain is not None:
        labels = Labels(terrain=check_terrain_name(args.terrain))
    elif args.labels:
        labels = Labels(ranges=tuple(read_label_ranges(args.labels)), path=args.labels)
    else:
        labels = Labels()
    if args.append and args.force:
        raise WorkbenchError("give --append or --force, not both")
    if not args.append:
        check_out(Path(args.out), args.force)
    total = 0.0
    for path in args.recordings:  # the progress bar counts log seconds
        try:
            with open_recording(path) as rec:
                if rec.start_ns is not None and rec.end_ns is not None:
                    total += (rec.end_ns - rec.start_ns) / 1e9
        except WorkbenchError:
            if len(args.recordings) == 1:
                raise
            # In a fleet, an unreadable recording fails its own task and is reported with the others.
    bar = progress_bar(args.quiet, total, "log s", "ingest")
    done = [0]

    def on_shard(rep) -> None:
        done[0] += 1
        if bar is not None:
            bar.set_postfix_str(f"{done[0]}/{len(args.recordings)} recordings", refresh=False)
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

    failed = [0]

    def on_failure(message: str) -> None:
        failed[0] += 1
        if failed[0] == 1:
            return  # the first failure is the error's own line; the others are listed above it
        msg = f"workbench ingest: failed: {message}"
        bar.write(msg, file=sys.stderr) if bar is not None else print(msg, file=sys.stderr)

    try:
        reports = ingest(args.recordings, args.out, config, labels, executor=executor, force=args.force,
                         resume=args.resume, append=args.append, on_shard=on_shard,
                         on_failure=on_failure, progress=progress)
    finally:
        if bar is not None:
            bar.close()
        getattr(executor, "close", lambda: None)()  # a Ray instance this command started stops with it
    if not args.quiet:
        per: dict[str | None, int] = {}
        dropped: dict[str, int] = {}
        for rep in reports:
            for k, v in rep.per_terrain.items():
                per[k] = per.get(k, 0) + v
            for k, v in rep.dropped.items():
                dropped[k] = dropped.get(k, 0) + v
        n = sum(r.n_samples for r in reports)
        seconds = sum(r.seconds for r in reports)
        print(f"wrote {args.out}: {n} samples from {len(reports)} recordings ({seconds:.1f} s of log)")
        for k, v in sorted(per.items(), key=lambda kv: (kv[0] is None, kv[0] or "")):
            print(f"  {k or 'unlabeled':<20} {v:6d}")
        if dropped:
            print("  dropped poses: " + "; ".join(f"{k}: {v}" for k, v in sorted(dropped.items())))
    return 0


def cmd_merge(args: argparse.Namespace) -> int:
    """Combine datasets in order into a new one that lists their shards (hard-linked: no patch is copied); every
    input is verified first, its patches hashed too."""
    from ..datasets import load, merge

    out = merge(args.datasets, args.out, force=args.force)
    if not args.quiet:
        ds = load(out)
        print(f"wrote {out}: {len(ds)} samples from {len(ds.info.sources)} recordings in "
              f"{len(ds.info.shards or [])} shards")
    return 0


def cmd_info(args: argparse.Namespace) -> int:
    """Describe a dataset (samples per terrain, feature groups, sources) or a model (ranking, networks, metrics,
    clusters, provenance)."""
    path = Path(args.path)
    if not path.exists():
        raise WorkbenchError("no such dataset or model", path)
    if path.is_file():
        raise WorkbenchError("a file, not a dataset or model folder (for a recording, use `workbench inspect`)", path)
    if (path / "model.json").is_file():
        from ..models import load as load_model
        from ..models.describe import describe_model, format_model

        d = describe_model(load_model(args.path), args.path)
        print(json.dumps(d, indent=2, default=str) if args.json else format_model(d))
        return 0
    from ..datasets import load
    from ..datasets.describe import describe, format_describe

    d = describe(load(args.path, verify=args.verify))
    print(json.dumps(d, indent=2, default=str) if args.json else format_describe(d))
    if args.verify and not d["checked"]:
        print(f"workbench info: warning: {args.path}: info.json records no checksums (an older dataset); nothing to "
              "verify against", file=sys.stderr)
    return 0
