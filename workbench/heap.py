"""Giving the C heap's free memory back to the system: a long closed-loop walk makes and drops arrays of a few MB
(tiles, windows, frames) that glibc keeps in its heap once its adaptive mmap threshold has risen past them."""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import cache


@cache
def _libc() -> ctypes.CDLL | None:
    name = ctypes.util.find_library("c")
    try:
        lib = ctypes.CDLL(name) if name else None
    except OSError:
        return None
    return lib if lib is not None and hasattr(lib, "malloc_trim") else None


def trim() -> bool:
    """Return the heap's free pages to the system (glibc's malloc_trim); False where there is no glibc."""
    lib = _libc()
    return bool(lib.malloc_trim(0)) if lib is not None else False
