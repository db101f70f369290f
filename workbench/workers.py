"""Local worker processes that stop with the command: Ctrl-C and SIGTERM end the workers too, and nothing of
theirs is left running or printing once the command has returned."""

from __future__ import annotations

import signal
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager


def _leave_signals_to_the_parent() -> None:
    # A terminal's Ctrl-C reaches the whole process group: the parent handles it and stops the workers, which
    # would otherwise each print a KeyboardInterrupt traceback. SIGTERM (inherited as the parent's handler)
    # ends a worker at once: the parent removes whatever it had half-written.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextmanager
def process_pool(jobs: int) -> Iterator[ProcessPoolExecutor]:
    """A ProcessPoolExecutor of `jobs` workers whose workers are terminated, not awaited, when the block is
    left by an exception (Ctrl-C, SIGTERM, a worker's error): their remaining tasks are not run."""
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_leave_signals_to_the_parent)
    try:
        yield pool
    except BaseException:
        _stop(pool)
        raise
    pool.shutdown(wait=True)


def _stop(pool: ProcessPoolExecutor) -> None:
    # ProcessPoolExecutor can only wait for running tasks (terminate_workers() arrives in Python 3.14): a
    # shard of a long log would keep a worker busy for minutes after the command said it stopped.
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        p.terminate()
    for p in processes:
        p.join(timeout=10)
        if p.is_alive():
            p.kill()
