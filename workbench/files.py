"""The one way outputs reach disk: built under a temporary sibling name, renamed into place once complete, and an
output that exists is replaced only when asked (`--force`), never left half-written or hidden."""

from __future__ import annotations

import errno
import os
import re
import shutil
import tempfile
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
    probe_folder(path.parent)


def probe_folder(folder: Path, *, made: bool = False) -> None:
    """Refuse a folder outputs cannot be made in, found now and not after the work: outputs land beside their
    path. A file is created there and removed, so that what the OS itself refuses is found too (a read-only mount,
    /sys as root, where permission bits allow it), named with the errno text. With `made`, the folder is made
    later where absent: its nearest existing ancestor is probed."""
    folder = Path(os.path.abspath(folder)) if made else folder
    while made and not folder.exists() and not folder.is_symlink() and folder != folder.parent:
        folder = folder.parent
    if not folder.is_dir():
        raise WorkbenchError(f"cannot write there ({os.strerror(errno.ENOTDIR)})", folder)
    try:
        fd, probe = tempfile.mkstemp(prefix=".workbench-probe-", dir=folder)
        os.close(fd)
        os.unlink(probe)
    except OSError as e:
        raise WorkbenchError(f"cannot write there ({os_error_text(e)})", folder) from None


def os_error_text(e: OSError) -> str:
    """What the OS said, as its errno text ("No space left on device"), else the message on one line."""
    if e.errno:
        return os.strerror(e.errno)
    return " ".join(str(e).split()) or type(e).__name__


class WriteError(WorkbenchError):
    """The OS refused to write an output: `path` is the output, `reason` the errno text."""

    def __init__(self, reason: str, path: object):
        self.reason = reason
        super().__init__(f"cannot write ({reason})", path)


def write_error(e: OSError, path: str | os.PathLike) -> WriteError:
    """The one-line error for `e`, raised writing the output `path` (or its temporary), naming `path`."""
    return WriteError(os_error_text(e), path)


def library_write_error(e: Exception, path: str | os.PathLike) -> WriteError:
    """The one-line error for a library's own exception about a write (rerun's and safetensors' RuntimeErrors quote
    Rust's "... (os error 28)"), naming `path`, with the errno text where one is quoted."""
    if isinstance(e, OSError):
        return write_error(e, path)
    code = re.search(r"\(os error (\d+)\)", str(e))
    return WriteError(os.strerror(int(code[1])) if code else " ".join(str(e).split()), path)


@contextmanager
def writing(path: str | os.PathLike, *temporaries: str | os.PathLike) -> Iterator[None]:
    """Within the block, an OSError writing the output `path` is a one-line WorkbenchError naming it: one raised
    for `path`, for a file under it, or under its temporary (`partial_path`, and `temporaries`), or one naming no
    file (a write to an open file: ENOSPC, EDQUOT). One naming another file (an input) is left as it is."""
    path = Path(path)
    places = [Path(os.path.abspath(p)) for p in (path, partial_path(path), *temporaries)]
    try:
        yield
    except OSError as e:
        named = [Path(os.path.abspath(os.fsdecode(f))) for f in (e.filename, e.filename2)
                 if isinstance(f, (str, bytes, os.PathLike))]
        if named and not any(f.is_relative_to(p) for f in named for p in places):
            raise
        raise write_error(e, path) from None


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
    with writing(path):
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
