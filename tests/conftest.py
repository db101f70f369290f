"""Shared fixtures: small recordings made on the fly with the project's own simulator, and the sample logs
ingested and trained on, cached per session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from workbench.cli import main

ROOT = Path(__file__).resolve().parents[1]

os.environ.setdefault("RERUN_ANALYTICS", "false")

# The slow tier, left out by the edit loop's `pytest -m "not slow"` (CI runs every test): tests that need a trained
# model, adaptation or closed-loop evaluation (by the fixtures they use), and the modules that simulate, render or
# ingest whole recordings (5-110 s each, measured with --durations=0 on 2 cores).
SLOW_FIXTURES = {"trained_model", "known_datasets", "adapted", "novel_sources", "heldout_sets", "fake_plus",
                 "quick_tables", "rca"}
SLOW_MODULES = {"test_cli.py", "test_recordings.py", "ingest/test_inputs.py", "ingest/test_pipeline.py",
                "ingest/test_sample_logs.py", "ingest/test_spot_ros2.py", "ingest/test_camera_duplicates.py",
                "sim/test_simulate.py", "sim/test_profiles.py", "ros/test_reader.py", "evaluate/test_worlds.py",
                "evaluate/test_reference.py", "evaluate/test_deploy.py", "evaluate/test_closed_loop.py"}


def pytest_collection_modifyitems(config, items):
    tests = Path(__file__).parent
    for item in items:
        module = item.path.relative_to(tests).as_posix() if item.path.is_relative_to(tests) else ""
        if module in SLOW_MODULES or SLOW_FIXTURES & set(getattr(item, "fixturenames", ())):
            item.add_marker(pytest.mark.slow)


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
    root = tmp_path_factory.mktemp("known")
    out = []
    for terrain, rec in KNOWN.items():
        path = root / terrain
        assert main(["ingest", str(ROOT / "recordings" / rec), "--terrain", terrain, "--out", str(path), "--quiet"]) == 0
        out.append(path)
    return out


@pytest.fixture(scope="session")
def prefs_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("prefs") / "prefs.toml"
    p.write_text('order = ["concrete", "grass", "marble_rocks"]\n')
    return p


@pytest.fixture(scope="session")
def trained_model(known_datasets, prefs_file, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("model") / "patern-"
    assert main(["train", *map(str, known_datasets), "--preferences", str(prefs_file), "--out", str(out),
                 "--quiet"]) == 0
    return out
