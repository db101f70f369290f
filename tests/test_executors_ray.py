"""--executor ray on a local Ray instance this module starts (2 CPUs) and stops: the protocol, one thread per task,
Ctrl-C, and `ingest` and `evaluate` giving the bytes and numbers of --executor local."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import shutil
import sys
import time
from pathlib import Path

import pytest

from tests import test_executors
from tests.cli_helpers import error_with_topics, one_line_error, run
from tests.ray_nodes import Nodes
from tests.test_executors import square
from workbench.executors import TaskFailed

pytestmark = pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="needs Ray: pip install '.[ray]'")


@pytest.fixture(scope="module")
def cluster():
    """A RayExecutor on a local 2-CPU instance and its address (what the commands below join)."""
    import ray.cloudpickle

    from workbench.executors.ray_cluster import RayExecutor

    # The tasks below are this module's functions, which Ray's workers cannot import (tests/ is no package).
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    ray.cloudpickle.register_pickle_by_value(test_executors)  # `square`, shared with the local executors' tests
    executor = RayExecutor(workers=2)
    address = executor.connect()
    yield executor, address
    executor.close()


def plus(shared: dict, x: int) -> tuple[int, int, int]:
    return shared["base"] + x, os.getpid(), id(shared)


def meet(folder: str) -> dict:
    """Wait (a minute at most) for the other task to be running too; the threads this task may use."""
    import cv2
    import torch

    Path(folder, str(os.getpid())).touch()
    t0 = time.monotonic()
    while len(os.listdir(folder)) < 2 and time.monotonic() - t0 < 60:
        time.sleep(0.05)
    return {"met": len(os.listdir(folder)) >= 2, "omp": os.environ.get("OMP_NUM_THREADS"),
            "torch": torch.get_num_threads(), "cv2": cv2.getNumThreads()}


def die(x: int) -> int:
    if x == 1:
        os.kill(os.getpid(), 9)  # as the kernel's out-of-memory killer would
    return x


def nap(s: float) -> float:
    time.sleep(s)
    return s


def test_every_task_once_and_a_bad_input_beside_the_others(cluster):
    executor, _ = cluster
    out = dict(executor.map(square, [0, 1, 2, 3, 4]))
    assert sorted(out) == [0, 1, 2, 3, 4]
    assert out[2] == TaskFailed(2, "rec2.mcap: damaged")
    assert [out[i] for i in (0, 1, 3, 4)] == [0, 1, 9, 16]
    assert executor.workers == 2


def test_a_bug_is_raised_as_itself(cluster):
    executor, _ = cluster
    with pytest.raises(ValueError, match="a bug"):
        list(executor.map(square, [0, 99, 1]))


def test_a_worker_that_dies_fails_its_task_only(cluster):
    executor, _ = cluster
    out = dict(executor.map(die, [0, 1, 2]))
    assert out[0] == 0 and out[2] == 2
    assert isinstance(out[1], TaskFailed) and out[1].message.startswith("task 1: the Ray worker running it died")


def test_shared_is_read_once_per_worker(cluster):
    executor, _ = cluster
    out = dict(executor.map(plus, list(range(8)), shared={"base": 100}))
    assert [out[i][0] for i in range(8)] == [100 + i for i in range(8)]
    per_worker: dict[int, set[int]] = {}
    for _, pid, ident in out.values():
        per_worker.setdefault(pid, set()).add(ident)
    assert all(len(idents) == 1 for idents in per_worker.values())


def test_two_tasks_run_at_once_each_on_one_thread(cluster, tmp_path):
    executor, _ = cluster
    out = dict(executor.map(meet, [str(tmp_path), str(tmp_path)]))
    assert all(r == {"met": True, "omp": "1", "torch": 1, "cv2": 1} for r in out.values()), out


def test_ctrl_c_cancels_the_remaining_tasks(cluster):
    executor, _ = cluster
    # Naps far longer than the limit: uncancelled, they would hold both CPUs for 600 s; cancelled, the next map
    # waits only for fresh workers, which a machine loaded by a second test worker can take a minute or more to
    # start (a 60 s limit with 120 s naps failed so in CI).
    it = executor.map(nap, [0.0, 600.0, 600.0, 600.0])
    assert next(it) == (0, 0.0)
    with pytest.raises(KeyboardInterrupt):
        it.throw(KeyboardInterrupt)
    t0 = time.monotonic()
    assert dict(executor.map(nap, [0.0, 0.0])) == {0: 0.0, 1: 0.0}  # the CPUs are free again
    assert time.monotonic() - t0 < 300


def test_the_warm_up_imports_the_task_functions_modules_and_never_fails():
    from functools import partial

    from workbench.executors.ray_cluster import _modules, _warm_up
    from workbench.ingest.fleet import ingest_shard

    # A wrapper bound to the task function (as a benchmark's clock is): the function's module, not the wrapper's.
    assert set(_modules(partial(partial(plus, {}), ingest_shard))) == {__name__, "workbench.ingest.fleet"}
    # (not `print`: Ray wraps it in a process that has started Ray)
    assert set(_modules(partial(ingest_shard, progress=json.dumps))) == {"workbench.ingest.fleet", "json"}
    _warm_up(1, ("no_such_module_anywhere", "json"))  # a module pickled by value is not importable: no error


def test_an_unreachable_address_is_a_one_line_error(fleet, tmp_path):
    recs, _ = fleet
    res = run("ingest", recs[0], "--out", tmp_path / "ds", "--executor", "ray", "--address", "127.0.0.1:9")
    one_line_error(res, "no Ray cluster at --address 127.0.0.1:9")


def digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def fleet(make_recording, tmp_path_factory):
    """Three short walks ingested with --executor local (2 processes): the bytes Ray must give."""
    recs = [make_recording(t, duration=4.0, seed=40 + i) for i, t in enumerate(("concrete", "grass", "marble_rocks"))]
    local = tmp_path_factory.mktemp("ray-fleet") / "local"
    res = run("ingest", *recs, "--terrain", "concrete", "--out", local, "--jobs", "2", "--quiet")
    assert res.returncode == 0, res.stderr
    return recs, local


def test_ray_ingest_is_byte_identical_to_local(cluster, fleet, tmp_path):
    _, address = cluster
    recs, local = fleet
    out = tmp_path / "ray"
    res = run("ingest", *recs, "--terrain", "concrete", "--out", out, "--executor", "ray", "--address", address,
              "--quiet")
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    assert digest(out) == digest(local)


def test_a_recording_failing_mid_fleet_keeps_the_others_and_resume_completes(cluster, fleet, tmp_path):
    _, address = cluster
    recs, local = fleet
    copies = []
    for r in recs:  # in one folder, so that the dataset records the same paths on every run
        copies.append(tmp_path / r.name)
        shutil.copyfile(r, copies[-1])
    clean = tmp_path / "clean"
    assert run("ingest", *copies, "--terrain", "concrete", "--out", clean, "--quiet").returncode == 0
    copies[1].write_bytes(recs[1].read_bytes()[:2000])  # cut inside the first chunk: nothing of it is readable
    out = tmp_path / "ds"
    args = ["ingest", *copies, "--terrain", "concrete", "--out", out, "--executor", "ray", "--address", address,
            "--quiet"]
    error_with_topics(run(*args), [str(copies[1]), "the 2 other shards are kept in", "--resume"], [], None)
    building = tmp_path / ".ds.incomplete"
    assert not out.exists()
    assert sorted(p.name for p in (building / "shards").iterdir()) == ["00000", "00002"]
    shutil.copyfile(recs[1], copies[1])  # the operator replaces the damaged copy
    res = run(*args, "--resume")
    assert res.returncode == 0, res.stderr
    assert digest(out) == digest(clean) and not building.exists()


EVALUATE = ("evaluate", "--env", "1", "--methods", "geometric,patern-", "--quick", "--trials", "2", "--quiet")


def evaluate_json(model: Path, known: list[Path], work: Path, out: Path, *flags: str) -> dict:
    """`evaluate --json`'s result, less what says where and how long it ran (checked: the executor's name)."""
    res = run(*EVALUATE, "--model", model, "--known", *known, "--work", work, "--json", out, *flags)
    assert res.returncode == 0, res.stderr
    table = json.loads(out.read_text())
    assert table["provenance"].pop("executor") == ("ray" if "ray" in flags else "local")
    assert 0 <= table["provenance"].pop("trials_s") <= table["provenance"].pop("wall_s")
    assert len(table["per_trial"]) == 4
    return table


@pytest.fixture(scope="module")
def local_table(trained_model, known_datasets, tmp_path_factory) -> tuple[dict, Path]:
    """--executor local's result, and the work folder every run shares (its labeled walks made once)."""
    folder = tmp_path_factory.mktemp("evaluate")
    return evaluate_json(trained_model, known_datasets, folder / "work", folder / "local.json"), folder / "work"


def test_ray_evaluate_gives_the_numbers_of_local(cluster, local_table, trained_model, known_datasets, tmp_path):
    _, address = cluster
    local, work = local_table
    table = evaluate_json(trained_model, known_datasets, work, tmp_path / "ray.json", "--executor", "ray",
                          "--address", address)
    assert table == local


def test_ray_evaluate_across_nodes_gives_the_numbers_of_local(local_table, trained_model, known_datasets, tmp_path):
    """On a cluster started as on machines of its own (`ray start --head`, `ray start --address`), the head
    without CPUs: every trial runs on the other node, from the worlds and model the command put in the head's
    object store, with the workbench that node imports."""
    local, work = local_table
    with Nodes() as nodes:
        nodes.start(cpus=0)
        nodes.start(cpus=1)
        table = evaluate_json(trained_model, known_datasets, work, tmp_path / "ray.json", "--executor", "ray",
                              "--address", nodes.address)
    assert table == local
