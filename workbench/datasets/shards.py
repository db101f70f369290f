"""Version-2 datasets: the info.json that lists a folder's shards, and combining datasets or adding shards by
linking their files (never copying patches) under a new info.json."""

from __future__ import annotations

import errno
import logging
import os
import shutil
from collections.abc import Sequence
from pathlib import Path

from ..errors import WorkbenchError
from ..files import atomic_output, check_out
from ..hashing import sha256_bytes
from .checksums import record_files
from .info import (
    FORMAT_VERSION,
    INFO_FILE,
    INFO_SHA256_FILE,
    SHARDS_DIR,
    DatasetInfo,
    ShardRef,
    check_compatible,
    combine,
    info_sha256_line,
    read_info,
)
from .reader import load
from .writer import replaceable

logger = logging.getLogger("workbench.datasets")  # the package's; the command prints it on stderr


def shard_name(i: int) -> str:
    """The folder of shard `i`, relative to the dataset folder."""
    return f"{SHARDS_DIR}/{i:05d}"


def index_shards(folder: Path, names: Sequence[str]) -> DatasetInfo:
    """Write the version-2 info.json of `folder` listing the shards `names` (relative folders, in order, each
    holding a complete one-folder dataset); returns it. Shards must be compatible (features, views, patch)."""
    refs: list[ShardRef] = []
    infos: list[DatasetInfo] = []
    for name in names:
        raw = (folder / name / INFO_FILE).read_bytes()
        info = DatasetInfo.from_json(raw.decode(), folder / name / INFO_FILE)
        if infos:
            check_compatible(infos[0], folder / names[0], info, folder / name)
        infos.append(info)
        refs.append(ShardRef(name, info.n_samples, len(info.sources), sha256_bytes(raw)))
    if not infos:
        raise WorkbenchError("no shards to list", folder)
    whole = combine(infos)
    whole.version, whole.shards = FORMAT_VERSION, refs
    text = whole.to_json()
    (folder / INFO_SHA256_FILE).write_text(info_sha256_line(text.encode()))  # an edit of info.json is found
    (folder / INFO_FILE).write_text(text)  # last: a folder with info.json is complete
    return whole


def shard_folders(path: Path) -> list[Path]:
    """The shard folders of the dataset at `path`, in order: its listed shards, or the folder itself (version 1)."""
    info = read_info(path)
    return [path] if info.shards is None else [path / s.path for s in info.shards]


def merge(inputs: Sequence[str | os.PathLike], out: str | os.PathLike, force: bool = False) -> Path:
    """The datasets `inputs` end to end as one version-2 dataset at `out` (sources renumbered): every input is
    verified (patches hashed too, so that damage is not passed on), then each shard's files are hard-linked
    into `out/shards/`. On a filesystem without hard links they are copied (a note on stderr says so)."""
    if not inputs:
        raise WorkbenchError("merge needs at least one dataset")
    out = Path(out)
    check_out(out, force, replaceable=replaceable, what="dataset")
    parts = [load(Path(p), verify=True) for p in inputs]
    for d, p in zip(parts[1:], inputs[1:]):
        check_compatible(parts[0].info, inputs[0], d.info, p)
    with atomic_output(out, folder=True) as tmp:
        names: list[str] = []
        for p in inputs:
            for src in shard_folders(Path(p)):
                names.append(shard_name(len(names)))
                place_shard(src, tmp / names[-1])
        index_shards(tmp, names)
        check_out(out, force, replaceable=replaceable, what="dataset")  # again: another process may have written
    return out


def place_shard(src: Path, dst: Path) -> None:
    """Link (else copy) the one-folder dataset `src` to `dst`. One written before checksums were recorded gets
    them in its new info.json; otherwise the info.json is the same file, so its recorded hash still holds."""
    info = read_info(src)
    dst.mkdir(parents=True)
    for name in info.files.values():
        _link(src / name, dst / name)
    if info.checksums is None:
        info.checksums = record_files(dst, info.files)
        (dst / INFO_FILE).write_text(info.to_json())
    else:
        _link(src / INFO_FILE, dst / INFO_FILE)


_copied_warned = False


def _link(src: Path, dst: Path) -> None:
    global _copied_warned
    try:
        os.link(src, dst)
    except OSError as e:
        if e.errno not in (errno.EXDEV, errno.EPERM, errno.EMLINK, errno.ENOTSUP):
            raise WorkbenchError(f"cannot link into {dst.parent} ({e.strerror})", src) from None
        if not _copied_warned:
            logger.warning(f"workbench: note: {src.parent}: cannot hard-link ({e.strerror}); copying its files instead")
            _copied_warned = True
        shutil.copyfile(src, dst)
