"""What every subcommand shares: progress bars only on a terminal, and output paths checked before work."""

from __future__ import annotations

import os
import sys
from pathlib import Path

from .errors import WorkbenchError


def progress_bar(quiet: bool, total: float, unit: str, desc: str):
    """A tqdm bar (rate and ETA) on stderr, or None when quiet."""
    if quiet or not sys.stderr.isatty():  # in a log file a redrawn bar is noise; the summary says what happened
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, desc=desc, dynamic_ncols=True, leave=False, mininterval=0.2,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} {unit} [{elapsed}<{remaining}, {rate_fmt}]")


def check_out(path: Path, force: bool, file: bool = False) -> None:
    if file and path.is_dir():
        raise WorkbenchError("is a directory; give a file name", path)
    if path.exists() and not force:
        raise WorkbenchError("already exists (use --force to overwrite)", path)
    if not path.parent.exists():
        raise WorkbenchError("output folder does not exist", path.parent)


def write_atomic(path: str | Path, text: str) -> None:
    """Write a text file through a temporary name beside it, renamed once complete."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.partial-{os.getpid()}")
    try:
        tmp.write_text(text)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
