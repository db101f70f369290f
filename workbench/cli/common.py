"""What the subcommands share: the library's log on stderr, progress bars for long work (on a terminal only, with
rate and ETA, none with --quiet or -q) and the flags that say how outputs are written."""

from __future__ import annotations

import argparse
import inspect
import logging
import sys
from collections.abc import Callable
from typing import Any


class _Stderr(logging.Handler):
    """Each record's message alone on whatever sys.stderr is when it is emitted (a test's capture, too)."""

    def emit(self, record: logging.LogRecord) -> None:
        try:
            print(self.format(record), file=sys.stderr)
        except Exception:
            self.handleError(record)


def report_to_stderr(level: int) -> logging.Handler:
    """Print the `workbench` loggers' messages from `level` up on stderr, as the command's own lines (the library
    reports through `logging`, one logger per package: workbench.ingest, ...); returns the handler to remove."""
    root = logging.getLogger("workbench")
    root.setLevel(level)
    handler = _Stderr()
    root.addHandler(handler)
    return handler


def progress_bar(quiet: bool, total: float, unit: str, desc: str) -> Any:
    """A tqdm bar (rate and ETA) on stderr, or None when quiet (--quiet, or -q: the log above INFO)."""
    # In a log file a redrawn bar is noise; the summary says what happened.
    if quiet or not logging.getLogger("workbench").isEnabledFor(logging.INFO) or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit=unit, desc=desc, dynamic_ncols=True, leave=False, mininterval=0.2,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} {unit} "
                           "[{elapsed}<{remaining}, {rate_fmt}]")


def command(sub: argparse._SubParsersAction, func: Callable[[argparse.Namespace], int], *,
            help: str) -> argparse.ArgumentParser:
    """The subcommand `func` runs (cmd_NAME is `NAME`), described by its docstring."""
    name = func.__name__.removeprefix("cmd_").replace("_", "-")
    p = sub.add_parser(name, help=help, description=inspect.cleandoc(func.__doc__ or help))
    p.set_defaults(func=func)
    return p


def output_flags(p: argparse.ArgumentParser, *, force: str, quiet: str) -> None:
    """--force and --quiet, in the command's own words."""
    p.add_argument("--force", action="store_true", help=force)
    p.add_argument("--quiet", action="store_true", help=quiet)
