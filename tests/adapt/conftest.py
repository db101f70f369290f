"""The adaptation tests' shared data, made once for the package: the novel sources, fresh labeled recordings
held out from adaptation with their true ranking, and one full PATERN⁺ run that measures itself on them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from workbench.cli import main

ROOT = Path(__file__).resolve().parents[2] / "recordings"
SAMPLE_LOGS = ("pebble_pavement", "bush", "grass_night", "mud")  # the committed novel sample logs
# The true ranking of the held-out terrains: pebble pavement is as good as concrete (it feels like it).
TRUTH = 'order = [["concrete", "pebble_pavement"], "grass", "marble_rocks"]\n'


@pytest.fixture(scope="package")
def novel_sources(make_recording, tmp_path_factory) -> dict[str, Path]:
    """The committed novel sample logs, and simulated night, shadowed and fresh daylight recordings."""
    root = tmp_path_factory.mktemp("novel")
    out = {"pebble_pavement": ROOT / "pebble_pavement_day.mcap", "bush": ROOT / "bush_day.mcap",
           "grass_night": ROOT / "grass_night.mcap", "mud": ROOT / "mud_day.mcap",
           "concrete_night": make_recording("concrete", duration=12.0, seed=31, lighting="night"),
           "concrete_shadows": make_recording("concrete", duration=12.0, seed=32, shadows=True),
           "grass_fresh": make_recording("grass", duration=12.0, seed=33)}
    for name, rec in out.items():  # ingest once here: the dry runs and the full run share them
        assert main(["ingest", str(rec), "--out", str(root / name), "--quiet"]) == 0
    return {name: root / name for name in out}


@pytest.fixture(scope="package")
def heldout_sets(make_recording, tmp_path_factory) -> dict[str, Path]:
    """Fresh labeled recordings (seeds no other test uses) of a novel and a known terrain."""
    root = tmp_path_factory.mktemp("heldout")
    for terrain, seed in (("pebble_pavement", 41), ("marble_rocks", 42)):
        rec = make_recording(terrain, duration=8.0, seed=seed)
        assert main(["ingest", str(rec), "--terrain", terrain, "--out", str(root / terrain), "--quiet"]) == 0
    return {t: root / t for t in ("pebble_pavement", "marble_rocks")}


@pytest.fixture(scope="package")
def truth_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("truth") / "truth.toml"
    p.write_text(TRUTH)
    return p


@pytest.fixture(scope="package")
def adapted(trained_model, known_datasets, novel_sources, heldout_sets, truth_file, tmp_path_factory):
    """(PATERN⁺ folder, report) of the default rule on every novel source, measured on the held-out sets."""
    out = tmp_path_factory.mktemp("plus") / "patern+"
    report = out.with_name("report.json")
    argv = ["adapt", str(trained_model), "--known", *map(str, known_datasets),
            "--novel", *map(str, novel_sources.values()), "--out", str(out), "--report", str(report),
            "--heldout", *map(str, heldout_sets.values()), "--truth", str(truth_file), "--quiet"]
    assert main(argv) == 0
    return out, json.loads(report.read_text())
