"""A dataset's patches as one uint8 array [N, V, S, S, 3] over any number of shards' `patches.npy` (or arrays in
memory), read on demand by positioned reads: the pages read belong to the page cache, not to this process (a
memory map's would count as its own), so memory stays flat however much of a large dataset is read."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np


class PatchStore:
    """Rows of patches from parts laid end to end; `take(rows, views)` and numpy-style indexing read only those.

    A part is a `patches.npy` file (`(path, n_rows)`) or an in-memory uint8 array of the same row shape. A store
    pickles as its file paths (for DataLoader workers and Ray tasks): each process opens the files itself."""

    def __init__(self, parts: list[Path | np.ndarray], row_shape: tuple[int, ...], rows: np.ndarray | None = None,
                 headers: list[tuple[int, int]] | None = None):
        """`headers`: (header bytes, rows) of each part as another store read them, so as not to read them again."""
        self.row_shape = tuple(int(d) for d in row_shape)  # (V, S, S, 3)
        self._parts: list[Path | np.ndarray] = list(parts)
        self._offsets: list[int] = []  # header bytes of each file part (0 for arrays)
        counts = []
        for i, p in enumerate(self._parts):
            if headers is not None:
                self._offsets.append(headers[i][0])
                counts.append(headers[i][1])
            elif isinstance(p, np.ndarray):
                if p.dtype != np.uint8 or p.shape[1:] != self.row_shape:
                    raise ValueError(f"an in-memory part must be uint8 [n, {', '.join(map(str, self.row_shape))}]")
                counts.append(len(p))
                self._offsets.append(0)
            else:
                offset, n = _header(Path(p), self.row_shape)
                counts.append(n)
                self._offsets.append(offset)
        self._starts = np.concatenate([[0], np.cumsum(counts, dtype=np.int64)])
        total = int(self._starts[-1])
        self._rows = None if rows is None else np.asarray(rows, np.int64)
        if self._rows is not None and len(self._rows) and (self._rows.min() < 0 or self._rows.max() >= total):
            raise IndexError(f"rows out of range for {total} rows")
        self._fds: dict[int, int] = {}
        self._pid = os.getpid()

    # -- array-like surface
    @property
    def shape(self) -> tuple[int, ...]:
        return (len(self), *self.row_shape)

    @property
    def dtype(self) -> np.dtype:
        return np.dtype(np.uint8)

    @property
    def ndim(self) -> int:
        return 1 + len(self.row_shape)

    @property
    def nbytes(self) -> int:
        return len(self) * self._row_bytes

    def __len__(self) -> int:
        return int(self._starts[-1]) if self._rows is None else len(self._rows)

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        out = self.take(np.arange(len(self)))
        return out if dtype is None else out.astype(dtype)

    def __getitem__(self, key: Any) -> np.ndarray:
        """Rows by int, slice, integer array or boolean mask, optionally with a view index (int, slice or one per
        row); anything further indexes the read array."""
        rest: tuple = ()
        if isinstance(key, tuple):
            key, rest = key[0], key[1:]
        if key is Ellipsis:
            key = slice(None)
        if isinstance(key, np.ndarray) and key.dtype == np.bool_ and key.ndim == 2 and not rest:
            return self.take(np.arange(len(self)))[key]  # a mask over (sample, view): read every row
        scalar = isinstance(key, (int, np.integer))
        rows = self._row_index(key)
        views = rest[0] if rest else None
        if isinstance(views, (int, np.integer)) and not scalar:
            views = np.full(len(rows), int(views))  # one view of every row: read only that view
        if views is not None and not isinstance(views, slice) and np.ndim(views) == 1 and not scalar:
            out = self.take(rows, np.asarray(views))  # one view per row: the training batch's case
            rest = rest[1:]
        else:
            out = self.take(rows)
        if rest:
            out = out[(slice(None), *rest)]
        return out[0] if scalar else out

    def subset(self, rows: np.ndarray) -> PatchStore:
        """The store of these rows (in this order), reading nothing."""
        return PatchStore(self._parts, self.row_shape, self._global(np.asarray(rows, np.int64)))

    # -- reading
    def take(self, rows: np.ndarray, views: np.ndarray | None = None) -> np.ndarray:
        """Patches of `rows` [n, V, S, S, 3], or with `views` (one per row) [n, S, S, 3]."""
        rows = self._global(np.asarray(rows, np.int64).reshape(-1))
        if views is not None:
            views = np.broadcast_to(np.asarray(views, np.int64), rows.shape)
            if len(views) and (views.min() < 0 or views.max() >= self.row_shape[0]):
                raise IndexError(f"view index out of range for {self.row_shape[0]} views")
        shape = self.row_shape if views is None else self.row_shape[1:]
        out = np.empty((len(rows), *shape), np.uint8)
        part = np.searchsorted(self._starts, rows, side="right") - 1
        for k in np.unique(part):
            sel = np.flatnonzero(part == k)
            local = rows[sel] - self._starts[k]
            src = self._parts[k]
            if isinstance(src, np.ndarray):
                out[sel] = src[local] if views is None else src[local, views[sel]]
            else:
                self._read(int(k), local, None if views is None else views[sel], out, sel)
        return out

    def _read(self, k: int, local: np.ndarray, views: np.ndarray | None, out: np.ndarray, sel: np.ndarray) -> None:
        fd = self._fd(k)
        base = self._offsets[k]
        if views is None:
            order = np.argsort(local, kind="stable")
            # Runs of consecutive rows are read in one call: a sequential pass costs few system calls.
            i = 0
            while i < len(order):
                j = i + 1
                while j < len(order) and local[order[j]] == local[order[j - 1]] + 1 and j - i < 256:
                    j += 1
                first, n = int(local[order[i]]), j - i
                data = os.pread(fd, n * self._row_bytes, base + first * self._row_bytes)
                out[sel[order[i:j]]] = np.frombuffer(data, np.uint8).reshape(n, *self.row_shape)
                i = j
            return
        view_bytes = self._row_bytes // self.row_shape[0]
        for r, v, o in zip(local.tolist(), views.tolist(), sel.tolist()):
            data = os.pread(fd, view_bytes, base + r * self._row_bytes + v * view_bytes)
            out[o] = np.frombuffer(data, np.uint8).reshape(self.row_shape[1:])

    @property
    def _row_bytes(self) -> int:
        return int(np.prod(self.row_shape))

    def _fd(self, k: int) -> int:
        if self._pid != os.getpid():  # a forked worker must not share (and seek) its parent's descriptors
            self._fds, self._pid = {}, os.getpid()
        if k not in self._fds:
            part = self._parts[k]
            assert not isinstance(part, np.ndarray)  # in-memory parts are never read through a descriptor
            self._fds[k] = os.open(part, os.O_RDONLY)
        return self._fds[k]

    def _row_index(self, key: Any) -> np.ndarray:
        n = len(self)
        if isinstance(key, slice):
            return np.arange(n)[key]
        arr = np.asarray(key)
        if arr.dtype == np.bool_:
            if arr.shape != (n,):
                raise IndexError(f"boolean index of shape {arr.shape} for {n} rows")
            return np.flatnonzero(arr)
        if not np.issubdtype(arr.dtype, np.integer):
            raise IndexError(f"rows must be integers, a slice or a boolean mask, not {arr.dtype}")
        arr = arr.reshape(-1).astype(np.int64)
        if len(arr) and (arr.max() >= n or arr.min() < -n):
            raise IndexError(f"row {int(arr.max() if arr.max() >= n else arr.min())} out of range for {n} rows")
        return np.where(arr < 0, arr + n, arr)

    def _global(self, rows: np.ndarray) -> np.ndarray:
        return rows if self._rows is None else self._rows[rows]

    def __getstate__(self) -> dict:
        state = dict(self.__dict__)
        state["_fds"] = {}
        return state

    def close(self) -> None:
        for fd in self._fds.values():
            os.close(fd)
        self._fds = {}

    def __del__(self) -> None:
        try:
            if self._pid == os.getpid():
                self.close()
        except Exception:  # interpreter shutdown: os may already be gone
            pass

    def __repr__(self) -> str:
        return f"PatchStore(shape={self.shape}, parts={len(self._parts)})"


Patches = np.ndarray | PatchStore  # uint8 [N, V, S, S, 3], in memory or read on demand


def concat_patches(parts: list[Patches]) -> Patches:
    """Patches of `parts` end to end: an array where every part is one, else a store that reads nothing now."""
    if all(isinstance(p, np.ndarray) for p in parts):
        return np.concatenate(parts)
    row_shape = parts[0].shape[1:]
    flat: list[Path | np.ndarray] = []
    headers: list[tuple[int, int]] = []
    rows: list[np.ndarray] = []
    total = 0  # rows of the parts in `flat` so far
    for p in parts:
        if isinstance(p, PatchStore):
            rows.append(total + p._global(np.arange(len(p))))
            flat += p._parts
            headers += zip(p._offsets, np.diff(p._starts).tolist())
            total += int(p._starts[-1])
        else:
            a = np.asarray(p)
            flat.append(a)
            headers.append((0, len(a)))
            rows.append(total + np.arange(len(a)))
            total += len(a)
    for part in flat:
        if isinstance(part, np.ndarray) and (part.dtype != np.uint8 or part.shape[1:] != tuple(row_shape)):
            raise ValueError(f"an in-memory part must be uint8 [n, {', '.join(map(str, row_shape))}]")
    whole = all(isinstance(p, np.ndarray) or p._rows is None for p in parts)  # every row, in file order
    return PatchStore(flat, row_shape, None if whole else np.concatenate(rows) if rows else np.zeros(0, np.int64),
                      headers)


def take_rows(patches: Patches, idx: np.ndarray) -> Patches:
    """The rows `idx` of patches: a fancy index of an array, a store that reads nothing now of a store."""
    return patches.subset(idx) if isinstance(patches, PatchStore) else patches[idx]


def _header(path: Path, row_shape: tuple[int, ...] | None) -> tuple[int, int]:
    """(header bytes, rows) of a C-order uint8 .npy file, checked against `row_shape`."""
    with open(path, "rb") as f:
        major, _ = np.lib.format.read_magic(f)
        read = np.lib.format.read_array_header_1_0 if major == 1 else np.lib.format.read_array_header_2_0
        shape, fortran, dtype = read(f)
        offset = f.tell()
    if dtype != np.uint8 or fortran or (row_shape is not None and tuple(shape[1:]) != row_shape):
        raise ValueError(f"{path}: not a C-order uint8 array of rows {row_shape}")
    return offset, int(shape[0])
