"""The dataset's `info.json`: what a dataset holds and how it was made, with validation on read and `describe`."""

from __future__ import annotations

import json
import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .. import __version__
from ..errors import WorkbenchError
from ..hashing import sha256_bytes
from .checksums import validate_checksums
from .stats import NULL_KEY

FORMAT_NAME = "workbench-dataset"
# Bump when a reader of the old version would misread a new dataset. Not bumped for `checksums` (added later,
# optional): a version-1 reader ignores the key and reads the dataset correctly, and datasets without it load.
# Version 2 lists shards (each a version-1 dataset of its own, usually one recording) instead of holding files.
FORMAT_VERSION = 2
SHARD_VERSION = 1  # a shard's own info.json: the one-folder layout of version 1
INFO_FILE = "info.json"
INFO_SHA256_FILE = "info.sha256"  # beside a version-2 info.json: its own sha256 (see check_info_sha256)
SHARDS_DIR = "shards"
FILES = {"samples": "samples.parquet", "patches": "patches.npy", "views": "views.npy"}
CHANNELS = 3  # patches are RGB


@dataclass(frozen=True)
class PatchInfo:
    """The patches' geometry: side in pixels and BEV scale."""

    size_px: int = 64  # side of a square bird's-eye patch, px
    px_per_m: float = 150.0  # ground resolution of the patch, px per metre

    @property
    def footprint_m(self) -> float:
        """Side of the ground square a patch covers, m."""
        return self.size_px / self.px_per_m

    def to_dict(self) -> dict[str, Any]:
        return {"size_px": self.size_px, "px_per_m": self.px_per_m, "footprint_m": self.footprint_m}


@dataclass(frozen=True)
class FeatureInfo:
    names: list[str]  # proprioceptive feature names, in vector order
    groups: dict[str, bool]  # feature group -> whether its channels are in the vector (feet may be absent)


@dataclass
class SourceInfo:
    """One recording a dataset was made from: path, sha256, samples, dropped poses."""

    path: str  # the recording as given to ingest
    size_bytes: int  # its size, to tell a re-recorded file from the original
    sha256: str  # its content hash, hex
    format: str  # recording format: mcap, mcap-ros1, bag
    duration_s: float | None  # recording length, s; None where unknown
    n_samples: int | None = None  # samples of this dataset from it; None lets the writer count them
    dropped: dict[str, int] = field(default_factory=dict)  # reason -> windows dropped for it
    warnings: list[str] = field(default_factory=list)  # what ingest noticed but went on with

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ShardRef:
    path: str  # the shard's folder, relative to the dataset folder (always inside it)
    n_samples: int  # its rows
    n_sources: int  # its recordings (the dataset's sources are the shards' in order)
    info_sha256: str  # sha256 of its info.json, which records its files' sizes and hashes

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class DatasetInfo:
    """A dataset's `info.json`: format, counts, feature names, sources and checksums."""

    n_samples: int  # rows in samples.parquet, first axis of patches.npy and views.npy
    n_views: int  # camera views per sample (V)
    patch: PatchInfo  # patch geometry
    features: FeatureInfo  # what the feature vector holds
    config: dict[str, Any]  # the ingest configuration that made the dataset, free-form
    per_terrain: dict[str, int]  # terrain -> samples; unlabeled samples under "null"
    sources: list[SourceInfo]  # recordings, indexed by the samples' `source` column
    tool: dict[str, str] = field(default_factory=lambda: {"name": "workbench", "version": __version__})  # writer
    files: dict[str, str] = field(default_factory=lambda: dict(FILES))  # role -> file name in the dataset dir
    # role -> {"size_bytes", "sha256"} of its file, as written; None in datasets written before they were recorded
    checksums: dict[str, dict[str, Any]] | None = None
    format: str = FORMAT_NAME  # always "workbench-dataset"
    version: int = SHARD_VERSION  # on-disk format version: 1 holds files, 2 lists shards
    shards: list[ShardRef] | None = None  # version 2: the shards, in order; None in a version-1 folder

    def to_dict(self) -> dict[str, Any]:
        checksums = {} if self.checksums is None else {"checksums": {r: dict(c) for r, c in self.checksums.items()}}
        layout: dict[str, Any] = ({"files": dict(self.files), **checksums} if self.shards is None else
                                  {"shards": [s.to_dict() for s in self.shards]})
        return {
            **layout,
            "format": self.format,
            "version": self.version,
            "tool": dict(self.tool),
            "n_samples": self.n_samples,
            "n_views": self.n_views,
            "patch": self.patch.to_dict(),
            "features": {"names": list(self.features.names), "groups": dict(self.features.groups)},
            "config": self.config,
            "per_terrain": dict(self.per_terrain),
            "sources": [s.to_dict() for s in self.sources],
        }

    def to_json(self) -> str:
        # Sorted keys and no NaN: the same dataset gives the same bytes, and any JSON parser reads it.
        return json.dumps(self.to_dict(), indent=1, sort_keys=True, allow_nan=False) + "\n"

    @classmethod
    def from_json(cls, text: str, path: object = INFO_FILE) -> DatasetInfo:
        try:
            data = json.loads(text)
        except (json.JSONDecodeError, UnicodeDecodeError) as e:
            raise WorkbenchError(f"not valid JSON ({e})", path) from None
        return cls.from_dict(data, path)

    @classmethod
    def from_dict(cls, data: Any, path: object = INFO_FILE) -> DatasetInfo:
        """Validate and convert; every problem is a one-line WorkbenchError naming `path`."""
        v = _Validator(path)
        v.need(data, dict, "the top level")
        fmt = data.get("format")
        if fmt != FORMAT_NAME:
            raise WorkbenchError(f"not a workbench dataset (format {fmt!r}, expected {FORMAT_NAME!r})", path)
        version = data.get("version")
        if not isinstance(version, int) or isinstance(version, bool) or version < 1:
            raise WorkbenchError(f"unknown dataset format version {version!r}", path)
        if version > FORMAT_VERSION:
            raise WorkbenchError(
                f"dataset format version {version} is newer than this workbench reads ({FORMAT_VERSION})", path)
        patch = v.key(data, "patch", dict)
        features = v.key(data, "features", dict)
        names = v.key(features, "names", list, "features.")
        groups = v.key(features, "groups", dict, "features.")
        if not all(isinstance(n, str) for n in names) or not all(isinstance(g, bool) for g in groups.values()):
            raise WorkbenchError("features.names must be strings and features.groups booleans", path)
        shards = [v.shard(s, i) for i, s in enumerate(v.key(data, "shards", list))] if version >= 2 else None
        listed = [s.path for s in shards or []]
        if twice := next((p for p in listed if listed.count(p) > 1), None):
            raise WorkbenchError(f"lists shard {twice} twice", path)
        files = dict(FILES)
        if shards is None:
            files = v.key(data, "files", dict)
            for role in FILES:
                name = v.key(files, role, str, "files.")
                # A file name, never a path: a dataset must not point the reader outside its own directory.
                if not name or Path(name).name != name or name in (".", ".."):
                    raise WorkbenchError(f"files.{role} must be a plain file name, not {name!r}", path)
        per_terrain = v.key(data, "per_terrain", dict)
        if not all(_is_count(n) for n in per_terrain.values()):
            raise WorkbenchError("per_terrain counts must be non-negative integers", path)
        size_px, px_per_m = v.key(patch, "size_px", int, "patch."), v.key(patch, "px_per_m", (int, float), "patch.")
        try:
            px_per_m = float(px_per_m)  # an integer too large for a float (JSON allows it) is no geometry either
        except OverflowError:
            px_per_m = math.inf
        if size_px < 1 or not 0 < px_per_m < math.inf:
            raise WorkbenchError(f"bad patch geometry {size_px} px at {px_per_m:g} px/m", path)
        n_samples, n_views = v.key(data, "n_samples", int), v.key(data, "n_views", int)
        if n_samples < 0 or n_views < 1:
            raise WorkbenchError(f"bad sizes: n_samples {n_samples}, n_views {n_views}", path)
        return cls(
            format=fmt,
            version=version,
            tool=v.key(data, "tool", dict),
            n_samples=n_samples,
            n_views=n_views,
            patch=PatchInfo(size_px=size_px, px_per_m=px_per_m),
            features=FeatureInfo(names=list(names), groups=dict(groups)),
            config=v.key(data, "config", dict),
            per_terrain={str(k): int(n) for k, n in per_terrain.items()},
            sources=[v.source(s, i) for i, s in enumerate(v.key(data, "sources", list))],
            files={role: files[role] for role in FILES},
            checksums=validate_checksums(data.get("checksums"), FILES, path) if shards is None else None,
            shards=shards,
        )


def read_info(directory: Path) -> DatasetInfo:
    """The validated info.json of the dataset at `directory`."""
    if not directory.exists():
        raise WorkbenchError("no such dataset", directory)
    if not directory.is_dir():
        raise WorkbenchError("not a workbench dataset (not a directory)", directory)
    path = directory / INFO_FILE
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise WorkbenchError(f"not a workbench dataset (no {INFO_FILE})", directory) from None
    except (OSError, UnicodeDecodeError) as e:
        raise WorkbenchError(f"cannot read ({e})", path) from None
    return DatasetInfo.from_json(text, path)


def info_sha256_line(raw: bytes) -> str:
    """The sidecar beside a dataset's info.json: its sha256, as `sha256sum` writes it (`sha256sum -c` checks it)."""
    return f"{sha256_bytes(raw)}  {INFO_FILE}\n"


def check_info_sha256(directory: Path) -> None:
    """Refuse an info.json whose bytes are not those its sidecar recorded (edited, or damaged). A dataset without
    the sidecar (written before it was, or a shard: the dataset's info.json records its shards' hashes) loads.
    Checked once the data agreed with it: an edit the files contradict is named as such first."""
    side = directory / INFO_SHA256_FILE
    try:
        recorded = side.read_text()
        raw = (directory / INFO_FILE).read_bytes()
    except FileNotFoundError as e:
        if Path(str(e.filename)) == side:
            return
        raise WorkbenchError("cannot read (No such file or directory)", e.filename) from None
    except (OSError, UnicodeDecodeError) as e:
        raise WorkbenchError(f"cannot read ({e})", side) from None
    if not re.fullmatch(rf"[0-9a-f]{{64}}  {re.escape(INFO_FILE)}\n?", recorded):
        raise WorkbenchError(f"not the sha256 line of {INFO_FILE} (\"HEX  {INFO_FILE}\")", side)
    if recorded.split()[0] != sha256_bytes(raw):
        raise WorkbenchError(f"sha256 differs from {INFO_SHA256_FILE} beside it (info.json was edited or damaged "
                             "after it was written)", directory / INFO_FILE)


def check_against_shards(info: DatasetInfo, shards: DatasetInfo, path: object) -> None:
    """Refuse a version-2 info.json that says other than its shards (`shards`: theirs combined), naming it."""
    def fail(what: str) -> None:
        raise WorkbenchError(f"{what} (info.json was changed after it was written)", path)

    if info.n_views != shards.n_views:
        fail(f"n_views is {info.n_views}, its shards hold {shards.n_views} views")
    if info.features.names != shards.features.names:
        difference = _names_difference(info.features.names, shards.features.names)
        fail(f"features.names differ from its shards' ({difference})")
    if info.features.groups != shards.features.groups:
        fail(f"features.groups ({groups_text(info.features.groups)}) differ from its shards' "
             f"({groups_text(shards.features.groups)})")
    mine, theirs = info.to_dict(), shards.to_dict()
    for key in ("patch", "per_terrain", "sources", "config"):
        if mine[key] != theirs[key]:
            fail(f"{key} differs from its shards'")


def check_compatible(a: DatasetInfo, a_path: object, b: DatasetInfo, b_path: object) -> None:
    """Raise a WorkbenchError naming both datasets unless their samples can stand in one dataset."""
    def fail(what: str) -> None:
        raise WorkbenchError(f"cannot combine with {a_path}: {what}", b_path)

    if a.features.names != b.features.names:
        fail(_names_difference(a.features.names, b.features.names))
    if a.features.groups != b.features.groups:
        fail(f"feature groups differ ({groups_text(a.features.groups)} vs {groups_text(b.features.groups)})")
    if a.n_views != b.n_views:
        fail(f"{a.n_views} views vs {b.n_views}")
    if a.patch != b.patch:
        fail(f"patch geometry differs ({a.patch.size_px} px at {a.patch.px_per_m:g} px/m vs "
             f"{b.patch.size_px} px at {b.patch.px_per_m:g} px/m)")


def combined_config(configs: list[dict[str, Any]]) -> dict[str, Any]:
    """One config for several datasets: theirs if they agree, else all of them in order, so none is lost."""
    if all(c == configs[0] for c in configs[1:]):
        return configs[0]
    return {"merged": list(configs)}


def combine(infos: list[DatasetInfo]) -> DatasetInfo:
    """The info of the concatenation of compatible datasets, sources in the given order."""
    counts: dict[str, int] = {}
    for info in infos:
        for t, n in info.per_terrain.items():
            counts[t] = counts.get(t, 0) + n
    per_terrain = {t: counts[t] for t in sorted(t for t in counts if t != NULL_KEY)}
    if NULL_KEY in counts:
        per_terrain[NULL_KEY] = counts[NULL_KEY]
    first = infos[0]
    return DatasetInfo(
        n_samples=sum(i.n_samples for i in infos),
        n_views=first.n_views,
        patch=first.patch,
        features=first.features,
        config=combined_config([i.config for i in infos]),
        per_terrain=per_terrain,
        sources=[s for i in infos for s in i.sources],
    )


class _Validator:
    """Type checks on parsed JSON that fail as one-line WorkbenchErrors naming the file."""

    def __init__(self, path: object):
        self.path = path

    def need(self, value: Any, types: type | tuple, what: str) -> Any:
        if not isinstance(value, types) or (isinstance(value, bool) and types in (int, (int, float))):
            raise WorkbenchError(f"{what} must be {_type_name(types)}, not {type(value).__name__}", self.path)
        return value

    def key(self, obj: dict, key: str, types: type | tuple, where: str = "") -> Any:
        if key not in obj:
            raise WorkbenchError(f"{where}{key} is missing", self.path)
        return self.need(obj[key], types, f"{where}{key}")

    def shard(self, s: Any, i: int) -> ShardRef:
        where = f"shards[{i}]."
        self.need(s, dict, f"shards[{i}]")
        rel = self.key(s, "path", str, where)
        # Relative and inside the dataset: a dataset must not point the reader elsewhere.
        parts = Path(rel).parts
        if not parts or Path(rel).is_absolute() or ".." in parts or parts[0] != SHARDS_DIR:
            raise WorkbenchError(f"{where}path must be a folder under {SHARDS_DIR}/, not {rel!r}", self.path)
        n, k = self.key(s, "n_samples", int, where), self.key(s, "n_sources", int, where)
        digest = self.key(s, "info_sha256", str, where)
        if not (_is_count(n) and _is_count(k) and len(digest) == 64):
            raise WorkbenchError(f"{where}: bad n_samples, n_sources or info_sha256", self.path)
        return ShardRef(rel, n, k, digest)

    def source(self, s: Any, i: int) -> SourceInfo:
        where = f"sources[{i}]."
        self.need(s, dict, f"sources[{i}]")
        duration = s.get("duration_s")
        if duration is not None:
            duration = float(self.need(duration, (int, float), f"{where}duration_s"))
        dropped = self.key(s, "dropped", dict, where)
        if not all(_is_count(n) for n in dropped.values()):
            raise WorkbenchError(f"{where}dropped counts must be non-negative integers", self.path)
        warnings = self.key(s, "warnings", list, where)
        return SourceInfo(
            path=self.key(s, "path", str, where),
            size_bytes=self.key(s, "size_bytes", int, where),
            sha256=self.key(s, "sha256", str, where),
            format=self.key(s, "format", str, where),
            duration_s=duration,
            n_samples=self.key(s, "n_samples", int, where),
            dropped={str(k): int(n) for k, n in dropped.items()},
            warnings=[str(w) for w in warnings],
        )


def _is_count(n: Any) -> bool:
    return isinstance(n, int) and not isinstance(n, bool) and n >= 0


def _type_name(types: type | tuple) -> str:
    names = {dict: "an object", list: "a list", str: "a string", int: "an integer", float: "a number"}
    types = types if isinstance(types, tuple) else (types,)
    return " or ".join(names.get(t, t.__name__) for t in types)


def groups_text(groups: dict[str, bool]) -> str:
    """feet=on, inertial=off, joints=on: the groups as messages name them."""
    return ", ".join(f"{g}={'on' if on else 'off'}" for g, on in sorted(groups.items()))


def _names_difference(a: list[str], b: list[str]) -> str:
    if len(a) != len(b):
        return f"{len(a)} features vs {len(b)}"
    i = next(i for i, (x, y) in enumerate(zip(a, b)) if x != y)
    return f"feature names differ at {i} ({a[i]!r} vs {b[i]!r})"
