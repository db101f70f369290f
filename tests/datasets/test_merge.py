"""Merging shards, and loading several datasets at once, give the same dataset."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.datasets import load, merge
from workbench.errors import WorkbenchError

from .conftest import make_content, write


@pytest.fixture
def shards(tmp_path):
    return [write(tmp_path / "a", make_content(seed=1)), write(tmp_path / "b", make_content(seed=2, n=12))]


def _same(x, y):
    np.testing.assert_array_equal(x.patches, y.patches)
    np.testing.assert_array_equal(x.views, y.views)
    np.testing.assert_array_equal(x.features, y.features)
    assert x.samples.equals(y.samples)
    assert x.info.sources == y.info.sources and x.info.per_terrain == y.info.per_terrain
    assert x.info.config == y.info.config and x.info.n_samples == y.info.n_samples


def test_merge_equals_load_of_both(tmp_path, shards):
    merged = load(merge(shards, tmp_path / "m"))
    both = load(shards)
    assert merged.path == tmp_path / "m" and both.path is None and len(both.paths) == 2
    assert merged.info.version == 2 and [s.path for s in merged.info.shards] == ["shards/00000", "shards/00001"]
    for i, src in enumerate(shards):  # the patches are linked, never copied
        linked = tmp_path / "m" / "shards" / f"{i:05d}" / "patches.npy"
        assert linked.stat().st_ino == (src / "patches.npy").stat().st_ino
    _same(merged, both)
    assert len(merged) == 32 and len(merged.info.sources) == 4
    assert merged.samples["source"].tolist()[-1] == 3
    assert merged.samples["id"].is_unique and merged.samples["id"].iloc[-1].startswith("3:")
    a = load(shards[0])
    assert merged.samples["id"][:20].tolist() == a.samples["id"].tolist()
    assert merged.info.config == {"merged": [{"window_s": 2.0, "seed": 1}, {"window_s": 2.0, "seed": 2}]}


def test_merge_is_deterministic(tmp_path, shards):
    a, b = merge(shards, tmp_path / "m1"), merge(shards, tmp_path / "m2")
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    assert len(files) == 2 + 2 * 4  # info.json and its info.sha256, and each shard's four files
    assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file())
    for name in files:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name


def test_merge_of_one_is_a_copy(tmp_path, shards):
    _same(load(merge(shards[:1], tmp_path / "m")), load(shards[0]))


@pytest.mark.parametrize("how", ["merge", "load"])
def test_mismatched_feature_names(tmp_path, shards, how):
    odd = write(tmp_path / "odd", make_content(seed=3, names=[f"joints.g{i}" for i in range(5)]))
    with pytest.raises(WorkbenchError) as e:
        merge([shards[0], odd], tmp_path / "m") if how == "merge" else load([shards[0], odd])
    msg = str(e.value)
    assert "\n" not in msg and str(shards[0]) in msg and str(odd) in msg and "feature names" in msg
    assert not (tmp_path / "m").exists()


def test_mismatched_views(tmp_path, shards):
    odd = write(tmp_path / "odd", make_content(seed=3, v=2))
    with pytest.raises(WorkbenchError, match="3 views vs 2"):
        load([shards[0], odd])


def test_merge_needs_force_to_overwrite(tmp_path, shards):
    out = merge(shards, tmp_path / "m")
    with pytest.raises(WorkbenchError, match="already exists"):
        merge(shards, out)
    merge(shards[:1], out, force=True)
    assert len(load(out)) == 20
