"""The patch store reads exactly what numpy indexing of the whole array would give, from any number of files and
in-memory parts, in this process or after pickling (DataLoader workers, Ray tasks)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from workbench.datasets.patch_store import PatchStore, concat_patches, take_rows

SHAPE = (3, 4, 4, 3)  # small rows: V=3 views of 4x4 RGB


@pytest.fixture
def parts(tmp_path):
    rng = np.random.default_rng(0)
    arrays = [rng.integers(0, 256, (n, *SHAPE), dtype=np.uint8) for n in (7, 1, 12)]
    for i, a in enumerate(arrays[:2]):
        np.save(tmp_path / f"p{i}.npy", a)
    return arrays, [tmp_path / "p0.npy", tmp_path / "p1.npy", arrays[2]]


KEYS = [5, -1, slice(None), slice(2, 15, 3), slice(None, None, -2), [19, 0, 7, 7, 8], np.array([], int),
        (slice(None), 1), ([3, 10, 2], [0, 2, 1]), (np.arange(20), 2), (slice(4, 9), slice(1, 3)), (6, 2),
        ([1, 2], 0, slice(1, 3))]


@pytest.mark.parametrize("key", KEYS, ids=[repr(k) for k in KEYS])
def test_indexing_equals_numpys(parts, key):
    arrays, sources = parts
    whole = np.concatenate(arrays)
    store = PatchStore(sources, SHAPE)
    assert store.shape == whole.shape and len(store) == 20
    np.testing.assert_array_equal(store[key], whole[key])


def test_masks_subsets_concatenation_and_pickling(parts):
    arrays, sources = parts
    whole = np.concatenate(arrays)
    store = PatchStore(sources, SHAPE)
    mask = whole[:, :, 0, 0, 0] > 100
    np.testing.assert_array_equal(store[mask], whole[mask])  # a (sample, view) mask
    rows = whole[:, 0, 0, 0, 0] > 128
    np.testing.assert_array_equal(store[rows], whole[rows])
    idx = np.array([18, 3, 3, 0, 9])
    sub = take_rows(store, idx)
    np.testing.assert_array_equal(np.asarray(sub), whole[idx])
    both = concat_patches([sub, whole[:2], store])
    np.testing.assert_array_equal(np.asarray(both), np.concatenate([whole[idx], whole[:2], whole]))
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(both))[[0, 6, 26]], both[[0, 6, 26]])
    with pytest.raises(IndexError):
        store[20]
    with pytest.raises(IndexError):
        store.take(np.array([0]), np.array([3]))
