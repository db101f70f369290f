"""Shared fixtures: small recordings made on the fly with the project's own simulator, cached per session."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

os.environ.setdefault("RERUN_ANALYTICS", "false")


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
