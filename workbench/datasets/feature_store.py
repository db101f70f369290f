"""A dataset's proprioceptive features [N, F] left in its shards' samples.parquet until first used: decoding the
`features` column is most of a load's time (a 5-minute shard holds half a million floats), and describing a
dataset, or reading its patches, never needs it."""

from __future__ import annotations

import contextvars
import os
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TypeVar

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import WorkbenchError
from . import hash_cache

T = TypeVar("T")
R = TypeVar("R")
MAX_THREADS = 8  # parquet decoding and hashing release the GIL; past the cores, threads only queue


def in_threads(fn: Callable[[T], R], items: Iterable[T]) -> list[R]:
    """`[fn(x) for x in items]` on up to one thread per core, in order; the first failing item's error (in item
    order) is raised, as the plain loop would. Each call sees the caller's context variables."""
    items = list(items)
    workers = min(len(items), os.cpu_count() or 1, MAX_THREADS)
    if workers <= 1:
        return [fn(x) for x in items]
    ctx = contextvars.copy_context()  # e.g. full_verification()'s set of files already hashed
    with ThreadPoolExecutor(workers) as pool:
        return list(pool.map(lambda x: ctx.copy().run(fn, x), items))


@dataclass(frozen=True)
class FeatureFile:
    path: Path  # a samples.parquet whose `features` column is list<float32>[F] (its schema checked at load)
    n_rows: int
    stamp: hash_cache.Key  # the file's state when it was checked, so that a later change is refused, not read


class FeatureStore:
    """The `features` columns of samples.parquet files end to end; `read()` decodes them (once, in threads)."""

    def __init__(self, files: Sequence[FeatureFile], n_features: int):
        self.files = list(files)
        self.n_features = int(n_features)

    def __len__(self) -> int:
        return sum(f.n_rows for f in self.files)

    def read(self) -> np.ndarray:
        out = np.empty((len(self), self.n_features), np.float32)
        starts = np.concatenate([[0], np.cumsum([f.n_rows for f in self.files], dtype=np.int64)])

        def one(i: int) -> None:
            out[starts[i]:starts[i + 1]] = _decode(self.files[i], self.n_features)

        in_threads(one, range(len(self.files)))
        return out

    @staticmethod
    def concat(stores: Sequence[FeatureStore]) -> FeatureStore:
        return FeatureStore([f for s in stores for f in s.files], stores[0].n_features)


def stamp_of(path: Path) -> hash_cache.Key:
    return hash_cache.key_of(path, path.stat())


def _decode(f: FeatureFile, n_features: int) -> np.ndarray:
    try:
        now = stamp_of(f.path)
    except OSError as e:
        raise WorkbenchError(f"cannot read ({e.strerror}) since the dataset was loaded", f.path) from None
    if now != f.stamp:
        raise WorkbenchError("changed since the dataset was loaded (load it again)", f.path)
    try:
        column = pq.read_table(f.path, columns=["features"], use_threads=False).column("features")
    except (pa.ArrowException, OSError) as e:
        raise WorkbenchError(f"not a readable parquet file ({' '.join(str(e).split())})", f.path) from None
    if column.null_count:
        raise WorkbenchError("column 'features' has nulls", f.path)
    if len(column) != f.n_rows:
        raise WorkbenchError(f"holds {len(column)} rows, info.json says {f.n_rows} samples", f.path)
    flat = column.combine_chunks().flatten().to_numpy(zero_copy_only=False)
    return np.asarray(flat, np.float32).reshape(f.n_rows, n_features)
