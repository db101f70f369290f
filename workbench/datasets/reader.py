"""Load one dataset (a version-1 folder, or a version-2 list of shards) or several concatenated, validating every
file against its info.json (sizes and hashes, see checksums.py, and contents); patches are read on demand."""

from __future__ import annotations

import os
import tokenize
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from ..errors import WorkbenchError
from ..hashing import sha256_bytes
from . import hash_cache
from .checksums import check_files
from .feature_store import FeatureFile, FeatureStore, in_threads, stamp_of
from .info import (
    CHANNELS,
    INFO_FILE,
    SHARDS_DIR,
    DatasetInfo,
    ShardRef,
    check_against_shards,
    check_compatible,
    check_info_sha256,
    combine,
    read_info,
)
from .patch_store import PatchStore, concat_patches

if TYPE_CHECKING:
    from .torch_dataset import SampleDataset

# samples.parquet columns besides `features`, in file order, with their Arrow types.
SAMPLE_COLUMNS = {
    "id": pa.string(),  # unique within the dataset, "source:k"
    "source": pa.int32(),  # index into info.sources
    "time_s": pa.float64(),  # seconds since that recording's start
    "stamp_ns": pa.int64(),  # the sample's ROS time stamp, ns
    "x": pa.float64(),  # odometry position, m
    "y": pa.float64(),
    "yaw": pa.float64(),  # heading, rad
    "speed": pa.float64(),  # ground speed, m/s
    "terrain": pa.string(),  # terrain label; null where unlabeled
}
NULLABLE = ("terrain",)


def sample_schema(n_features: int) -> pa.Schema:
    fields = [pa.field(name, t, nullable=name in NULLABLE) for name, t in SAMPLE_COLUMNS.items()]
    return pa.schema(fields + [pa.field("features", pa.list_(pa.float32(), n_features), nullable=False)])


@dataclass(eq=False, repr=False)
class Dataset:
    """A loaded dataset: its samples, features, labels, and patches read on demand."""

    paths: list[Path]  # the dataset directories loaded, in order
    info: DatasetInfo  # their info.json (combined where several were loaded)
    samples: pd.DataFrame  # one row per sample: the sample columns, without features
    # float32 [N, F] proprioceptive features (`features`), or where they are still in the files (decoded on first use)
    _features: np.ndarray | FeatureStore
    patches: PatchStore | np.ndarray  # uint8 [N, V, S, S, 3] RGB patches, read from the files on demand
    views: np.ndarray  # bool [N, V]: which views of each sample hold a real patch
    # file path -> "sha256" (its size and hash matched info.json on load), "sha256-cached" (as an earlier load
    # found for the unchanged file, see hash_cache.py) or "size" (its size only); empty where info.json records none
    checked: dict[str, str] = field(default_factory=dict)

    @property
    def features(self) -> np.ndarray:
        """float32 [N, F] proprioceptive features (decoded from the files the first time they are asked for)."""
        if isinstance(self._features, FeatureStore):
            self._features = self._features.read()
        return self._features

    @property
    def path(self) -> Path | None:
        """The dataset directory; None where several were loaded together."""
        return self.paths[0] if len(self.paths) == 1 else None

    @property
    def feature_names(self) -> list[str]:
        return list(self.info.features.names)

    @property
    def labels(self) -> np.ndarray:
        """Terrain label per sample, object array with None for unlabeled samples."""
        labels = self.samples["terrain"].to_numpy(dtype=object, copy=True)
        labels[pd.isna(labels)] = None  # a frame made by hand may hold NaN where the loader puts None
        return labels

    @property
    def terrains(self) -> list[str]:
        """The labeled terrain names present, sorted."""
        return sorted(t for t in pd.unique(self.samples["terrain"].to_numpy(object)) if isinstance(t, str))

    def __len__(self) -> int:
        return len(self.samples)

    def torch(self) -> SampleDataset:
        """The samples as a `torch.utils.data.Dataset`, for a `DataLoader` (with workers, if you like).

        Patches are read from the files as items are asked for.

        Returns:
            A dataset whose items are dicts of tensors: `patches` (uint8 [V, S, S, 3], RGB; invalid views are
            zeros), `views` (bool [V]), `features` (float32 [F]), `terrain` (str, "" where unlabeled), `time_s`,
            `source` (see `SampleDataset`).
        """
        from .torch_dataset import SampleDataset

        return SampleDataset(self.patches, self.views, self.features, list(self.labels),
                             self.samples["time_s"].to_numpy(), self.samples["source"].to_numpy())

    def __repr__(self) -> str:
        where = self.path if self.path is not None else [str(p) for p in self.paths]
        return (f"Dataset({where}, n_samples={len(self)}, n_views={self.info.n_views}, "
                f"n_features={len(self.info.features.names)}, terrains={self.terrains})")


@dataclass
class _Part:
    """One folder of files as read (a version-1 dataset or a shard): rows still in Arrow, features not decoded."""

    path: Path
    info: DatasetInfo
    table: pa.Table  # the SAMPLE_COLUMNS
    features: FeatureStore
    patches: PatchStore
    views: np.ndarray
    checked: dict[str, str]


def load(path: str | os.PathLike | Iterable[str | os.PathLike], verify: bool | None = None) -> Dataset:
    """Load a dataset folder, or several concatenated in order (sources and their indices offset).

    Every file's size and the sha256 of samples.parquet and views.npy are checked against info.json. Shards are
    read in threads; features are decoded when first asked for, patches read from disk as they are asked for.

    Args:
        path: a dataset folder, or an iterable of them.
        verify: True hashes patches.npy too (one pass over it); None: as the ambient `full_verification()` says.

    Returns:
        The samples: `samples` (a DataFrame), `features`, `labels`, `patches`, `views`; `torch()` for a DataLoader.

    Raises:
        WorkbenchError: naming the file that is missing, truncated, changed or of an unknown format.
    """
    paths = [Path(path)] if isinstance(path, (str, os.PathLike)) else [Path(p) for p in path]
    if not paths:
        raise WorkbenchError("no dataset given")
    infos = [read_info(p) for p in paths]
    for p, info in zip(paths[1:], infos[1:]):
        check_compatible(infos[0], paths[0], info, p)
    # (dataset index, folder, (shard index, its entry) or None for a version-1 dataset's own folder)
    jobs: list[tuple[int, Path, tuple[int, ShardRef] | None]] = []
    for d, (p, info) in enumerate(zip(paths, infos)):
        jobs += [(d, p, None)] if info.shards is None else [(d, p / r.path, (k, r)) for k, r in enumerate(info.shards)]
    parts = in_threads(lambda job: _read_job(job, infos, verify), jobs)
    for d, (p, info) in enumerate(zip(paths, infos)):
        if info.shards is not None:
            _check_shards(p, info, [part for job, part in zip(jobs, parts) if job[0] == d])
        check_info_sha256(p)
    info = infos[0] if len(paths) == 1 else combine(infos)
    if not parts:
        return _empty(paths, info)
    return _assemble(paths, info, parts)


def concatenate(parts: list[Dataset]) -> Dataset:
    """One in-memory dataset of compatible loaded `parts`, in order."""
    for d in parts[1:]:
        check_compatible(parts[0].info, _name(parts[0]), d.info, _name(d))
    frames, offset = [], 0
    for d in parts:
        f = d.samples.copy()
        if offset:
            source = f["source"].to_numpy()
            ids = _renumbered(pa.array(f["id"].to_numpy(object), pa.string()), source, source + offset)
            f["id"] = pd.Series(ids.to_numpy(zero_copy_only=False), dtype=object)
            f["source"] = (f["source"] + offset).astype(np.int32)
        frames.append(f)
        offset += len(d.info.sources)
    samples = pd.concat(frames, ignore_index=True)
    for name in ("id", "terrain"):
        samples[name] = samples[name].astype(object)
    _check_unique(samples["id"], [(_name(d), len(d)) for d in parts])
    stores = [d._features for d in parts]
    features = (FeatureStore.concat(stores) if all(isinstance(f, FeatureStore) for f in stores)  # type: ignore[arg-type]
                else np.concatenate([d.features for d in parts]))
    return Dataset(paths=[p for d in parts for p in d.paths], info=combine([d.info for d in parts]), samples=samples,
                   _features=features, patches=concat_patches([d.patches for d in parts]),
                   views=np.concatenate([d.views for d in parts]),
                   checked={k: v for d in parts for k, v in d.checked.items()})


def _assemble(paths: list[Path], info: DatasetInfo, parts: list[_Part]) -> Dataset:
    offsets = np.cumsum([0] + [len(p.info.sources) for p in parts])
    table = pa.concat_tables([p.table for p in parts]) if len(parts) > 1 else parts[0].table
    if len(parts) > 1:  # sources (and the ids naming them) offset by the sources of the parts before
        source = table.column("source").to_numpy()
        shifted = source + np.repeat(offsets[:-1], [len(p.table) for p in parts]).astype(np.int32)
        ids = _renumbered(table.column("id").combine_chunks(), source, shifted)
        i, j = table.schema.get_field_index("id"), table.schema.get_field_index("source")
        table = table.set_column(i, table.schema.field(i), ids)
        table = table.set_column(j, table.schema.field(j), pa.array(shifted, pa.int32()))
    samples = _frame(table)
    _check_unique(samples["id"], [(p.path, len(p.table)) for p in parts], table.column("id"))
    return Dataset(paths=paths, info=info, samples=samples, _features=FeatureStore.concat([p.features for p in parts]),
                   patches=concat_patches([p.patches for p in parts]), views=np.concatenate([p.views for p in parts]),
                   checked={k: v for p in parts for k, v in p.checked.items()})


def _renumbered(ids: pa.Array, source: np.ndarray, new_source: np.ndarray) -> pa.Array:
    """Ids "s:k" of rows from source s (`source`) as "t:k" (`new_source`, per row); an id that does not follow
    the pattern is kept as it is (and still checked for clashes)."""
    new_prefix = pc.cast(pa.array(new_source), pa.string())
    out = ids
    # One pass per distinct old source (a shard has one): prefix tests and slices with a constant, no regex.
    for s in np.unique(source):
        prefix = f"{int(s)}:"
        own = pc.and_(pc.equal(pa.array(source), pa.scalar(s, pa.int32())),
                      pc.fill_null(pc.starts_with(ids, prefix), False))
        rest = pc.utf8_slice_codeunits(ids, len(prefix))
        out = pc.if_else(own, pc.binary_join_element_wise(new_prefix, rest, ":"), out)
    return out


def _check_unique(ids: pd.Series, spans: list[tuple[object, int]], arrow: pa.Array | None = None) -> None:
    if arrow is not None and pc.count_distinct(arrow, mode="all").as_py() == len(arrow):
        return  # the common case, without hashing a column of Python strings
    dup = ids.duplicated(keep=False).to_numpy()
    if not dup.any():
        return
    first = int(np.flatnonzero(dup)[0])
    sample_id = ids.iloc[first]
    hits = np.flatnonzero((ids == sample_id).to_numpy())
    ends = np.cumsum([n for _, n in spans])
    where = sorted({str(spans[int(np.searchsorted(ends, h, side="right"))][0]) for h in hits})
    raise WorkbenchError(f"sample id {sample_id!r} appears more than once (in {', '.join(where)})")


def _name(d: Dataset) -> object:
    return d.path if d.path is not None else ", ".join(str(p) for p in d.paths)


def _read_job(job: tuple[int, Path, tuple[int, ShardRef] | None], infos: list[DatasetInfo],
              verify: bool | None) -> _Part:
    d, folder, shard = job
    if shard is None:
        return _read_folder(folder, infos[d], verify)
    k, ref = shard
    try:
        raw = (folder / INFO_FILE).read_bytes()
    except FileNotFoundError:
        raise WorkbenchError(f"shard {k} is missing (the dataset is incomplete)", folder) from None
    except OSError as e:
        raise WorkbenchError(f"cannot read ({e.strerror})", folder / INFO_FILE) from None
    if sha256_bytes(raw) != ref.info_sha256:
        raise WorkbenchError("sha256 differs from the dataset's info.json (the shard was changed or replaced)",
                             folder / INFO_FILE)
    part = _read_folder(folder, DatasetInfo.from_json(raw.decode("utf-8", "replace"), folder / INFO_FILE), verify)
    if part.info.n_samples != ref.n_samples or len(part.info.sources) != ref.n_sources:
        raise WorkbenchError(f"holds {part.info.n_samples} samples of {len(part.info.sources)} recordings, the "
                             f"dataset's info.json says {ref.n_samples} of {ref.n_sources}", folder)
    return part


def _check_shards(path: Path, info: DatasetInfo, parts: list[_Part]) -> None:
    """A version-2 info.json against the shards it lists and the shards there: counts, views, features, sources."""
    for part in parts[1:]:
        check_compatible(parts[0].info, parts[0].path, part.info, part.path)
    listed = [s.path for s in info.shards or []]
    there = {f"{SHARDS_DIR}/{p.name}" for p in (path / SHARDS_DIR).iterdir()} if (path / SHARDS_DIR).is_dir() else set()
    if unlisted := sorted(there - set(listed)):
        raise WorkbenchError(f"does not list the shard {unlisted[0]} that is there (info.json was changed after it "
                             "was written, or a shard put there by hand)", path / INFO_FILE)
    n, sources = sum(p.info.n_samples for p in parts), sum(len(p.info.sources) for p in parts)
    if n != info.n_samples or sources != len(info.sources):
        raise WorkbenchError(f"its shards hold {n} samples of {sources} recordings, info.json says "
                             f"{info.n_samples} of {len(info.sources)}", path / INFO_FILE)
    if parts:
        check_against_shards(info, combine([p.info for p in parts]), path / INFO_FILE)


def _empty(paths: list[Path], info: DatasetInfo) -> Dataset:
    s = info.patch.size_px
    samples = pd.DataFrame({name: pd.Series([], dtype=object if pa.types.is_string(t) else t.to_pandas_dtype())
                            for name, t in SAMPLE_COLUMNS.items()})
    return Dataset(paths=paths, info=info, samples=samples,
                   _features=np.zeros((0, len(info.features.names)), np.float32),
                   patches=np.zeros((0, info.n_views, s, s, CHANNELS), np.uint8),
                   views=np.zeros((0, info.n_views), bool))


def _read_folder(path: Path, info: DatasetInfo, verify: bool | None) -> _Part:
    """A dataset whose files are in its own folder: version 1, and every shard of version 2."""
    checked = check_files(path, info.files, info.checksums, verify)  # first, so that damage is named as such
    n, v, s = info.n_samples, info.n_views, info.patch.size_px
    samples_path = path / info.files["samples"]
    table, stamp = _read_samples(samples_path, info)
    patches_path = path / info.files["patches"]
    header = _read_npy(patches_path, np.uint8, (n, v, s, s, CHANNELS), mmap=True)  # checks header and size
    known = [(int(header.offset), n)] if isinstance(header, np.memmap) else None  # not to read the header again
    patches = PatchStore([patches_path], (v, s, s, CHANNELS), headers=known)
    views = _read_npy(path / info.files["views"], np.bool_, (n, v), mmap=False)
    features = FeatureStore([FeatureFile(samples_path, n, stamp)], len(info.features.names))
    return _Part(path, info, table, features, patches, views, checked)


def _read_samples(path: Path, info: DatasetInfo) -> tuple[pa.Table, hash_cache.Key]:
    """The sample columns but `features` (whose schema is checked here, its values when first read)."""
    if not path.is_file():
        raise WorkbenchError("missing (the dataset is incomplete)", path)
    try:
        stamp = stamp_of(path)
        with pq.ParquetFile(path, pre_buffer=False) as pf:  # a few columns of one small file: no read-ahead
            schema, n_rows = pf.schema_arrow, pf.metadata.num_rows
            want = sample_schema(len(info.features.names))
            for f in want:
                if f.name not in schema.names:
                    raise WorkbenchError(f"column {f.name!r} is missing", path)
                got = schema.field(f.name).type
                if got != f.type:
                    raise WorkbenchError(f"column {f.name!r} is {got}, expected {f.type}", path)
            table = pf.read(columns=list(SAMPLE_COLUMNS), use_threads=False)
    # UnicodeDecodeError: a name in the footer's schema that is not UTF-8 (pyarrow decodes it in schema_arrow)
    except (pa.ArrowException, OSError, UnicodeDecodeError) as e:
        raise WorkbenchError(f"not a readable parquet file ({_one_line(e)})", path) from None
    for name in SAMPLE_COLUMNS:
        if name not in NULLABLE and table.column(name).null_count:
            raise WorkbenchError(f"column {name!r} has nulls", path)
    if n_rows != info.n_samples:
        raise WorkbenchError(f"holds {n_rows} rows, info.json says {info.n_samples} samples", path)
    source = table.column("source").to_numpy()
    if len(source) and (source.min() < 0 or source.max() >= len(info.sources)):
        raise WorkbenchError(f"source index out of range (info.json lists {len(info.sources)} sources)", path)
    return table, stamp


def _frame(table: pa.Table) -> pd.DataFrame:
    columns = {}
    for name, kind in SAMPLE_COLUMNS.items():
        col = table.column(name)
        if pa.types.is_string(kind):
            # Plain objects with None: pandas' own string dtype would turn unlabeled into NaN.
            columns[name] = pd.Series(col.to_numpy(zero_copy_only=False), dtype=object)
        else:
            columns[name] = pd.Series(col.to_numpy(), dtype=kind.to_pandas_dtype())
    return pd.DataFrame(columns)


def _read_npy(path: Path, dtype: type, shape: tuple[int, ...], mmap: bool) -> np.ndarray:
    if not path.is_file():
        raise WorkbenchError("missing (the dataset is incomplete)", path)
    try:
        # Never unpickle: a dataset is data, and a pickle in it could run code.
        arr = np.load(path, mmap_mode="r" if mmap else None, allow_pickle=False)
    # a damaged header: numpy's parser raises ValueError, or tokenize's TokenError where a bracket is left open
    except (ValueError, OSError, EOFError, tokenize.TokenError) as e:
        raise WorkbenchError(f"cannot read ({_one_line(e)}); truncated or corrupt?", path) from None
    if arr.dtype != np.dtype(dtype):
        raise WorkbenchError(f"holds {arr.dtype}, expected {np.dtype(dtype)}", path)
    if arr.shape != shape:
        raise WorkbenchError(f"holds shape {arr.shape}, info.json implies {shape}", path)
    return arr


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__
