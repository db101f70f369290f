"""model.json's input paths resolve from anywhere: recorded relative to the model folder, found from another
directory and with model and data moved together, noted (never used) where the bytes are not the model's; a model
written before still finds its data from where it was trained."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from tests.datasets.conftest import make_content, write
from workbench.cli import main
from workbench.models import load
from workbench.models.data import find_dataset
from workbench.viz.scene import known_data, load_models


@pytest.fixture
def trained_here(tmp_path, monkeypatch) -> Path:
    """A model trained in tmp/work from relative paths (one epoch: what is tested is where it points)."""
    work = tmp_path / "work"
    write(work / "data" / "walk", make_content(n=60, unlabeled=False))
    (work / "prefs.toml").write_text('order = ["concrete", "grass", "gravel"]\n')
    monkeypatch.chdir(work)
    assert main(["train", "data/walk", "--preferences", "prefs.toml", "--out", "m", "--epochs", "1", "--quiet"]) == 0
    (tmp_path / "elsewhere").mkdir()
    return work / "m"


def _known(model: Path) -> tuple[list[str] | None, list[str]]:
    known, notes = known_data(load_models([str(model)]), None, 10)
    return (known.paths if known is not None else None), notes


def test_paths_are_recorded_relative_to_the_model_and_resolve_from_anywhere(trained_here, monkeypatch):
    raw = json.loads((trained_here / "model.json").read_text())
    assert raw["paths"] == "relative to the model folder"
    assert raw["datasets"][0]["path"] == "../data/walk" and raw["preferences_file"] == "../prefs.toml"
    monkeypatch.chdir(trained_here.parent.parent / "elsewhere")
    walk = trained_here.parent / "data" / "walk"
    ref = load(trained_here).meta.datasets[0]
    assert ref.path == str(walk) and find_dataset(ref) == (walk, "")
    assert _known(trained_here) == ([str(walk)], [])


def test_a_model_moved_with_its_data_finds_it(trained_here, monkeypatch):
    moved = shutil.move(trained_here.parent, trained_here.parent.parent / "moved")
    monkeypatch.chdir(trained_here.parent.parent / "elsewhere")
    assert _known(Path(moved) / "m") == ([str(Path(moved) / "data" / "walk")], [])
    # Saved again elsewhere, it still points at the same data.
    load(Path(moved) / "m").save(Path(moved) / "copy")
    assert load(Path(moved) / "copy").meta.datasets[0].path == str(Path(moved) / "data" / "walk")


def test_a_dataset_of_other_bytes_is_noted_and_not_used(trained_here, monkeypatch):
    walk = trained_here.parent / "data" / "walk"
    write(walk, make_content(seed=5, n=60, unlabeled=False), force=True)  # re-made: same name, other samples
    found, why = find_dataset(load(trained_here).meta.datasets[0])
    assert found is None and why.startswith(str(walk)) and "not the dataset the model saw" in why
    paths, notes = _known(trained_here)
    assert paths is None and any(n.startswith(f"{walk}: not the dataset the model saw") for n in notes)


def test_an_old_model_finds_its_data_from_where_it_was_trained(trained_here, monkeypatch):
    """Before paths were relative to the model folder, model.json kept them as given on the command line."""
    raw = json.loads((trained_here / "model.json").read_text())
    del raw["paths"]
    raw["datasets"][0]["path"] = "data/walk"
    (trained_here / "model.json").write_text(json.dumps(raw))
    walk = trained_here.parent / "data" / "walk"
    assert _known(trained_here) == ([str(walk)], [])  # run from where it was trained
    monkeypatch.chdir(trained_here.parent.parent / "elsewhere")
    found, why = find_dataset(load(trained_here).meta.datasets[0])
    assert found is None and why.endswith("elsewhere/data/walk: not found")
    paths, notes = _known(trained_here)  # no known data: a note, not an error
    assert paths is None and "not found" in notes[0] and "--known" in notes[0]
