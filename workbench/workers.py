"""Local worker processes that stop with the command: Ctrl-C and SIGTERM end the workers too, and nothing of
theirs is left running or printing once the command has returned."""

from __future__ import annotations

import multiprocessing
import signal
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any


def _leave_signals_to_the_parent(init: tuple[Callable[..., Any], tuple] | None = None) -> None:
    # A terminal's Ctrl-C reaches the whole process group: the parent handles it and stops the workers, which
    # would otherwise each print a KeyboardInterrupt traceback. SIGTERM (inherited as the parent's handler)
    # ends a worker at once: the parent removes whatever it had half-written.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if init is not None:
        init[0](*init[1])


@contextmanager
def process_pool(jobs: int, init: tuple[Callable[..., Any], tuple] | None = None,
                 start: str | None = None) -> Iterator[ProcessPoolExecutor]:
    """A ProcessPoolExecutor of `jobs` workers whose workers are terminated, not awaited, when the block is
    left by an exception (Ctrl-C, SIGTERM, a worker's error): their remaining tasks are not run. `init`
    (function, args) runs once in each worker as it starts; `start` is the multiprocessing start method
    (default: fork)."""
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_leave_signals_to_the_parent, initargs=(init,),
                               mp_context=multiprocessing.get_context(start))
    try:
        yield pool
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown(wait=True)


STOP_S = 2.0  # how long terminated workers have to end before they are killed


def _stop(pool: ProcessPoolExecutor) -> None:
    # ProcessPoolExecutor can only wait for running tasks (terminate_workers() arrives in Python 3.14): a
    # shard of a long log would keep a worker busy for minutes after the command said it stopped.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    # All at once against one deadline, each asked whether it has ended (waitpid), then killed: not joined one by
    # one with a timeout each, which waits on a pipe and could add that timeout per worker.
    deadline = time.monotonic() + STOP_S
    while any(p.is_alive() for p in processes) and time.monotonic() < deadline:
        time.sleep(0.01)
    for p in processes:
        if p.is_alive():
            p.kill()
    for p in processes:
        p.join(timeout=STOP_S)
