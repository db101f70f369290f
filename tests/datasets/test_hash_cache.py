"""A sha256 an earlier load verified is reused only for the same file in the same state; any change hashes again."""

from __future__ import annotations

import os
import sqlite3

import pandas as pd
import pytest

from workbench.datasets import checksums, describe, format_describe, hash_cache, load
from workbench.errors import WorkbenchError

from .conftest import make_content, write

HASHED = ("samples.parquet", "views.npy")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh cache, and files that count as settled as soon as they are written."""
    path = tmp_path / "cache" / "verified.sqlite3"
    monkeypatch.setenv(hash_cache.ENV, str(path))
    monkeypatch.setattr(hash_cache, "SETTLE_S", 0.0)
    return path


@pytest.fixture
def hashes(monkeypatch):
    """The files load() hashes, in order (the real hash still runs)."""
    seen: list[str] = []
    real = checksums._hash

    def counting(path):
        seen.append(os.path.basename(path))
        return real(path)

    monkeypatch.setattr(checksums, "_hash", counting)
    return seen


def test_a_second_load_of_unchanged_files_hashes_nothing(tmp_path, cache, hashes):
    out = write(tmp_path / "ds", make_content())
    first = load(out)
    assert sorted(hashes) == sorted(HASHED) and set(first.checked.values()) == {"sha256", "size"}
    hashes.clear()
    second = load(out)
    assert hashes == []
    assert {os.path.basename(p): how for p, how in second.checked.items()} == {
        "samples.parquet": "sha256-cached", "views.npy": "sha256-cached", "patches.npy": "size"}
    pd.testing.assert_frame_equal(first.samples, second.samples)
    assert "as verified by an earlier load" in format_describe(describe(second))


def test_verify_never_takes_a_hash_from_the_cache(tmp_path, cache, hashes):
    out = write(tmp_path / "ds", make_content())
    load(out)
    hashes.clear()
    ds = load(out, verify=True)
    assert sorted(hashes) == sorted((*HASHED, "patches.npy")) and set(ds.checked.values()) == {"sha256"}


def test_a_file_changed_in_place_is_hashed_again_and_refused(tmp_path, cache):
    out = write(tmp_path / "ds", make_content())
    load(out)
    path = out / "samples.parquet"
    st = path.stat()
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x01  # same size...
    path.write_bytes(bytes(data))
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))  # ...and the old mtime: ctime still moves
    assert path.stat().st_size == st.st_size and path.stat().st_mtime_ns == st.st_mtime_ns
    with pytest.raises(WorkbenchError, match="sha256 differs from info.json") as e:
        load(out)
    assert str(path) in str(e.value)


def test_off_hashes_on_every_load(tmp_path, monkeypatch, hashes):
    monkeypatch.setenv(hash_cache.ENV, "off")
    monkeypatch.setattr(hash_cache, "SETTLE_S", 0.0)
    out = write(tmp_path / "ds", make_content())
    load(out)
    load(out)
    assert sorted(hashes) == sorted(HASHED * 2)


def test_a_fresh_file_is_not_remembered(tmp_path, monkeypatch, hashes):
    # Written within the settle time, a file could change again inside the same timestamp tick.
    path = tmp_path / "cache.sqlite3"
    monkeypatch.setenv(hash_cache.ENV, str(path))
    out = write(tmp_path / "ds", make_content())
    load(out)
    load(out)
    assert sorted(hashes) == sorted(HASHED * 2)
    assert sqlite3.connect(path).execute("SELECT COUNT(*) FROM verified").fetchone() == (0,)


def test_a_damaged_or_unwritable_cache_only_costs_hashing(tmp_path, monkeypatch, hashes):
    monkeypatch.setattr(hash_cache, "SETTLE_S", 0.0)
    out = write(tmp_path / "ds", make_content())
    bad = tmp_path / "garbage.sqlite3"
    bad.write_bytes(b"not a database" * 100)
    for where in (bad, tmp_path / "a-file" / "below-a-file.sqlite3"):
        (tmp_path / "a-file").write_text("x")
        monkeypatch.setenv(hash_cache.ENV, str(where))
        hashes.clear()
        assert len(load(out)) == 20 and len(load(out)) == 20
        assert sorted(hashes) == sorted(HASHED * 2)


def test_features_are_read_when_first_used_and_a_later_change_is_refused(tmp_path, cache):
    c = make_content()
    out = write(tmp_path / "ds", c)
    ds = load(out)
    assert (ds.features == c.rows["features"]).all()
    late = load(out)
    path = out / "samples.parquet"
    path.write_bytes(path.read_bytes())  # the same bytes, but written again after the load checked them
    with pytest.raises(WorkbenchError, match="changed since the dataset was loaded") as e:
        late.features.sum()
    assert str(path) in str(e.value)
