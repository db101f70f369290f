"""The executor protocol with Inline and Local: every task's result, a bad input as a TaskFailed beside the
others' results, a bug raised, shared data sent to each worker once, and --executor's own mistakes."""

from __future__ import annotations

import json
import os
import sys

import pytest

from workbench.errors import WorkbenchError
from workbench.executors import Inline, Local, TaskFailed, make_executor
from workbench.executors.base import worker_threads


def square(x: int) -> int:
    if x == 2:
        raise WorkbenchError("damaged", f"rec{x}.mcap")
    if x == 99:
        raise ValueError("a bug")
    return x * x


class Shared:
    """Counts its pickles in the process that makes them (the driver)."""
    pickled = 0

    def __init__(self, base: int):
        self.base = base

    def __getstate__(self) -> dict:
        Shared.pickled += 1
        return vars(self)


def plus(shared: Shared, x: int) -> tuple[int, int, int]:
    return shared.base + x, os.getpid(), id(shared)


def torch_sum(x: int) -> float:
    import torch

    return float(torch.ones(64, 64).matmul(torch.ones(64, 64)).sum()) + x


EXECUTORS = [Inline(), Local(1), Local(2)]


@pytest.mark.parametrize("executor", EXECUTORS, ids=["inline", "local1", "local2"])
def test_every_task_once_and_a_bad_input_beside_the_others(executor):
    out = dict(executor.map(square, [0, 1, 2, 3, 4]))
    assert sorted(out) == [0, 1, 2, 3, 4]
    assert out[2] == TaskFailed(2, "rec2.mcap: damaged")
    assert [out[i] for i in (0, 1, 3, 4)] == [0, 1, 9, 16]


@pytest.mark.parametrize("executor", EXECUTORS, ids=["inline", "local1", "local2"])
def test_a_bug_is_raised(executor):
    with pytest.raises(ValueError, match="a bug"):
        list(executor.map(square, [0, 99, 1]))


def test_no_tasks_no_results():
    assert list(Local(2).map(square, [])) == []


@pytest.mark.parametrize("executor", EXECUTORS, ids=["inline", "local1", "local2"])
def test_shared_is_passed_first_and_sent_to_each_worker_once(executor):
    Shared.pickled = 0
    out = dict(executor.map(plus, list(range(8)), shared=Shared(100)))
    assert [out[i][0] for i in range(8)] == [100 + i for i in range(8)]
    per_worker = {pid: {ident for _, p, ident in out.values() if p == pid} for _, pid, _ in out.values()}
    assert all(len(idents) == 1 for idents in per_worker.values())  # one copy per worker, read by all its tasks
    assert Shared.pickled <= executor.workers  # with the workers' start, never with each task


def test_workers_start_safely_after_torch_ran_threads():
    # Forking a process whose torch ran its OpenMP team hangs the children; Local starts them from a server then.
    import torch

    torch.ones(256, 256).matmul(torch.ones(256, 256))
    assert "torch" in sys.modules
    assert sorted(dict(Local(2).map(torch_sum, [0, 1, 2])).values()) == [262144.0, 262145.0, 262146.0]


def threads_seen(_: int) -> tuple[int, int, int]:
    import cv2
    import torch

    return torch.get_num_threads(), cv2.getNumThreads(), os.getpid()


def test_local_workers_share_the_cores_rather_than_each_taking_all():
    cores = len(os.sched_getaffinity(0))
    seen = dict(Local(2).map(threads_seen, [0, 1, 2, 3])).values()
    assert {(t, c) for t, c, _ in seen} == {(max(1, cores // 2), max(1, cores // 2))}
    assert worker_threads(1) == cores and worker_threads(3 * cores) == 1


# In a fresh interpreter (no torch: Local forks), after OpenCV's thread pool has run in the parent. A forked
# worker's own cv2.setNumThreads then waited forever (the pool's condition variables expect the parent's threads).
FORK_AFTER_OPENCV = """
import json, os, cv2, numpy as np
from workbench.executors import Local
def seen(_):
    return cv2.getNumThreads(), os.getpid()
cv2.GaussianBlur(np.zeros((1500, 1500, 3), np.uint8), (9, 9), 0)
before = cv2.getNumThreads()
out = dict(Local(2).map(seen, [0, 1, 2, 3]))
threads, workers = sorted({t for t, _ in out.values()}), len({p for _, p in out.values()})
print(json.dumps([threads, workers, before == cv2.getNumThreads()]))
"""


def test_workers_fork_safely_after_opencv_ran_its_threads():
    import subprocess

    cores = len(os.sched_getaffinity(0))
    res = subprocess.run([sys.executable, "-c", FORK_AFTER_OPENCV], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    threads, workers, restored = json.loads(res.stdout)
    assert threads == [max(1, cores // 2)] and workers >= 1 and restored


def test_executor_mistakes_are_one_line_errors():
    with pytest.raises(WorkbenchError, match="unknown executor 'dask'"):
        make_executor("dask")
    with pytest.raises(WorkbenchError, match="--address is for --executor ray"):
        make_executor("local", address="127.0.0.1:6379")
    with pytest.raises(WorkbenchError, match="--jobs must be at least 1"):
        make_executor("local", jobs=0)


def test_ray_missing_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(WorkbenchError) as e:
        make_executor("ray")
    assert str(e.value) == "--executor ray needs Ray: pip install 'workbench[ray]'"


def test_rrd_needs_the_trials_in_this_process(tmp_path):
    from tests.cli_helpers import one_line_error, run

    (tmp_path / "model").mkdir()
    (tmp_path / "known").mkdir()
    res = run("evaluate", "--model", tmp_path / "model", "--known", tmp_path / "known", "--jobs", "2",
              "--rrd", tmp_path / "t.rrd")
    one_line_error(res, "--rrd", "--executor local --jobs 1")
