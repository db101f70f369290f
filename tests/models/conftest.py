"""Fixtures: the known-terrain sample logs ingested once, and PATERN⁻ trained on them once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from workbench.cli import main

ROOT = Path(__file__).resolve().parents[2]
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
