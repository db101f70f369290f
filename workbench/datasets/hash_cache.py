"""The sha256s this user's loads have already verified, keyed by each file's identity and change stamps (as git's
index and DVC's state database keep them), so that loading a dataset again does not hash the same bytes again.

A file's entry holds only while its device, inode, size, mtime and ctime are all unchanged: any write, rename
over it, `touch` or `os.utime` (which sets ctime to now) misses. It cannot see damage that changes no stamp (bit
rot on the disk): `load(verify=True)`, `workbench info --verify` and `train`/`adapt` (full verification) never
read it. Set WORKBENCH_HASH_CACHE to a file path to move it, or to `off` to hash on every load.
"""

from __future__ import annotations

import os
import sqlite3
import threading
import time
from pathlib import Path

ENV = "WORKBENCH_HASH_CACHE"
# A file changed within this many seconds of being hashed could change again within the same timestamp tick
# and keep its stamps ("racy git"): such a hash is used but not remembered.
SETTLE_S = 2.0

Key = tuple[str, int, int, int, int, int]  # realpath, st_dev, st_ino, st_size, st_mtime_ns, st_ctime_ns

_lock = threading.Lock()
_conn: tuple[int, str, sqlite3.Connection | None] | None = None  # (pid, path, connection or None: unusable)


def location() -> Path | None:
    """The cache file, or None when turned off."""
    value = os.environ.get(ENV)
    if value is not None:
        return None if value.strip().lower() in ("", "off", "0", "false", "no") else Path(value)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "workbench" / "verified-sha256.sqlite3"


def key_of(path: Path, st: os.stat_result) -> Key:
    return (os.path.realpath(path), st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def lookup(key: Key) -> str | None:
    """The sha256 recorded for exactly this file state, or None."""
    conn = _connect()
    if conn is None:
        return None
    try:
        with _lock:
            row = conn.execute("SELECT sha256 FROM verified WHERE path=? AND dev=? AND ino=? AND size=? AND "
                               "mtime_ns=? AND ctime_ns=?", key).fetchone()
    except sqlite3.Error:
        return None
    return row[0] if row else None


def remember(key: Key, digest: str) -> None:
    """Record that this file state hashed to `digest` (skipped while the file may still be changing)."""
    if time.time() - max(key[4], key[5]) / 1e9 < SETTLE_S:
        return
    conn = _connect()
    if conn is None:
        return
    try:
        with _lock, conn:
            conn.execute("INSERT OR REPLACE INTO verified VALUES (?, ?, ?, ?, ?, ?, ?)", (*key, digest))
    except sqlite3.Error:
        pass  # a cache that cannot be written costs a hash next time, nothing else


def _connect() -> sqlite3.Connection | None:
    global _conn
    path = location()
    if path is None:
        return None
    with _lock:
        if _conn is not None and _conn[0] == os.getpid() and _conn[1] == str(path):
            return _conn[2]
        conn: sqlite3.Connection | None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            conn = sqlite3.connect(path, timeout=5.0, check_same_thread=False)
            # Write-ahead log, no fsync per commit: a crash may lose the last entries (they cost a hash next
            # time), never consistency; a synced commit took 13 ms, more than hashing a small file.
            conn.execute("PRAGMA journal_mode=WAL")
            conn.execute("PRAGMA synchronous=NORMAL")
            with conn:
                conn.execute("CREATE TABLE IF NOT EXISTS verified (path TEXT, dev INTEGER, ino INTEGER, "
                             "size INTEGER, mtime_ns INTEGER, ctime_ns INTEGER, sha256 TEXT, "
                             "PRIMARY KEY (path, dev, ino))")
        except (OSError, sqlite3.Error):
            conn = None  # read-only home, a locked or damaged file: load as if there were no cache
        _conn = (os.getpid(), str(path), conn)
        return conn
