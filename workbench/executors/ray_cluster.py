"""`--executor ray`: one Ray task per recording or trial, on a local Ray instance or the cluster at `--address`
(whose workers must see the same filesystem and have the same workbench installed)."""

from __future__ import annotations

import logging
import os
import signal
import socket
import sys
from collections.abc import Callable, Iterator, Sequence
from functools import partial
from typing import Any

from ..errors import WorkbenchError
from .base import TaskFailed, _call, _Failure

INSTALL = "--executor ray needs Ray: pip install 'workbench[ray]'"
# One thread per task: each task holds one CPU of the cluster, so two tasks on two cores never share one.
ONE_THREAD = dict.fromkeys(("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "OPENCV_FOR_THREADS_NUM"),
                           "1")
# Nothing of Ray's reaches the network: no usage report (and no dashboard, below).
QUIET = {"RAY_USAGE_STATS_ENABLED": "0"}
# Ray's single-machine mode: a local instance (or one at a loopback --address) keeps to 127.0.0.1 rather than
# the address of the machine's network interface.
LOOPBACK = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
CANCEL_WAIT_S = 10.0
WARM_S = 30.0  # the longest the workers' warm-up is waited for
OBJECT_STORE_BYTES = 1 << 30  # shared models and small results; Ray would take 30% of memory


def _ray(address: str | None) -> Any:
    local = address is None or _host(address) in ("localhost", "127.0.0.1", "::1")
    for key, value in {**QUIET, **(LOOPBACK if local else {})}.items():
        os.environ.setdefault(key, value)  # read when ray is imported and by the processes it starts
    try:
        import ray
    except ImportError:
        raise WorkbenchError(INSTALL) from None
    return ray


class RayExecutor:
    """Tasks on Ray, each on one CPU, yielded as they finish. Started on first use and stopped by `close` (or
    at exit) when this executor started it; a cluster at `address` is only connected to."""
    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None):
        self.ray = _ray(address)
        if workers is not None and workers < 1:
            raise WorkbenchError(f"--jobs must be at least 1, not {workers}")
        self.address, self._workers, self._started = address, workers, False
        self._warmed: dict[tuple[str, ...], int] = {}  # the workers warmed for each task function's modules

    @property
    def workers(self) -> int:
        self.connect()
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def connect(self) -> str:
        """The cluster's address (HOST:PORT, what another command's --address joins), started if need be."""
        self._connect()
        return str(self.ray.get_runtime_context().gcs_address)

    def _connect(self) -> None:
        ray = self.ray
        if ray.is_initialized():
            return
        previous = signal.getsignal(signal.SIGTERM)  # ray.init makes SIGTERM a bare sys.exit; the CLI's wins
        common: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False,
                                  "logging_level": logging.WARNING, "runtime_env": {"env_vars": ONE_THREAD}}
        if self.address is not None:
            _reachable(self.address)
        try:
            if self.address is not None:
                ray.init(address=self.address, **common)
            else:
                # "local": a new instance, whatever RAY_ADDRESS or another command's cluster on this machine says
                ray.init(address="local", num_cpus=self._workers or os.cpu_count() or 1, _node_ip_address="127.0.0.1",
                         object_store_memory=OBJECT_STORE_BYTES, **common)
        except ConnectionError as e:
            raise WorkbenchError(f"no Ray cluster at --address {self.address}: {_first_line(e)}") from None
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)
        self._started = True
        self._warmed.clear()

    def warm(self, fn: Callable[..., Any], n: int | None = None, wait: bool = True) -> None:
        """Start n worker processes (default: one per CPU) at once, each importing the modules of `fn` (what its
        tasks' first calls would import), before any task. Ray starts a command's workers on first use, on a
        cluster too (they belong to the command's job), so the first tasks would otherwise wait on a process start
        and its imports (≈ 3 s of ingest's; evaluate's, torch's among them, ≈ 6 s on two loaded cores). `map`
        calls it on the local instance this executor started, waiting; `evaluate` calls it with `wait=False`
        before it builds its worlds and models, so that the workers start meanwhile, here or on the cluster's
        nodes. Best effort: a wait ends after WARM_S, and whatever has not started by then is left to Ray."""
        self._connect()
        n = n or self.workers
        modules = _modules(fn)
        if not self._started or n <= self._warmed.get(modules, 0):
            return
        remote = self.ray.remote(num_cpus=1, max_retries=0)(_warm_up)
        refs = [remote.remote(n, modules) for _ in range(n)]
        self._warmed[modules] = n
        if not wait:
            return
        try:
            self.ray.wait(refs, num_returns=len(refs), timeout=WARM_S)
        except Exception:  # noqa: BLE001 - a warm-up is never worth failing the command over
            pass

    def close(self) -> None:
        """Stop the Ray instance this executor started, or leave the cluster it connected to."""
        if self._started and self.ray.is_initialized():
            self.ray.shutdown()
        self._started = False

    def __enter__(self) -> RayExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def map(self, fn: Callable[..., Any], tasks: Sequence[Any], shared: Any = None) -> Iterator[tuple[int, Any]]:
        """(index, result or TaskFailed) as tasks finish. `shared` (put in Ray's object store once, read once per
        worker process) is passed as fn(shared, task) when given."""
        if not tasks:
            return
        self._connect()
        ray = self.ray
        if self.address is None:  # (on a cluster, only when asked: the tasks below would start them as soon)
            self.warm(fn, min(len(tasks), self.workers))
        remote = ray.remote(num_cpus=1, max_retries=0)(_run)
        fn_ref = ray.put(fn)
        box = None if shared is None else (ray.put(shared),)  # in a tuple: handed to the task unresolved
        pending = {remote.remote(fn_ref, task, box): i for i, task in enumerate(tasks)}
        try:
            while pending:
                done, _ = ray.wait(list(pending), num_returns=1)
                for ref in done:
                    i = pending.pop(ref)
                    yield i, _result(ray, i, ref, tasks[i])
        except BaseException:
            for ref in pending:  # Ctrl-C, SIGTERM or a bug: nothing more runs
                ray.cancel(ref, force=True)
            # Until their workers are gone: what they were writing is removed after this, not beside them.
            if pending:
                ray.wait(list(pending), num_returns=len(pending), timeout=CANCEL_WAIT_S)
            raise


def _result(ray: Any, i: int, ref: Any, task: Any) -> Any:
    try:
        value = ray.get(ref)
    except ray.exceptions.RayTaskError as e:
        cause = e.as_instanceof_cause()  # the task's own exception (a bug): raised here as there
        raise cause from None
    except (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError, ray.exceptions.OutOfMemoryError) as e:
        # The machine, not the input, failed this one: say so, naming its file (a recording's task has a path),
        # and let the others' results stand.
        what = getattr(task, "path", None) or f"task {i}"
        return TaskFailed(i, f"{what}: the Ray worker running it died: {_first_line(e)}")
    return TaskFailed(i, value.message) if isinstance(value, _Failure) else value


def _host(address: str) -> str:
    return address.rpartition(":")[0].strip("[]") if ":" in address else address


def _reachable(address: str) -> None:
    """A quick look at --address's port: Ray itself retries an unreachable cluster for minutes."""
    host, _, port = address.rpartition(":")
    if not host or not port.isdigit():
        raise WorkbenchError(f"--address must be HOST:PORT (the Ray head's GCS port, 6379 by default), not {address!r}")
    try:
        socket.create_connection((host.strip("[]"), int(port)), timeout=5).close()
    except OSError as e:
        raise WorkbenchError(f"no Ray cluster at --address {address}: {e.strerror or e}") from None


def _modules(fn: Callable[..., Any]) -> tuple[str, ...]:
    """The modules that define a task function and the functions it was bound to (functools.partial): what its
    first call imports."""
    out, todo = [], [fn]
    while todo:
        f = todo.pop()
        if isinstance(f, partial):
            todo += [f.func, *f.args, *f.keywords.values()]
        elif callable(f) and isinstance(getattr(f, "__module__", None), str) and f.__module__ != "__main__":
            out.append(f.__module__)
    return tuple(dict.fromkeys(out))


def _warm_up(n: int, modules: tuple[str, ...]) -> None:
    """In a new worker: the task function's modules (and so what they import: a task's first call would load the
    same), then a short wait so that n of these run on n workers at once."""
    import importlib
    import time

    for module in modules:
        try:
            importlib.import_module(module)
        except Exception:  # noqa: BLE001 - best effort: a function pickled by value (a script's, a test's) has no
            pass  # module to import, and one that fails to import fails its first task, where that is reported
    time.sleep(0.2 if n > 1 else 0.0)


def _first_line(e: BaseException) -> str:
    return next((line.strip() for line in str(e).splitlines() if line.strip()), type(e).__name__)


_SHARED: dict[str, Any] = {}  # per worker process: each shared object, read from the object store once


def _run(fn: Callable[..., Any], task: Any, box: tuple[Any] | None) -> Any:
    """In the Ray worker: one thread for every runtime, then the task, a WorkbenchError as a _Failure."""
    import cv2

    cv2.setNumThreads(1)
    if "torch" in sys.modules:  # a torch imported later reads OMP_NUM_THREADS=1
        sys.modules["torch"].set_num_threads(1)
    if box is None:
        return _call(fn, task)
    import ray

    key = box[0].hex()
    if key not in _SHARED:
        _SHARED.clear()  # the previous command's objects
        _SHARED[key] = ray.get(box[0])
    return _call(lambda t: fn(_SHARED[key], t), task)
