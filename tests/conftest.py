"""Shared fixtures: small recordings made on the fly with the project's own simulator, and the sample logs
ingested and trained on, cached per session."""

from __future__ import annotations

import fcntl
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path

import pytest

from workbench.cli import main

ROOT = Path(__file__).resolve().parents[1]

os.environ.setdefault("RERUN_ANALYTICS", "false")
# Hashes verified by the tests' loads go to a cache of this run's own, not the user's (~/.cache/workbench).
os.environ.setdefault("WORKBENCH_HASH_CACHE", os.path.join(tempfile.gettempdir(),
                                                           f"workbench-tests-{os.getpid()}-hashes.sqlite3"))

# The slow tier, left out by the edit loop's `pytest -m "not slow"` (CI runs every test): tests that need a trained
# model, adaptation or closed-loop evaluation (by the fixtures they use), and the modules that simulate, render or
# ingest whole recordings (5-110 s each, measured with --durations=0 on 2 cores).
SLOW_FIXTURES = {"trained_model", "known_datasets", "adapted", "novel_sources", "heldout_sets", "fake_plus",
                 "quick_tables", "rca"}
SLOW_MODULES = {"test_cli.py", "test_recordings.py", "ingest/test_inputs.py", "ingest/test_pipeline.py",
                "ingest/test_sample_logs.py", "ingest/test_spot_ros2.py", "ingest/test_camera_duplicates.py",
                "test_fuzz.py",
                "sim/test_simulate.py", "sim/test_profiles.py", "ros/test_reader.py", "evaluate/test_worlds.py",
                "evaluate/test_reference.py", "evaluate/test_deploy.py", "evaluate/test_closed_loop.py",
                "test_robots.py"}


# `make test` runs on two pytest-xdist workers, `--dist loadfile --no-loadscope-reorder`. A unit of work, run whole
# by one worker, is a test file (its module-scoped fixtures made once), except that each folder in SHARED_UNITS is
# one unit: its files share package-scoped fixtures (PATERN⁺'s adaptation, ~100 s) that a second worker would make
# again. (xdist's own `--dist loadgroup` groups nothing under pytest 9.2: pytest-xdist issue 1386.) The longest
# units are handed out first, the rest as workers free up: measured on 2 cores, the quick tables and the runs that
# reuse their work folder ~400 s, evaluate's extra rows (ablations, other world, supplement, round 2) ~300 s,
# tests/adapt ~300 s, the robots' end-to-end file ~300 s, no other file two minutes.
SHARED_UNITS = ("tests/adapt",)
FIRST_UNITS = ("tests/evaluate/test_evaluate_cli.py", "tests/evaluate/test_evaluate_rows.py", "tests/adapt",
               "tests/test_robots.py", "tests/test_executors_ray.py")


def unit_of(nodeid: str) -> str:
    path = nodeid.split("::", 1)[0]
    return next((unit for unit in SHARED_UNITS if path.startswith(unit + "/")), path)


@pytest.hookimpl(optionalhook=True)  # an xdist hook: without xdist installed it is never called
def pytest_xdist_make_scheduler(config, log):
    if config.getvalue("dist") != "loadfile":
        return None  # xdist's own scheduler
    from xdist.scheduler import LoadFileScheduling

    class Units(LoadFileScheduling):
        def _split_scope(self, nodeid: str) -> str:  # the scheduler's unit of a test: what its subclasses override
            return unit_of(nodeid)

    return Units(config, log)


def pytest_collection_modifyitems(config, items):
    tests = Path(__file__).parent
    for item in items:
        module = item.path.relative_to(tests).as_posix() if item.path.is_relative_to(tests) else ""
        if module in SLOW_MODULES or SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)
    if hasattr(config, "workerinput"):  # an xdist worker: the scheduler hands out units in this order
        # A stable sort: within a unit, and among the rest, the collection order (a module's tests together).
        items.sort(key=lambda item: FIRST_UNITS.index(u) if (u := unit_of(item.nodeid)) in FIRST_UNITS
                   else len(FIRST_UNITS))


def made_once(tmp_path_factory, name: str, make: Callable[[Path], None]) -> Path:
    """The folder `name`, filled by make(folder) once per run. Under pytest-xdist each worker is a session of its
    own: the first worker to need it makes it in the run's shared temporary folder, under a lock, and the others
    wait for it and read it, rather than each making the same files (the trained model: the same bits, per worker)."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        path = tmp_path_factory.mktemp(name)
        make(path)
        return path
    root = tmp_path_factory.getbasetemp().parent  # the run's: each worker's basetemp is a folder in it
    path, done = root / name, root / f".{name}.done"
    with open(root / f".{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes, also when make() fails
        if not done.exists():
            if path.exists():  # left by a worker whose make() failed: made again, as from the start
                shutil.rmtree(path)
            path.mkdir()
            make(path)
            done.touch()
    return path


@pytest.fixture(scope="session")
def make_recording(tmp_path_factory):
    """make_recording(scenario, duration=4, seed=0, fmt="mcap", lighting="day", **config) -> Path, cached."""
    from workbench.sim.simulate import SimConfig, simulate

    root = tmp_path_factory.mktemp("recordings")
    cache: dict[tuple, Path] = {}

    def make(scenario: str, duration: float = 4.0, seed: int = 0, fmt: str = "mcap", lighting: str = "day",
             **overrides) -> Path:
        key = (scenario, duration, seed, fmt, lighting, tuple(sorted(overrides.items())))
        if key not in cache:
            ext = ".bag" if fmt == "bag" else ".mcap"
            path = root / f"{scenario}-{lighting}-{seed}-{duration:g}-{fmt}-{len(cache)}{ext}"
            simulate(SimConfig(scenario, duration=duration, seed=seed, format=fmt, lighting=lighting, **overrides), path)
            cache[key] = path
        return cache[key]

    return make


# The known-terrain sample logs ingested once, and PATERN⁻ trained on them once per session.
KNOWN = {"concrete": "concrete_day.mcap", "grass": "grass_day.bag", "marble_rocks": "marble_rocks_day.mcap"}


@pytest.fixture(scope="session")
def known_datasets(tmp_path_factory) -> list[Path]:
    def make(root: Path) -> None:
        for terrain, rec in KNOWN.items():
            assert main(["ingest", str(ROOT / "recordings" / rec), "--terrain", terrain, "--out", str(root / terrain),
                         "--quiet"]) == 0

    root = made_once(tmp_path_factory, "known", make)
    return [root / terrain for terrain in KNOWN]


@pytest.fixture(scope="session")
def prefs_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("prefs") / "prefs.toml"
    p.write_text('order = ["concrete", "grass", "marble_rocks"]\n')
    return p


@pytest.fixture(scope="session")
def trained_model(known_datasets, prefs_file, tmp_path_factory) -> Path:
    def make(root: Path) -> None:
        assert main(["train", *map(str, known_datasets), "--preferences", str(prefs_file), "--out",
                     str(root / "patern-"), "--quiet"]) == 0

    return made_once(tmp_path_factory, "model", make) / "patern-"
