"""describe(), and one-line errors for datasets that are missing, corrupt or too new."""

from __future__ import annotations

import json

import numpy as np
import pytest

from workbench.datasets import FORMAT_VERSION, describe, format_describe, load
from workbench.errors import WorkbenchError

from .conftest import drop_checksums, make_content, write


def test_describe(tmp_path, content):
    out = write(tmp_path / "ds", content)
    d = describe(load(out))
    json.dumps(d, allow_nan=False)
    assert {"n_samples", "per_terrain", "feature_groups", "sources", "n_views", "n_features", "path"} <= set(d)
    assert d["n_samples"] == 20 and d["n_views"] == 3 and d["n_features"] == 5 and d["path"] == str(out)
    assert d["feature_groups"] == {"inertial": True, "joints": True, "feet": False}
    assert d["per_terrain"]["null"] == 2 and sum(d["per_terrain"].values()) == 20
    assert list(d["per_terrain"])[-1] == "null"
    assert d["sources"][1] == {"path": "rec0-1.mcap", "sha256": content.sources[1].sha256, "format": "mcap",
                               "duration_s": 12.5, "n_samples": int((content.rows["source"] == 1).sum()),
                               "dropped": {"no_image": 1}, "warnings": ["warning 1"]}
    text = format_describe(d)
    assert "unlabeled 2" in text and "no feet" in text and "rec0-1.mcap" in text


def test_describe_all_labeled(tmp_path):
    d = describe(load(write(tmp_path / "ds", make_content(unlabeled=False))))
    assert "null" not in d["per_terrain"]


def _error(path) -> str:
    with pytest.raises(WorkbenchError) as e:
        load(path)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def test_missing_and_not_a_dataset(tmp_path):
    assert str(tmp_path / "nope") in _error(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    msg = _error(tmp_path / "empty")
    assert str(tmp_path / "empty") in msg and "info.json" in msg


@pytest.mark.parametrize("text,words", [
    ("{not json", "not valid JSON"),
    ("[1, 2]", "must be an object"),
    ('{"format": "something-else", "version": 1}', "not a workbench dataset"),
])
def test_garbage_info_json(tmp_path, content, text, words):
    out = write(tmp_path / "ds", content)
    (out / "info.json").write_text(text)
    msg = _error(out)
    assert str(out / "info.json") in msg and words in msg


def _edit_info(out, **changes):
    info = json.loads((out / "info.json").read_text())
    info.update(changes)
    (out / "info.json").write_text(json.dumps(info))


def test_newer_version(tmp_path, content):
    out = write(tmp_path / "ds", content)
    _edit_info(out, version=99)
    msg = _error(out)
    assert str(out / "info.json") in msg
    assert f"dataset format version 99 is newer than this workbench reads ({FORMAT_VERSION})" in msg


def test_files_must_stay_inside(tmp_path, content):
    out = write(tmp_path / "ds", content)
    _edit_info(out, files={"samples": "../x.parquet", "patches": "patches.npy", "views": "views.npy"})
    assert "plain file name" in _error(out)


def test_truncated_patches(tmp_path, content):
    out = write(tmp_path / "ds", content)
    data = (out / "patches.npy").read_bytes()
    (out / "patches.npy").write_bytes(data[: len(data) // 2])
    assert str(out / "patches.npy") in _error(out)


def test_patches_disagree_with_n_samples(tmp_path, content):
    out = write(tmp_path / "ds", content)
    np.save(out / "patches.npy", np.zeros((19, 3, 64, 64, 3), np.uint8))
    msg = _error(out)
    assert str(out / "patches.npy") in msg and "info.json records" in msg  # its size, first
    drop_checksums(out)  # the shape is checked as well (and is all an older dataset is checked by)
    msg = _error(out)
    assert str(out / "patches.npy") in msg and "(20, 3, 64, 64, 3)" in msg


def test_missing_patches_and_pickles(tmp_path, content):
    out = write(tmp_path / "ds", content)
    (out / "patches.npy").unlink()
    assert str(out / "patches.npy") in _error(out)
    np.save(out / "views.npy", np.array([{"a": 1}], dtype=object), allow_pickle=True)
    np.save(out / "patches.npy", np.zeros((20, 3, 64, 64, 3), np.uint8))
    assert str(out / "views.npy") in _error(out)


def test_row_count_mismatch(tmp_path, content):
    out = write(tmp_path / "ds", content)
    _edit_info(out, n_samples=21)
    drop_checksums(out)
    np.save(out / "patches.npy", np.zeros((21, 3, 64, 64, 3), np.uint8))
    msg = _error(out)
    assert str(out / "samples.parquet") in msg and "20 rows" in msg


def test_corrupt_parquet(tmp_path, content):
    out = write(tmp_path / "ds", content)
    (out / "samples.parquet").write_bytes(b"garbage")
    assert str(out / "samples.parquet") in _error(out)
