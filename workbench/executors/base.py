"""The executor protocol, its task results, and the executors that need nothing installed: in this process and in
local worker processes."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, wait
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial
from typing import Any, Protocol

from ..errors import WorkbenchError
from ..workers import process_pool


@dataclass(frozen=True)
class TaskFailed:
    """A task that raised a WorkbenchError (bad input: a damaged recording, a missing topic): its one-line
    message, which names the file. Any other exception is a bug and stops the whole run."""
    index: int  # position of the task in the submitted sequence
    message: str


class Executor(Protocol):
    """Runs independent tasks and yields their results as they finish."""

    @property
    def name(self) -> str:
        """"local" or "ray", as recorded in outputs' provenance."""
        ...

    @property
    def workers(self) -> int:
        """Tasks run at once."""
        ...

    def map(self, fn: Callable[..., Any], tasks: Sequence[Any], shared: Any = None) -> Iterator[tuple[int, Any]]:
        """(index, result or TaskFailed) for every task, in the order they finish. `fn` and the tasks must be
        picklable (a top-level function and plain data) for every executor but `Inline`. With `shared` (what
        every task reads: models, worlds), `fn(shared, task)` is called, and `shared` is sent to each worker
        once rather than with every task."""
        ...


def _call(fn: Callable[[Any], Any], task: Any) -> Any:
    try:
        return fn(task)
    except WorkbenchError as e:
        return _Failure(str(e))


@dataclass(frozen=True)
class _Failure:
    message: str


_SHARED: list[Any] = []  # in a Local worker process: the map's `shared`, received once when the worker starts


def _start_worker(threads: int, shared: Any, fresh: bool) -> None:
    """In a Local worker as it starts: its share of the cores for every runtime (the workers together fill the
    machine instead of each taking all of it), and the map's `shared`. A forked (not `fresh`) worker has its
    OpenCV share from the parent (`_cv2_threads`)."""
    os.environ["OMP_NUM_THREADS"] = str(threads)  # for a torch imported later
    if fresh:
        import cv2

        cv2.setNumThreads(threads)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)
    _SHARED[:] = [shared]


def worker_threads(workers: int) -> int:
    """Threads per runtime in each of `workers` processes sharing this machine's cores."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, cores // workers)


def _call_shared(fn: Callable[..., Any], task: Any) -> Any:
    return _call(partial(fn, _SHARED[0]), task)


class Inline:
    """One task after another in this process (`--jobs 1`)."""
    name = "local"
    workers = 1

    def map(self, fn: Callable[..., Any], tasks: Sequence[Any], shared: Any = None) -> Iterator[tuple[int, Any]]:
        for i, task in enumerate(tasks):
            yield i, _result(i, _call(fn, task) if shared is None else _call(partial(fn, shared), task))


class Local:
    """`jobs` worker processes on this machine; Ctrl-C and SIGTERM stop them with the command (workers.py)."""
    name = "local"

    def __init__(self, jobs: int):
        if jobs < 1:
            raise WorkbenchError(f"--jobs must be at least 1, not {jobs}")
        self.workers = jobs

    def map(self, fn: Callable[..., Any], tasks: Sequence[Any], shared: Any = None) -> Iterator[tuple[int, Any]]:
        if self.workers == 1 or len(tasks) <= 1:
            yield from Inline().map(fn, tasks, shared)
            return
        n = min(self.workers, len(tasks))
        # No task of a Local worker trains (what does would get other bits from another thread count): cost maps,
        # plans and ingest give the same bits with any thread count (tests/plan/test_costmap.py compares them).
        threads = worker_threads(n)
        # A process whose torch has run its OpenMP threads cannot fork safely (the children hang in their first
        # parallel region): such a driver's workers start from a fresh server process.
        start = "forkserver" if "torch" in sys.modules else None
        init = (_start_worker, (threads, shared, start is not None))
        with process_pool(n, init, start) as pool:
            call = _call if shared is None else _call_shared
            with _cv2_threads(threads if start is None else None):  # the forks happen at the first submit
                pending = {pool.submit(call, fn, task): i for i, task in enumerate(tasks)}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for f in sorted(done, key=pending.__getitem__):
                    i = pending.pop(f)
                    yield i, _result(i, f.result())


@contextmanager
def _cv2_threads(threads: int | None) -> Iterator[None]:
    """OpenCV's thread count for the workers forked inside the block, set in this process and put back after. A
    forked child must not set its own: after this process has run OpenCV's thread pool, the child's
    cv2.setNumThreads waits forever on the pool's condition variables, whose waiting threads it has not got."""
    if threads is None:
        yield
        return
    import cv2

    before = cv2.getNumThreads()
    cv2.setNumThreads(threads)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


def _result(i: int, value: Any) -> Any:
    return TaskFailed(i, value.message) if isinstance(value, _Failure) else value
