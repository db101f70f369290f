"""Each dataset file's size and sha256, recorded in info.json when it is written and checked when it is loaded.

Every load checks every file's size, and the sha256 of `samples.parquet` and `views.npy` (small beside the
patches; a hash an earlier load verified for the unchanged file is taken from hash_cache.py, checked "sha256-cached");
the sha256 of `patches.npy` (GBs in real use) only when asked: `load(..., verify=True)`, or within
`full_verification()`, which `train` and `adapt` use and where each file is hashed at most once (never from the cache).
"""

from __future__ import annotations

import contextvars
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from ..errors import WorkbenchError
from ..hashing import sha256
from . import hash_cache

ALGORITHM = "sha256"
ALWAYS_HASHED = ("samples", "views")  # roles whose hash every load checks; the others' sizes only
CACHED = "sha256-cached"  # how `checked` marks a hash an earlier load verified for the file's unchanged state

# None: no full verification asked for; a dict: on, with the files already hashed in this context (file key ->
# the hash they matched), so that a command loading a dataset twice hashes its patches once.
_FULL: contextvars.ContextVar[dict[tuple, str] | None] = contextvars.ContextVar("workbench_full_verify",
                                                                                default=None)


def record_files(directory: Path, files: dict[str, str]) -> dict[str, dict[str, Any]]:
    """role -> {"size_bytes", "sha256"} of the files just written in `directory`, for info.json."""
    return {role: {"size_bytes": (directory / name).stat().st_size, ALGORITHM: sha256(directory / name)}
            for role, name in sorted(files.items())}


def check_files(directory: Path, files: dict[str, str], checksums: dict[str, dict[str, Any]] | None,
                verify: bool | None = None) -> dict[str, str]:
    """Refuse a dataset file whose size or hash differs from what info.json recorded, as a one-line WorkbenchError
    naming the file; returns what was checked, file path -> "sha256" (size and hash) or "size" (size only).

    `verify` (None: as the ambient `full_verification()` says) hashes every file, patches.npy included. A dataset
    without checksums (written before they were recorded) is not checked here."""
    if checksums is None:
        return {}
    seen = _FULL.get()
    full = verify if verify is not None else seen is not None
    checked: dict[str, str] = {}
    for role, name in files.items():
        path = directory / name
        want = checksums[role]
        try:
            st = path.stat()
        except FileNotFoundError:
            raise WorkbenchError("missing (the dataset is incomplete)", path) from None
        except OSError as e:
            raise WorkbenchError(f"cannot read ({e.strerror})", path) from None
        if st.st_size != want["size_bytes"]:
            raise WorkbenchError(f"{st.st_size} bytes, info.json records {want['size_bytes']} (truncated, or "
                                 "changed since it was written)", path)
        if not (full or role in ALWAYS_HASHED):
            checked[str(path)] = "size"
            continue
        key = hash_cache.key_of(path, st)
        if not full and hash_cache.lookup(key) == want[ALGORITHM]:
            checked[str(path)] = CACHED
            continue
        if seen is None or seen.get(key) != want[ALGORITHM]:
            if _hash(path) != want[ALGORITHM]:
                raise WorkbenchError(f"{ALGORITHM} differs from info.json (the file was changed or damaged)", path)
            if seen is not None:
                seen[key] = want[ALGORITHM]
            hash_cache.remember(key, want[ALGORITHM])
        checked[str(path)] = ALGORITHM
    return checked


@contextmanager
def full_verification(on: bool = True) -> Iterator[None]:
    """Within the block, every dataset load hashes every file (patches.npy too), each file once per block."""
    token = _FULL.set({} if on else None)
    try:
        yield
    finally:
        _FULL.reset(token)


def validate_checksums(value: Any, roles: dict[str, str], path: object) -> dict[str, dict[str, Any]] | None:
    """info.json's optional `checksums` table, checked: one {size_bytes, sha256} per file role."""
    if value is None:
        return None
    if not isinstance(value, dict):
        raise WorkbenchError(f"checksums must be an object, not {type(value).__name__}", path)
    out = {}
    for role in roles:
        entry = value.get(role)
        if not isinstance(entry, dict):
            raise WorkbenchError(f"checksums.{role} is missing or not an object", path)
        size, digest = entry.get("size_bytes"), entry.get(ALGORITHM)
        if not isinstance(size, int) or isinstance(size, bool) or size < 0:
            raise WorkbenchError(f"checksums.{role}.size_bytes must be a non-negative integer, not {size!r}", path)
        if not (isinstance(digest, str) and len(digest) == 64 and all(c in "0123456789abcdef" for c in digest)):
            raise WorkbenchError(f"checksums.{role}.{ALGORITHM} must be 64 lowercase hex digits", path)
        out[role] = {"size_bytes": size, ALGORITHM: digest}
    return out


def _hash(path: Path) -> str:
    try:
        return sha256(path)
    except OSError as e:
        raise WorkbenchError(f"cannot read ({e.strerror})", path) from None
