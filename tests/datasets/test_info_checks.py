"""A version-2 dataset's info.json checked against its data on every load (views, feature names and groups, the
shards there, counts), and against its own sha256 in `info.sha256` beside it, so that an edit is caught: a one-line
error naming the file. A dataset written before the sidecar loads as before."""

from __future__ import annotations

import hashlib
import json
import shutil

import pytest

from tests.cli_helpers import invoke, one_line_error
from workbench.datasets import load, merge
from workbench.errors import WorkbenchError

from .conftest import make_content, write

CHANGED = "(info.json was changed after it was written)"


@pytest.fixture
def ds(tmp_path):
    a, b = write(tmp_path / "a", make_content(seed=1)), write(tmp_path / "b", make_content(seed=2, n=12))
    return merge([a, b], tmp_path / "ds")


def edit(ds, change, keep_sidecar: bool = True) -> None:
    info = json.loads((ds / "info.json").read_text())
    change(info)
    (ds / "info.json").write_text(json.dumps(info, indent=1, sort_keys=True) + "\n")
    if not keep_sidecar:
        (ds / "info.sha256").unlink()


def error(ds) -> str:
    with pytest.raises(WorkbenchError) as e:
        load(ds)
    return str(e.value)


def test_the_sidecar_is_info_jsons_sha256_as_sha256sum_writes_it(ds):
    digest = hashlib.sha256((ds / "info.json").read_bytes()).hexdigest()
    assert (ds / "info.sha256").read_text() == f"{digest}  info.json\n"


def test_a_changed_n_views_is_refused_by_info(ds):
    edit(ds, lambda info: info.update(n_views=2))
    line = one_line_error(invoke("info", ds))
    assert line == f"workbench info: error: {ds}/info.json: n_views is 2, its shards hold 3 views {CHANGED}"


@pytest.mark.parametrize("keep_sidecar", [True, False])
def test_a_dropped_feature_name_is_refused(ds, keep_sidecar):
    edit(ds, lambda info: info["features"]["names"].pop(), keep_sidecar)
    assert error(ds) == f"{ds}/info.json: features.names differ from its shards' (4 features vs 5) {CHANGED}"


def test_changed_feature_groups_are_refused(ds):
    edit(ds, lambda info: info["features"]["groups"].update(feet=True))
    assert error(ds) == (f"{ds}/info.json: features.groups (feet=on, inertial=on, joints=on) differ from its shards' "
                         f"(feet=off, inertial=on, joints=on) {CHANGED}")


@pytest.mark.parametrize("key, change", [("per_terrain", lambda info: info["per_terrain"].update(grass=99)),
                                         ("sources", lambda info: info["sources"][0].update(path="elsewhere.mcap"))])
def test_counts_and_sources_that_differ_from_the_shards_are_refused(ds, key, change):
    edit(ds, change)
    assert error(ds) == f"{ds}/info.json: {key} differs from its shards' {CHANGED}"


def test_an_edit_the_data_cannot_contradict_is_caught_by_the_sha256(ds):
    edit(ds, lambda info: info["tool"].update(version="9.9"))
    assert error(ds) == (f"{ds}/info.json: sha256 differs from info.sha256 beside it (info.json was edited or "
                         "damaged after it was written)")


def test_a_damaged_sidecar_is_named(ds):
    (ds / "info.sha256").write_text("not a hash\n")
    assert error(ds) == f"{ds}/info.sha256: not the sha256 line of info.json (\"HEX  info.json\")"


def test_a_shard_the_info_does_not_list_is_refused(ds):
    shutil.copytree(ds / "shards" / "00001", ds / "shards" / "00002")
    assert error(ds) == (f"{ds}/info.json: does not list the shard shards/00002 that is there (info.json was changed "
                         "after it was written, or a shard put there by hand)")


def test_a_shard_listed_twice_is_refused(ds):
    edit(ds, lambda info: info["shards"][1].update(path="shards/00000"))
    assert error(ds) == f"{ds}/info.json: lists shard shards/00000 twice"


def test_a_dataset_written_before_the_sidecar_loads(ds):
    (ds / "info.sha256").unlink()
    assert len(load(ds)) == 32
