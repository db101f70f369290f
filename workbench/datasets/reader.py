"""Load one dataset (a version-1 folder, or a version-2 list of shards) or several concatenated, validating every
file against its info.json (sizes and hashes, see checksums.py, and contents); patches are read on demand."""

from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

from ..errors import WorkbenchError
from ..hashing import sha256_bytes
from .checksums import check_files
from .info import CHANNELS, INFO_FILE, DatasetInfo, check_compatible, combine, read_info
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
    paths: list[Path]  # the dataset directories loaded, in order
    info: DatasetInfo  # their info.json (combined where several were loaded)
    samples: pd.DataFrame  # one row per sample: the sample columns, without features
    features: np.ndarray  # float32 [N, F] proprioceptive features
    patches: PatchStore | np.ndarray  # uint8 [N, V, S, S, 3] RGB patches, read from the files on demand
    views: np.ndarray  # bool [N, V]: which views of each sample hold a real patch
    # file path -> "sha256" (its size and hash matched info.json on load) or "size" (its size only); empty for a
    # dataset whose info.json records no checksums
    checked: dict[str, str] = field(default_factory=dict)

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
        return np.array([t if isinstance(t, str) else None for t in self.samples["terrain"]], dtype=object)

    @property
    def terrains(self) -> list[str]:
        """The labeled terrain names present, sorted."""
        return sorted({t for t in self.samples["terrain"] if isinstance(t, str)})

    def __len__(self) -> int:
        return len(self.samples)

    def torch(self) -> SampleDataset:
        """The samples as a `torch.utils.data.Dataset` of dicts of tensors (see `torch_dataset.SampleDataset`),
        reading patches from the files as items are asked for: use it with a `DataLoader` and workers."""
        from .torch_dataset import SampleDataset

        return SampleDataset(self.patches, self.views, self.features, list(self.labels),
                             self.samples["time_s"].to_numpy(), self.samples["source"].to_numpy())

    def __repr__(self) -> str:
        where = self.path if self.path is not None else [str(p) for p in self.paths]
        return (f"Dataset({where}, n_samples={len(self)}, n_views={self.info.n_views}, "
                f"n_features={len(self.info.features.names)}, terrains={self.terrains})")


def load(path: str | os.PathLike | Iterable[str | os.PathLike], verify: bool | None = None) -> Dataset:
    """Load a dataset directory, or several concatenated in order (sources and their indices offset).

    Every file's size and the sha256 of samples.parquet and views.npy are checked against info.json; `verify=True`
    hashes patches.npy too (one pass over it; None: as the ambient `full_verification()` says)."""
    if isinstance(path, (str, os.PathLike)):
        return _load_one(Path(path), verify)
    paths = [Path(p) for p in path]
    if not paths:
        raise WorkbenchError("no dataset given")
    if len(paths) == 1:
        return _load_one(paths[0], verify)
    return concatenate([_load_one(p, verify) for p in paths])


def concatenate(parts: list[Dataset]) -> Dataset:
    """One in-memory dataset of compatible `parts`, in order."""
    check_all(parts)
    samples, features = concat_rows(parts)
    return Dataset(
        paths=[p for d in parts for p in d.paths],
        info=combine([d.info for d in parts]),
        samples=samples,
        features=features,
        patches=concat_patches([d.patches for d in parts]),
        views=np.concatenate([d.views for d in parts]),
        checked={k: v for d in parts for k, v in d.checked.items()},
    )


def check_all(parts: list[Dataset]) -> None:
    for d in parts[1:]:
        check_compatible(parts[0].info, _name(parts[0]), d.info, _name(d))


def concat_rows(parts: list[Dataset]) -> tuple[pd.DataFrame, np.ndarray]:
    """Samples and features of `parts` end to end, `source` offset by the sources before, ids renumbered to match."""
    frames, offset = [], 0
    for d in parts:
        f = d.samples.copy()
        if offset:
            f["id"] = pd.Series([_renumber(i, s, offset) for i, s in zip(f["id"], f["source"])], dtype=object)
            f["source"] = (f["source"] + offset).astype(np.int32)
        frames.append(f)
        offset += len(d.info.sources)
    samples = pd.concat(frames, ignore_index=True)
    dup = samples["id"].duplicated(keep=False).to_numpy()
    if dup.any():
        sample_id = samples["id"][dup].iloc[0]
        where = sorted({_name(d) for d, f in zip(parts, frames) if (f["id"] == sample_id).any()}, key=str)
        raise WorkbenchError(f"sample id {sample_id!r} appears more than once (in {', '.join(map(str, where))})")
    samples["id"] = samples["id"].astype(object)
    samples["terrain"] = samples["terrain"].astype(object)
    return samples, np.concatenate([d.features for d in parts])


def _renumber(sample_id: str, source: int, offset: int) -> str:
    # Ids are "source:k"; one that does not follow the pattern is kept as it is (and still checked for clashes).
    prefix = f"{source}:"
    return f"{source + offset}:{sample_id[len(prefix):]}" if sample_id.startswith(prefix) else sample_id


def _name(d: Dataset) -> object:
    return d.path if d.path is not None else ", ".join(str(p) for p in d.paths)


def _load_one(path: Path, verify: bool | None = None) -> Dataset:
    info = read_info(path)
    if info.shards is None:
        return _load_folder(path, info, verify)
    parts = []
    for i, ref in enumerate(info.shards):
        folder = path / ref.path
        try:
            raw = (folder / INFO_FILE).read_bytes()
        except FileNotFoundError:
            raise WorkbenchError(f"shard {i} is missing (the dataset is incomplete)", folder) from None
        except OSError as e:
            raise WorkbenchError(f"cannot read ({e.strerror})", folder / INFO_FILE) from None
        if sha256_bytes(raw) != ref.info_sha256:
            raise WorkbenchError("sha256 differs from the dataset's info.json (the shard was changed or replaced)",
                                 folder / INFO_FILE)
        shard = _load_folder(folder, DatasetInfo.from_json(raw.decode("utf-8", "replace"), folder / INFO_FILE),
                             verify)
        if len(shard) != ref.n_samples or len(shard.info.sources) != ref.n_sources:
            raise WorkbenchError(f"holds {len(shard)} samples of {len(shard.info.sources)} recordings, the dataset's "
                                 f"info.json says {ref.n_samples} of {ref.n_sources}", folder)
        parts.append(shard)
    if not parts:
        return _empty(path, info)
    whole = concatenate(parts)
    if len(whole) != info.n_samples or len(whole.info.sources) != len(info.sources):
        raise WorkbenchError(f"its shards hold {len(whole)} samples of {len(whole.info.sources)} recordings, "
                             f"info.json says {info.n_samples} of {len(info.sources)}", path / INFO_FILE)
    return Dataset(paths=[path], info=info, samples=whole.samples, features=whole.features, patches=whole.patches,
                   views=whole.views, checked=whole.checked)


def _empty(path: Path, info: DatasetInfo) -> Dataset:
    s = info.patch.size_px
    samples = pd.DataFrame({name: pd.Series([], dtype=object if pa.types.is_string(t) else t.to_pandas_dtype())
                            for name, t in SAMPLE_COLUMNS.items()})
    return Dataset(paths=[path], info=info, samples=samples,
                   features=np.zeros((0, len(info.features.names)), np.float32),
                   patches=np.zeros((0, info.n_views, s, s, CHANNELS), np.uint8),
                   views=np.zeros((0, info.n_views), bool))


def _load_folder(path: Path, info: DatasetInfo, verify: bool | None) -> Dataset:
    """A dataset whose files are in its own folder: version 1, and every shard of version 2."""
    checked = check_files(path, info.files, info.checksums, verify)  # first, so that damage is named as such
    n, v, s = info.n_samples, info.n_views, info.patch.size_px
    samples, features = _read_samples(path / info.files["samples"], info)
    _read_npy(path / info.files["patches"], np.uint8, (n, v, s, s, CHANNELS), mmap=True)  # checks header and size
    patches = PatchStore([path / info.files["patches"]], (v, s, s, CHANNELS))
    views = _read_npy(path / info.files["views"], np.bool_, (n, v), mmap=False)
    return Dataset(paths=[path], info=info, samples=samples, features=features, patches=patches, views=views,
                   checked=checked)


def _read_samples(path: Path, info: DatasetInfo) -> tuple[pd.DataFrame, np.ndarray]:
    if not path.is_file():
        raise WorkbenchError("missing (the dataset is incomplete)", path)
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as e:
        raise WorkbenchError(f"not a readable parquet file ({_one_line(e)})", path) from None
    n_features = len(info.features.names)
    want = sample_schema(n_features)
    for f in want:
        if f.name not in table.column_names:
            raise WorkbenchError(f"column {f.name!r} is missing", path)
        got = table.schema.field(f.name).type
        if got != f.type:
            raise WorkbenchError(f"column {f.name!r} is {got}, expected {f.type}", path)
        if f.name not in NULLABLE and table.column(f.name).null_count:
            raise WorkbenchError(f"column {f.name!r} has nulls", path)
    if table.num_rows != info.n_samples:
        raise WorkbenchError(f"holds {table.num_rows} rows, info.json says {info.n_samples} samples", path)
    source = table.column("source").to_numpy()
    if len(source) and (source.min() < 0 or source.max() >= len(info.sources)):
        raise WorkbenchError(f"source index out of range (info.json lists {len(info.sources)} sources)", path)
    columns = {}
    for name in SAMPLE_COLUMNS:
        if pa.types.is_string(SAMPLE_COLUMNS[name]):
            # Plain objects with None: pandas' own string dtype would turn unlabeled into NaN.
            columns[name] = pd.Series(table.column(name).to_pylist(), dtype=object)
        else:
            columns[name] = pd.Series(table.column(name).to_numpy(), dtype=SAMPLE_COLUMNS[name].to_pandas_dtype())
    flat = table.column("features").combine_chunks().flatten().to_numpy(zero_copy_only=False)
    features = np.array(flat, dtype=np.float32).reshape(table.num_rows, n_features)
    return pd.DataFrame(columns), features


def _read_npy(path: Path, dtype: type, shape: tuple[int, ...], mmap: bool) -> np.ndarray:
    if not path.is_file():
        raise WorkbenchError("missing (the dataset is incomplete)", path)
    try:
        # Never unpickle: a dataset is data, and a pickle in it could run code.
        arr = np.load(path, mmap_mode="r" if mmap else None, allow_pickle=False)
    except (ValueError, OSError, EOFError) as e:
        raise WorkbenchError(f"cannot read ({_one_line(e)}); truncated or corrupt?", path) from None
    if arr.dtype != np.dtype(dtype):
        raise WorkbenchError(f"holds {arr.dtype}, expected {np.dtype(dtype)}", path)
    if arr.shape != shape:
        raise WorkbenchError(f"holds shape {arr.shape}, info.json implies {shape}", path)
    return arr


def _one_line(e: BaseException) -> str:
    return " ".join(str(e).split()) or type(e).__name__
