"""The one way outputs reach disk: built under a temporary sibling name, renamed into place once complete, and an
output that exists is replaced only when asked (`--force`), never left half-written or hidden."""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from .errors import WorkbenchError


def partial_path(path: str | os.PathLike) -> Path:
    """The temporary sibling an output is built under: hidden, and per process so that two writers aiming at the
    same place do not trample each other's files."""
    path = Path(path)
    return path.with_name(f".{path.name}.partial-{os.getpid()}")


def check_out(path: str | os.PathLike, force: bool, *, file: bool = False,
              replaceable: Callable[[Path], bool] | None = None, what: str = "output") -> None:
    """Refuse an output path before any work: one that exists without `force`, a folder where a file is meant,
    a missing parent folder, or (with `replaceable`) something that is not the kind of output it would replace."""
    path = Path(path)
    if file and path.is_dir():
        raise WorkbenchError("is a directory; give a file name", path)
    if path.exists() or path.is_symlink():
        if not force:
            raise WorkbenchError("already exists (use --force to overwrite)", path)
        # --force replaces an output of the same kind, never anything else: a mistyped --out must not delete a
        # folder of someone's.
        if replaceable is not None and not replaceable(path):
            raise WorkbenchError(f"exists and is not a workbench {what}; refusing to overwrite it", path)
    if not path.parent.exists():
        raise WorkbenchError("output folder does not exist", path.parent)
    if not os.access(path.parent, os.W_OK | os.X_OK):  # found now, not after the work (outputs land beside it)
        raise WorkbenchError("cannot write there (permission denied)", path.parent)


def remove(path: Path) -> None:
    """Delete a file, a link or a folder, if there is one."""
    if path.is_symlink() or path.is_file():
        path.unlink()
    elif path.exists():
        shutil.rmtree(path)


def install(tmp: Path, path: Path) -> None:
    """Rename the finished `tmp` to `path`. A folder already there is moved aside first and deleted only once the
    new one is in place; if that rename fails, the old one is put back."""
    if not (path.is_dir() and not path.is_symlink()):
        os.replace(tmp, path)  # a file (or nothing) at `path` is replaced in one step
        return
    old = path.with_name(f".{path.name}.old-{os.getpid()}")
    remove(old)
    os.rename(path, old)
    try:
        os.rename(tmp, path)
    except BaseException:
        os.rename(old, path)
        raise
    remove(old)


@contextmanager
def atomic_output(path: str | os.PathLike, *, folder: bool = False) -> Iterator[Path]:
    """The temporary path to write `path` under (a fresh empty folder with `folder=True`): installed at `path` when
    the block ends normally, deleted when it raises."""
    path = Path(path)
    tmp = partial_path(path)
    remove(tmp)
    if folder:
        tmp.mkdir(parents=True)
    try:
        yield tmp
        install(tmp, path)
    finally:
        remove(tmp)


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write a text file atomically."""
    with atomic_output(path) as tmp:
        tmp.write_text(text)
