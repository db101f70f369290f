"""Version-2 datasets: a folder listing shards, each a one-folder dataset of its own; damage in the listing or in a
shard is named; version-1 folders still load."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from workbench.datasets import describe, format_describe, load, merge
from workbench.datasets.shards import index_shards, shard_name
from workbench.errors import WorkbenchError

from .conftest import make_content, write


@pytest.fixture
def sharded(tmp_path):
    """A version-2 dataset of two shards, and the version-1 folders it was made of."""
    a, b = write(tmp_path / "a", make_content(seed=1)), write(tmp_path / "b", make_content(seed=2, n=12))
    return merge([a, b], tmp_path / "ds"), a, b


def test_a_version_1_folder_and_its_shard_of_version_2_hold_the_same_samples(sharded):
    ds, a, _ = sharded
    v2, v1 = load(ds), load(a)
    assert v1.info.version == 1 and v1.info.shards is None and v2.info.version == 2
    n = len(v1)
    np.testing.assert_array_equal(np.asarray(v2.patches[:n]), np.asarray(v1.patches))
    np.testing.assert_array_equal(v2.features[:n], v1.features)
    assert v2.samples["id"][:n].tolist() == v1.samples["id"].tolist()
    info = json.loads((ds / "info.json").read_text())
    assert "files" not in info and "checksums" not in info and info["n_samples"] == 32
    assert [s["n_sources"] for s in info["shards"]] == [2, 2]


def test_info_lists_the_shards(sharded):
    d = describe(load(sharded[0]))
    assert d["shards"] == [{"path": "shards/00000", "n_samples": 20, "n_sources": 2},
                           {"path": "shards/00001", "n_samples": 12, "n_sources": 2}]
    assert "shards    2 (shards/00000 .. shards/00001; 12-20 samples each, 4 recordings)" in format_describe(d)
    assert "shards    none (a version-1 dataset" in format_describe(describe(load(sharded[1])))


def test_a_changed_shard_info_is_refused_by_name(sharded):
    ds = sharded[0]
    shard_info = ds / "shards" / "00001" / "info.json"
    text = shard_info.read_text()
    shard_info.unlink()  # a hard link to b's info.json: replace it rather than edit both
    shard_info.write_text(text.replace('"n_views": 3', '"n_views": 3 '))
    with pytest.raises(WorkbenchError) as e:
        load(ds)
    assert str(e.value) == (f"{shard_info}: sha256 differs from the dataset's info.json (the shard was changed or "
                            "replaced)")


def test_a_missing_shard_is_named(sharded):
    ds = sharded[0]
    shutil.rmtree(ds / "shards" / "00000")
    with pytest.raises(WorkbenchError, match=r"shards/00000: shard 0 is missing \(the dataset is incomplete\)"):
        load(ds)


def test_damage_inside_a_shard_is_named(sharded):
    ds = sharded[0]
    views = ds / "shards" / "00001" / "views.npy"
    data = bytearray(views.read_bytes())
    views.unlink()
    data[-1] ^= 1
    views.write_bytes(bytes(data))
    with pytest.raises(WorkbenchError, match="views.npy: sha256 differs from info.json"):
        load(ds)


@pytest.mark.parametrize("path", ["../a", "/tmp/x", "shards/../../a", "other/00000"])
def test_a_shard_outside_the_dataset_is_refused(sharded, path):
    ds = sharded[0]
    info = json.loads((ds / "info.json").read_text())
    info["shards"][0]["path"] = path
    (ds / "info.json").write_text(json.dumps(info))
    with pytest.raises(WorkbenchError, match=r"shards\[0\]\.path must be a folder under shards/"):
        load(ds)


def test_counts_that_disagree_with_the_shards_are_refused(sharded):
    ds = sharded[0]
    info = json.loads((ds / "info.json").read_text())
    info["shards"][1]["n_samples"] = 13
    (ds / "info.json").write_text(json.dumps(info))
    with pytest.raises(WorkbenchError, match="holds 12 samples of 2 recordings, the dataset's info.json says 13 of 2"):
        load(ds)


def test_incompatible_shards_cannot_be_listed(tmp_path):
    write(tmp_path / "ds" / "shards" / "00000", make_content(seed=1))
    write(tmp_path / "ds" / "shards" / "00001", make_content(seed=2, v=2))
    with pytest.raises(WorkbenchError, match="3 views vs 2"):
        index_shards(tmp_path / "ds", ["shards/00000", "shards/00001"])
    assert not (tmp_path / "ds" / "info.json").exists()


def test_merging_a_version_2_dataset_links_its_shards_again(sharded, tmp_path):
    ds, a, b = sharded
    again = load(merge([ds, a], tmp_path / "again"))
    assert [s.path for s in again.info.shards] == ["shards/00000", "shards/00001", "shards/00002"]
    assert len(again) == 52 and len(again.info.sources) == 6
    assert (tmp_path / "again" / "shards" / "00002" / "patches.npy").stat().st_ino == (a / "patches.npy").stat().st_ino
    np.testing.assert_array_equal(np.asarray(again.patches[32:]), np.asarray(load(a).patches))


def _expected_ids(contents) -> list[str]:
    """The rule, written out: "s:k" from the i-th dataset's source s becomes "s+offset:k"; other ids stay."""
    out, offset = [], 0
    for c in contents:
        for sample_id, s in zip(c.rows["id"], c.rows["source"]):
            prefix = f"{s}:"
            out.append(f"{s + offset}:{sample_id[len(prefix):]}" if sample_id.startswith(prefix) else sample_id)
        offset += len(c.sources)
    return out


def test_ids_and_sources_are_renumbered_across_shards(tmp_path):
    contents = [make_content(seed=k, n=12, n_sources=2) for k in range(4)]
    contents[2].rows["id"][3] = "walk-7"  # not "source:k": kept as it is
    contents[3].rows["id"][0] = "0:x:y"  # a colon in the rest: only the source part changes
    names = [shard_name(k) for k in range(len(contents))]
    for name, c in zip(names, contents):
        write(tmp_path / "ds" / name, c)
    index_shards(tmp_path / "ds", names)
    ds = load(tmp_path / "ds")
    assert ds.samples["id"].tolist() == _expected_ids(contents)
    assert ds.samples["source"].tolist() == [s + 2 * k for k, c in enumerate(contents) for s in c.rows["source"]]
    assert ds.samples["id"].tolist()[len(contents[0].rows["id"]) * 3] == "6:x:y"
    np.testing.assert_array_equal(ds.features, np.concatenate([c.rows["features"] for c in contents]))


def test_an_id_in_two_shards_is_named_with_both(tmp_path):
    a, b = make_content(seed=1, n=8), make_content(seed=2, n=8)
    a.rows["id"][2] = b.rows["id"][5] = "walk-7"
    for name, c in ((shard_name(0), a), (shard_name(1), b)):
        write(tmp_path / "ds" / name, c)
    index_shards(tmp_path / "ds", [shard_name(0), shard_name(1)])
    with pytest.raises(WorkbenchError, match="sample id 'walk-7' appears more than once") as e:
        load(tmp_path / "ds")
    assert "shards/00000" in str(e.value) and "shards/00001" in str(e.value)
