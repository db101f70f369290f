"""Where independent tasks run (ingest's recordings, evaluate's trials): in this process, in local worker
processes (`base.py`), or on a Ray cluster (`ray_cluster.py`). Every executor yields results as tasks finish and
reports a task that fails on bad input without stopping the others."""

from __future__ import annotations

from ..errors import WorkbenchError
from .base import Executor, Inline, Local, TaskFailed

EXECUTORS = ("local", "ray")  # what --executor accepts; local is the default and needs nothing installed

__all__ = ["EXECUTORS", "Executor", "Inline", "Local", "TaskFailed", "make_executor"]


def make_executor(name: str = "local", jobs: int = 1, address: str | None = None) -> Executor:
    """The executor a command's `--executor`, `--jobs` and `--address` ask for.

    Args:
        name: `local` (this machine) or `ray`.
        jobs: local worker processes (1: in this process), or the CPUs of a local Ray instance.
        address: a running Ray cluster's `HOST:PORT` (`ray` only).

    Returns:
        The executor; a Ray one is closed with `close()`.

    Raises:
        WorkbenchError: for an unknown name, `address` without `ray`, or Ray not installed.
    """
    if name == "local":
        if address is not None:
            raise WorkbenchError("--address is for --executor ray")
        return Local(jobs)
    if name == "ray":
        from .ray_cluster import RayExecutor

        return RayExecutor(address=address, workers=jobs if jobs > 1 else None)
    raise WorkbenchError(f"unknown executor {name!r}; known: {', '.join(EXECUTORS)}")
