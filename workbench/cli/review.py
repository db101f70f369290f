"""`review`: a recording or a dataset as seen by one model or two, written as a rerun recording."""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import WorkbenchError
from ..files import check_out
from .common import command, output_flags, progress_bar

if TYPE_CHECKING:
    from ..viz.dataset_review import DatasetSummary
    from ..viz.review_scene import ReviewSummary


def add_parsers(sub: argparse._SubParsersAction) -> None:
    r = command(sub, cmd_review, help="write a rerun review: camera, BEV cost maps, plans, latent spaces, time series")
    r.add_argument("source", metavar="SOURCE", help="a recording (.mcap, .bag, ROS2 bag folder) or a dataset folder")
    r.add_argument("--model", required=True, help="a model folder (PATERN⁻ or PATERN⁺)")
    r.add_argument("--compare", metavar="MODEL_PLUS", help="a second model shown side by side (e.g. PATERN⁺)")
    r.add_argument("--known", nargs="+", metavar="DATASET",
                   help="known datasets for the latent spaces (default: the model's training datasets, if found)")
    r.add_argument("--out", help="the .rrd file to write (open it with `rerun FILE.rrd`)")
    r.add_argument("--spawn", action="store_true", help="stream to a newly spawned rerun viewer instead of a file")
    r.add_argument("--rate", type=float, default=1.0,
                   help="BEV, cost maps and plans per second of log (default 1; the camera is logged at its own rate)")
    output_flags(r, force="overwrite --out if it exists", quiet="no progress bar or summary")


def cmd_review(args: argparse.Namespace) -> int:
    """Review a recording frame by frame (camera, BEV, cost maps and planned trajectories, utilities and novelty,
    latent spaces, adaptation decisions) for one model or two side by side, or a dataset (patches per terrain,
    latent spaces), as a rerun recording."""
    from ..viz.review import ReviewConfig, review_recording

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
            from ..viz.dataset_review import review_dataset

            s: ReviewSummary | DatasetSummary = review_dataset(str(source), models, out, known_paths=args.known,
                                                               spawn=args.spawn)
        else:
            s = review_recording(str(source), models, out, ReviewConfig(rate_hz=args.rate), known_paths=args.known,
                                 spawn=args.spawn, progress=progress)
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        print(s.describe())
    for note in s.notes:  # even with --quiet, as ingest's warnings: a note says the log is not what it seems
        print(f"workbench review: note: {note}", file=sys.stderr)
    if out is not None:
        print(f"open it with: {_rerun_command()} {out}")
    return 0


def _rerun_command() -> str:
    """`rerun` if it is on PATH, else the viewer installed beside this Python (the project's .venv)."""

    if shutil.which("rerun"):
        return "rerun"
    beside = Path(sys.executable).parent / "rerun"
    if not beside.exists():
        return "rerun"
    try:
        return str(beside.absolute().relative_to(Path.cwd()))
    except ValueError:
        return str(beside)
