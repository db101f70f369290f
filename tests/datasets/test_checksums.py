"""info.json records every file's size and sha256; damage to any file is refused on load with one line naming it."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pyarrow.parquet as pq
import pytest

from workbench.datasets import checksums as checksums_module
from workbench.datasets import describe, format_describe, full_verification, load, merge
from workbench.errors import WorkbenchError

from .conftest import drop_checksums, make_content, write

FILES = {"samples": "samples.parquet", "patches": "patches.npy", "views": "views.npy"}
DIFFERS = "sha256 differs from info.json (the file was changed or damaged)"


def _flip(path, offset: int) -> None:
    data = bytearray(path.read_bytes())
    data[offset] ^= 0xFF
    path.write_bytes(bytes(data))


def _error(path, **kw) -> str:
    with pytest.raises(WorkbenchError) as e:
        load(path, **kw)
    msg = str(e.value)
    assert "\n" not in msg
    return msg


def _edit_checksums(out, role, **entry) -> None:
    info = json.loads((out / "info.json").read_text())
    info["checksums"][role].update(entry)
    (out / "info.json").write_text(json.dumps(info))


def test_info_json_records_every_file(tmp_path, content):
    out = write(tmp_path / "ds", content)
    info = json.loads((out / "info.json").read_text())
    assert info["version"] == 1  # an addition an older reader ignores: no version bump
    assert info["checksums"] == {role: {"size_bytes": (out / name).stat().st_size,
                                        "sha256": hashlib.sha256((out / name).read_bytes()).hexdigest()}
                                 for role, name in FILES.items()}
    ds = load(out)
    assert ds.checked == {str(out / "samples.parquet"): "sha256", str(out / "patches.npy"): "size",
                          str(out / "views.npy"): "sha256"}
    assert set(load(out, verify=True).checked.values()) == {"sha256"}


def test_same_inputs_give_the_same_info_json(tmp_path):
    a, b = write(tmp_path / "a", make_content()), write(tmp_path / "b", make_content())
    assert (a / "info.json").read_bytes() == (b / "info.json").read_bytes()
    c = write(tmp_path / "c", make_content(seed=1))
    assert json.loads((c / "info.json").read_text())["checksums"] != json.loads((a / "info.json").read_text())[
        "checksums"]


def test_flipped_bytes_in_parquet_data_pages(tmp_path, content):
    out = write(tmp_path / "ds", content)
    path = out / "samples.parquet"
    meta = pq.ParquetFile(path).metadata
    features = meta.row_group(0).column(meta.num_columns - 1)
    assert features.path_in_schema.startswith("features")
    _flip(path, features.data_page_offset + features.total_compressed_size // 2)  # inside the page's data
    assert _error(out) == f"{path}: {DIFFERS}"


def test_flipped_bytes_in_views(tmp_path, content):
    out = write(tmp_path / "ds", content)
    _flip(out / "views.npy", (out / "views.npy").stat().st_size - 1)
    assert _error(out) == f"{out / 'views.npy'}: {DIFFERS}"


def test_flipped_bytes_in_patches_are_found_by_verify(tmp_path, content):
    out = write(tmp_path / "ds", content)
    path = out / "patches.npy"
    _flip(path, path.stat().st_size // 2)
    assert load(out).checked[str(path)] == "size"  # memory-mapped, not read: its size is checked, not its bytes
    assert _error(out, verify=True) == f"{path}: {DIFFERS}"
    with full_verification():
        assert _error(out) == f"{path}: {DIFFERS}"
        assert load(out, verify=False).checked[str(path)] == "size"
    with pytest.raises(WorkbenchError, match="patches.npy: sha256 differs"):
        merge([out], tmp_path / "m")  # damage is not copied under fresh checksums
    assert not (tmp_path / "m").exists()


@pytest.mark.parametrize("name", sorted(FILES.values()))
@pytest.mark.parametrize("how", ["truncated", "extended"])
def test_truncated_or_extended_files(tmp_path, content, name, how):
    out = write(tmp_path / "ds", content)
    data = (out / name).read_bytes()
    (out / name).write_bytes(data[:-1] if how == "truncated" else data + b"\0")
    size = len(data) - 1 if how == "truncated" else len(data) + 1
    msg = _error(out)
    assert msg == f"{out / name}: {size} bytes, info.json records {len(data)} (truncated, or changed since it was " \
                  "written)"


def test_a_recorded_hash_that_does_not_match(tmp_path, content):
    out = write(tmp_path / "ds", content)
    _edit_checksums(out, "samples", sha256="0" * 64)
    assert _error(out) == f"{out / 'samples.parquet'}: {DIFFERS}"


@pytest.mark.parametrize("edit,words", [
    ({"checksums": [1]}, "checksums must be an object"),
    ({"checksums": {"samples": {"size_bytes": 1, "sha256": "0" * 64}}}, "checksums.patches is missing"),
    ({"entry": {"sha256": "XYZ"}}, "checksums.samples.sha256 must be 64 lowercase hex digits"),
    ({"entry": {"size_bytes": -1}}, "checksums.samples.size_bytes must be a non-negative integer"),
    ({"entry": {"size_bytes": True}}, "checksums.samples.size_bytes must be a non-negative integer"),
])
def test_malformed_checksums_name_info_json(tmp_path, content, edit, words):
    out = write(tmp_path / "ds", content)
    if "entry" in edit:
        _edit_checksums(out, "samples", **edit["entry"])
    else:
        info = json.loads((out / "info.json").read_text())
        info.update(edit)
        (out / "info.json").write_text(json.dumps(info))
    msg = _error(out)
    assert msg.startswith(f"{out / 'info.json'}: ") and words in msg


def test_an_older_dataset_without_checksums_still_loads(tmp_path, content):
    out = drop_checksums(write(tmp_path / "ds", content))
    ds = load(out, verify=True)
    assert ds.checked == {} and ds.info.checksums is None and len(ds) == 20
    np.testing.assert_array_equal(ds.patches, content.patches)
    d = describe(ds)
    assert d["checked"] == {}
    assert "checksums none recorded (an older dataset)" in format_describe(d)
    merged = load(merge([out], tmp_path / "m"))  # merging (of one) records them in the shard it makes
    assert load(tmp_path / "m" / "shards" / "00000").info.checksums is not None
    assert set(merged.checked.values()) == {"sha256", "size"}


def test_full_verification_hashes_each_file_once(tmp_path, content, monkeypatch):
    out, other = write(tmp_path / "ds", content), write(tmp_path / "other", make_content(seed=3))
    hashed: list[str] = []
    real = checksums_module.sha256
    monkeypatch.setattr(checksums_module, "sha256", lambda p: hashed.append(p.name) or real(p))
    with full_verification():
        load(out)
        load([out, other])
        load(out, verify=True)
    assert sorted(hashed) == sorted(["samples.parquet", "patches.npy", "views.npy"] * 2)
    hashed.clear()
    load(out)  # outside the block: every load hashes the small files, not the patches
    load(out)
    assert sorted(hashed) == ["samples.parquet", "samples.parquet", "views.npy", "views.npy"]


def test_describe_says_what_was_checked(tmp_path, content):
    out = write(tmp_path / "ds", content)
    text = format_describe(describe(load(out)))
    assert ("checksums sha256 of samples.parquet, views.npy and size of patches.npy match info.json (--verify "
            "hashes patches.npy too)") in text
    assert "checksums sha256 and size of every file match info.json" in format_describe(describe(load(out,
                                                                                                        verify=True)))
