"""Write then load: identical content, identical bytes, atomic writes."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.datasets import DatasetWriter, load
from workbench.datasets.patch_store import PatchStore
from workbench.errors import WorkbenchError

from .conftest import make_content, write

FILES = ("info.json", "samples.parquet", "patches.npy", "views.npy")


def test_round_trip(tmp_path, content):
    ds = load(write(tmp_path / "ds", content))
    assert len(ds) == 20 and ds.info.n_views == 3
    # Read on demand (a large dataset is never held whole), and read-only: the store has no way to write.
    assert isinstance(ds.patches, PatchStore) and ds.patches.shape == content.patches.shape
    np.testing.assert_array_equal(ds.patches, content.patches)
    np.testing.assert_array_equal(ds.views, content.valid)
    assert ds.features.dtype == np.float32
    np.testing.assert_array_equal(ds.features, content.rows["features"])
    for col in ("source", "time_s", "stamp_ns", "x", "y", "yaw", "speed"):
        np.testing.assert_array_equal(ds.samples[col].to_numpy(), content.rows[col])
    assert ds.samples["source"].dtype == np.int32 and ds.samples["stamp_ns"].dtype == np.int64
    assert list(ds.samples["id"]) == content.rows["id"]
    assert list(ds.labels) == content.rows["terrain"] and ds.labels[1] is None
    assert ds.terrains == sorted({t for t in content.rows["terrain"] if t})
    assert ds.feature_names == content.names and "features" not in ds.samples
    assert [s.sha256 for s in ds.info.sources] == [s.sha256 for s in content.sources]
    assert [s.n_samples for s in ds.info.sources] == list(np.bincount(content.rows["source"]))
    assert ds.info.config == content.config and ds.info.patch.footprint_m == pytest.approx(64 / 150)


def test_info_json_layout(tmp_path, content):
    import json

    import workbench

    text = (write(tmp_path / "ds", content) / "info.json").read_text()
    info = json.loads(text)
    assert text.endswith("\n") and list(info) == sorted(info)
    assert info["format"] == "workbench-dataset" and info["version"] == 1
    assert info["tool"] == {"name": "workbench", "version": workbench.__version__}
    assert info["files"] == {"samples": "samples.parquet", "patches": "patches.npy", "views": "views.npy"}
    assert info["per_terrain"]["null"] == 2 and sum(info["per_terrain"].values()) == 20
    assert set(info["sources"][0]) == {"path", "size_bytes", "sha256", "format", "duration_s", "n_samples",
                                       "dropped", "warnings"}


def test_deterministic_bytes_and_order_independent(tmp_path, content):
    a = write(tmp_path / "a", content)
    b = write(tmp_path / "b", make_content())
    order = np.random.default_rng(1).permutation(20)
    c = write(tmp_path / "c", content, order=order)
    for name in FILES:
        assert (a / name).read_bytes() == (b / name).read_bytes() == (c / name).read_bytes(), name


def test_invalid_views_are_zeroed(tmp_path, content):
    content.patches[~content.valid] = 7  # garbage the caller left in views it marked invalid
    ds = load(write(tmp_path / "ds", content))
    assert not ds.patches[~ds.views].any()


def test_exception_leaves_nothing(tmp_path, content):
    out = tmp_path / "ds"
    with pytest.raises(RuntimeError):
        with DatasetWriter(out, 20, 3, content.names, content.groups, content.config) as w:
            w.set_patches(0, content.patches[0], content.valid[0])
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_incomplete_write_fails_and_leaves_nothing(tmp_path, content):
    out = tmp_path / "ds"
    with pytest.raises(ValueError, match="patches not set"):
        write(out, content, order=range(19))
    assert list(tmp_path.iterdir()) == []


def test_force_keeps_old_dataset_when_write_fails(tmp_path, content):
    out = write(tmp_path / "ds", content)
    before = {n: (out / n).read_bytes() for n in FILES}
    other = make_content(seed=3)
    with pytest.raises(RuntimeError):
        with DatasetWriter(out, 20, 3, other.names, other.groups, other.config, force=True) as w:
            w.set_rows(other.rows)
            raise RuntimeError("boom")
    assert {n: (out / n).read_bytes() for n in FILES} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]
    write(out, other, force=True)  # and a write that succeeds replaces it
    np.testing.assert_array_equal(load(out).patches, other.patches)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ds"]


def test_existing_out_without_force(tmp_path, content):
    out = write(tmp_path / "ds", content)
    with pytest.raises(WorkbenchError, match="already exists") as e:
        write(out, content)
    assert str(out) in str(e.value) and "--force" in str(e.value)


def test_force_refuses_a_directory_that_is_not_a_dataset(tmp_path, content):
    (tmp_path / "home").mkdir()
    (tmp_path / "home" / "precious.txt").write_text("keep me")
    with pytest.raises(WorkbenchError, match="not a workbench dataset"):
        write(tmp_path / "home", content, force=True)
    assert (tmp_path / "home" / "precious.txt").read_text() == "keep me"


def test_bad_rows_are_rejected(tmp_path, content):
    with DatasetWriter(tmp_path / "ds", 20, 3, content.names, content.groups, content.config) as w:
        with pytest.raises(ValueError, match="missing columns"):
            w.set_rows({k: v for k, v in content.rows.items() if k != "yaw"})
        with pytest.raises(ValueError, match="features"):
            w.set_rows({**content.rows, "features": content.rows["features"][:, :2]})
        with pytest.raises(ValueError, match="not unique"):
            w.set_rows({**content.rows, "id": ["0:0"] * 20})
        with pytest.raises(ValueError, match="uint8"):
            w.set_patches(0, content.patches[0].astype(np.int16), content.valid[0])
        w.abort()
    assert list(tmp_path.iterdir()) == []


def test_empty_dataset(tmp_path):
    c = make_content(n=0, n_sources=1, unlabeled=False)
    ds = load(write(tmp_path / "ds", c))
    assert len(ds) == 0 and ds.patches.shape == (0, 3, 64, 64, 3) and ds.features.shape == (0, 5)
    assert ds.info.per_terrain == {} and ds.info.sources[0].n_samples == 0
