"""The `workbench` command: a thin argparse layer over the package's plain functions, one module per group of
subcommands; errors a user can fix are printed as one line."""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys

from .. import __version__
from ..errors import WorkbenchError
from ..files import os_error_text
from . import data, evaluate, export, learn, review
from .common import report_to_stderr

__all__ = ["build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The `workbench` command's parser, every subcommand with its options (the CLI reference is made from it)."""
    p = argparse.ArgumentParser(
        prog="workbench",
        description="Offline, log-driven workbench for preference-aligned terrain navigation on legged robots.")
    p.add_argument("--version", action="version", version=f"workbench {__version__}")
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="also print the library's debug messages (logging level DEBUG)")
    p.add_argument("-q", "--quiet", action="count", default=0, dest="less",
                   help="print less: -q leaves out progress (bars, training's epoch lines), -qq the notes too "
                        "(logging levels WARNING, ERROR); a command's own --quiet also leaves out its summary")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    data.add_parsers(sub)
    learn.add_parsers(sub)
    review.add_parsers(sub)
    evaluate.add_parsers(sub)
    export.add_parsers(sub)
    return p


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the command is, so that it unwinds as from Ctrl-C: partial outputs are removed."""


def _terminate(signum: int, frame: object) -> None:
    raise Terminated()


def main(argv: list[str] | None = None) -> int:
    """Run the `workbench` command.

    Args:
        argv: the arguments after `workbench`; None: the process's own.

    Returns:
        The exit status: 0 done, 1 a user's mistake (one line on stderr), 2 a bad command line, 130 interrupted,
        143 terminated.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    previous = signal.signal(signal.SIGTERM, _terminate)
    log, level = logging.getLogger("workbench"), logging.getLogger("workbench").level
    handler = report_to_stderr(logging.INFO + 10 * (args.less - args.verbose))
    try:
        return args.func(args)
    except WorkbenchError as e:
        print(f"workbench {args.command}: error: {e}", file=sys.stderr)
        return 1
    except Terminated:
        print(f"workbench {args.command}: terminated", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print(f"workbench {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `workbench inspect ... | head`: the reader left, nothing more to say
        sys.stderr.close()
        return 0
    except OSError as e:  # what the OS refused that no writer named as its output: still one line, naming the file
        where = next((os.fsdecode(f) for f in (e.filename, e.filename2) if isinstance(f, (str, bytes, os.PathLike))),
                     None)
        print(f"workbench {args.command}: error: {WorkbenchError(os_error_text(e), where)}", file=sys.stderr)
        return 1
    finally:
        log.removeHandler(handler)
        log.setLevel(level)  # as it was: main() runs again in the same process (a notebook, the tests)
        signal.signal(signal.SIGTERM, previous)
