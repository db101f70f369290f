"""Write a one-folder dataset (a version-2 dataset's shard, or a version-1 dataset) atomically, with bounded memory:
patches go to the file by positioned writes as they come."""

from __future__ import annotations

import io
import json
import os
import struct
from collections import Counter
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ..files import check_out, install, partial_path, remove, write_error, writing
from .checksums import record_files
from .info import CHANNELS, FILES, INFO_FILE, DatasetInfo, FeatureInfo, PatchInfo, SourceInfo
from .reader import SAMPLE_COLUMNS, sample_schema
from .stats import counts_to_json, per_terrain_counts

ROW_GROUP_SIZE = 65536  # fixed, so that the same rows always give the same parquet bytes
COMPRESSION = "zstd"
_NONE = object()  # "no bad value found", distinct from every value a column can hold


class DatasetWriter:
    """Collect one dataset under a temporary sibling directory; `close()` renames it into place.

    Left through an exception (or `abort()`), nothing is left at `out`, and a dataset already there (force=True)
    is kept until the finished one replaces it.
    """

    def __init__(self, out: str | os.PathLike, n_samples: int, n_views: int, feature_names: Sequence[str],
                 feature_groups: dict[str, bool], config: dict[str, Any], force: bool = False,
                 patch: PatchInfo | None = None):
        self.out = Path(out)
        self.n_samples, self.n_views = int(n_samples), int(n_views)
        if self.n_samples < 0 or self.n_views < 1:
            raise ValueError(f"need n_samples >= 0 and n_views >= 1, not {n_samples} and {n_views}")
        names = [str(n) for n in feature_names]
        if len(set(names)) != len(names):
            raise ValueError("feature names must be unique")
        if not all(isinstance(on, bool) for on in feature_groups.values()):
            raise ValueError("feature_groups values must be booleans")
        try:
            json.dumps(config, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise ValueError(f"config must be plain JSON data: {e}") from None
        self.features = FeatureInfo(names=names, groups=dict(feature_groups))
        self.config = config
        self.force = force
        self.patch = patch if patch is not None else PatchInfo()
        with writing(self.out, self.out.parent):
            self.out.parent.mkdir(parents=True, exist_ok=True)
        check_out(self.out, force, replaceable=replaceable, what="dataset")
        self._rows: pa.Table | None = None
        self._sources: list[SourceInfo] = []
        self._views = np.zeros((self.n_samples, self.n_views), dtype=bool)  # N*V bytes: small enough to hold
        self._set = np.zeros(self.n_samples, dtype=bool)  # which samples have had their patches set
        self._tmp = partial_path(self.out)
        self._open = True
        try:
            with writing(self.out):
                remove(self._tmp)
                self._tmp.mkdir()
                # Plain positioned writes, not a memmap: written pages then belong to the page cache, not to this
                # process, so its memory stays flat however long the log.
                self._patches = open(self._tmp / FILES["patches"], "wb")
                self._patches.write(self._patches_header(self.n_samples))
                self._offset = self._patches.tell()
                self._per_sample = self.n_views * self.patch.size_px ** 2 * CHANNELS
                self._patches.truncate(self._offset + self.n_samples * self._per_sample)
        except BaseException:
            self.abort()
            raise

    def _patches_header(self, n: int, length: int | None = None) -> bytes:
        """patches.npy's header for `n` samples, padded to `length` bytes if given (as numpy pads it: spaces)."""
        s = self.patch.size_px
        buf = io.BytesIO()
        np.lib.format.write_array_header_1_0(
            buf, {"descr": np.lib.format.dtype_to_descr(np.dtype(np.uint8)), "fortran_order": False,
                  "shape": (n, self.n_views, s, s, CHANNELS)})
        head = buf.getvalue()
        if length is not None and len(head) != length:
            assert len(head) < length, "a header for fewer samples is never longer"
            text = head[10:-1] + b" " * (length - len(head)) + b"\n"  # magic, version, uint16 length, then text
            head = head[:8] + struct.pack("<H", len(text)) + text
        return head

    def keep_first(self, n: int) -> None:
        """Shrink the dataset to its first `n` samples (before `set_rows`): a caller that placed its samples
        compactly leaves out those it dropped after all (patches.npy's header is rewritten in place)."""
        self._check_open()
        if not 0 <= n <= self.n_samples:
            raise ValueError(f"cannot keep {n} of {self.n_samples} samples")
        if n == self.n_samples:
            return
        with writing(self.out):
            self._patches.seek(0)
            self._patches.write(self._patches_header(n, self._offset))
            self._patches.truncate(self._offset + n * self._per_sample)
        self.n_samples, self._views, self._set = n, self._views[:n], self._set[:n]

    def set_patches(self, i: int, patches: np.ndarray, valid: np.ndarray) -> None:
        """Patches [V, S, S, 3] uint8 of sample `i` and which of them are valid [V]; any order, any number of times."""
        if not 0 <= i < self.n_samples:
            raise IndexError(f"sample {i} out of range for {self.n_samples} samples")
        self.set_patch_block(i, np.asarray(patches)[None], np.asarray(valid)[None])

    def set_patch_block(self, start: int, patches: np.ndarray, valid: np.ndarray) -> None:
        """Patches [n, V, S, S, 3] and validity [n, V] of samples start..start+n."""
        self._check_open()
        s = self.patch.size_px
        patches, valid = np.asarray(patches), np.asarray(valid)
        n = len(patches)
        if patches.dtype != np.uint8 or patches.shape[1:] != (self.n_views, s, s, CHANNELS):
            raise ValueError(f"patches must be uint8 [n, {self.n_views}, {s}, {s}, {CHANNELS}], "
                             f"not {patches.dtype} {list(patches.shape)}")
        if valid.dtype != np.bool_ or valid.shape != (n, self.n_views):
            raise ValueError(f"valid must be bool [{n}, {self.n_views}], not {valid.dtype} {list(valid.shape)}")
        if not (0 <= start and start + n <= self.n_samples):
            raise IndexError(f"samples {start}..{start + n} out of range for {self.n_samples} samples")
        if not valid.all() and patches[~valid].any():
            # An invalid view holds zeros: whatever the caller left there is never trained on, nor hashed.
            patches = np.where(valid[:, :, None, None, None], patches, np.uint8(0))
        try:
            self._patches.seek(self._offset + start * self._per_sample)
            self._patches.write(np.ascontiguousarray(patches).data)  # the array's own buffer, not a copy of it
        except OSError as e:  # a full disk, a quota: one line naming the dataset
            raise write_error(e, self.out) from None
        self._views[start:start + n] = valid
        self._set[start:start + n] = True

    def set_rows(self, columns: dict[str, Any]) -> None:
        """All N rows at once: id, source, time_s, stamp_ns, x, y, yaw, speed, terrain (str | None), features [N, F]."""
        self._check_open()
        want = list(SAMPLE_COLUMNS) + ["features"]
        missing, unknown = [c for c in want if c not in columns], [c for c in columns if c not in want]
        if missing or unknown:
            raise ValueError(f"set_rows: missing columns {missing}, unknown columns {unknown}")
        n, arrays = self.n_samples, []
        for name, typ in SAMPLE_COLUMNS.items():
            if pa.types.is_string(typ):
                texts = list(columns[name])
                allowed = (str, type(None)) if name == "terrain" else str
                bad = next((v for v in texts if not isinstance(v, allowed)), _NONE)
                if bad is not _NONE:
                    raise ValueError(f"set_rows: {name} values must be {'str or None' if name == 'terrain' else 'str'},"
                                     f" not {type(bad).__name__}")
                arrays.append(pa.array(texts, type=typ))
            else:
                values = np.asarray(columns[name])
                if values.ndim != 1:
                    raise ValueError(f"set_rows: {name} must be 1-D, not shape {list(values.shape)}")
                if pa.types.is_integer(typ):
                    if values.size and not np.issubdtype(values.dtype, np.integer):
                        raise ValueError(f"set_rows: {name} must be integers, not {values.dtype}")
                    info = np.iinfo(typ.to_pandas_dtype())
                    if values.size and (values.min() < info.min or values.max() > info.max):
                        raise ValueError(f"set_rows: {name} out of range for {typ}")
                arrays.append(pa.array(values.astype(typ.to_pandas_dtype()), type=typ))
            if len(arrays[-1]) != n:
                raise ValueError(f"set_rows: {name} has {len(arrays[-1])} rows, expected {n}")
        n_features = len(self.features.names)
        features = np.asarray(columns["features"], dtype=np.float32)
        if features.shape != (n, n_features):
            raise ValueError(f"set_rows: features must be [{n}, {n_features}], not {list(features.shape)}")
        flat = pa.array(np.ascontiguousarray(features).reshape(-1), type=pa.float32())
        arrays.append(pa.FixedSizeListArray.from_arrays(flat, n_features))
        ids = arrays[0].to_pylist()
        if len(set(ids)) != len(ids):
            dup = next(i for i, c in Counter(ids).items() if c > 1)
            raise ValueError(f"set_rows: sample id {dup!r} is not unique")
        self._rows = pa.Table.from_arrays(arrays, schema=sample_schema(n_features))

    def add_source(self, source: SourceInfo) -> int:
        """Register a recording; returns its index, which the rows' `source` column refers to."""
        self._check_open()
        self._sources.append(replace(source, dropped=dict(source.dropped), warnings=list(source.warnings)))
        return len(self._sources) - 1

    def close(self) -> Path:
        """Write the remaining files and rename the dataset into place; returns `out`."""
        self._check_open()
        try:
            with writing(self.out):
                info = self._finish()
                (self._tmp / INFO_FILE).write_text(info.to_json())  # last: a directory with info.json is complete
                self._install()
        except BaseException:
            self.abort()
            raise
        self._open = False
        return self.out

    def _finish(self) -> DatasetInfo:
        if not self._set.all():
            missing = np.flatnonzero(~self._set)
            raise ValueError(f"patches not set for {len(missing)} of {self.n_samples} samples (first: {missing[0]})")
        if self._rows is None:
            raise ValueError("set_rows() was not called")
        source = self._rows.column("source").to_numpy()
        if len(source) and (source.min() < 0 or source.max() >= len(self._sources)):
            raise ValueError(f"rows refer to source {source.max()} but only {len(self._sources)} were added")
        counts = np.bincount(source, minlength=len(self._sources)) if len(source) else [0] * len(self._sources)
        for i, s in enumerate(self._sources):
            if s.n_samples is None:
                s.n_samples = int(counts[i])
            elif s.n_samples != counts[i]:
                raise ValueError(f"source {i} ({s.path}) says {s.n_samples} samples, the rows hold {counts[i]}")
        pq.write_table(self._rows, self._tmp / FILES["samples"], row_group_size=ROW_GROUP_SIZE,
                       compression=COMPRESSION)
        self._patches.close()
        np.save(self._tmp / FILES["views"], self._views, allow_pickle=False)
        labels = self._rows.column("terrain").to_pylist()
        return DatasetInfo(n_samples=self.n_samples, n_views=self.n_views, patch=self.patch, features=self.features,
                           config=self.config, per_terrain=counts_to_json(per_terrain_counts(labels)),
                           sources=self._sources, checksums=record_files(self._tmp, FILES))

    def _install(self) -> None:
        # Checked again at the end: another process may have put something at `out` during the work.
        check_out(self.out, self.force, replaceable=replaceable, what="dataset")
        install(self._tmp, self.out)

    def abort(self) -> None:
        """Discard everything written; `out` is left as it was."""
        self._open = False
        f = self.__dict__.pop("_patches", None)
        try:
            if f is not None:
                f.close()
        except OSError:
            pass  # what it still held could not reach a full disk; the file is deleted anyway
        remove(self._tmp)

    def _check_open(self) -> None:
        if not self._open:
            raise ValueError("the dataset writer is closed")

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            if self._open:  # the caller may have closed it already
                self.close()
        else:
            self.abort()


def replaceable(out: Path) -> bool:
    """--force replaces a dataset (or an empty folder), never anything else: a mistyped --out must not delete
    someone's folder."""
    if out.is_symlink():
        return True  # the link is replaced, not what it points to
    return out.is_dir() and ((out / INFO_FILE).is_file() or not any(out.iterdir()))
