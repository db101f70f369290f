"""Build typed ROS messages of either ROS version from plain nested values (dicts, numbers, arrays).

Field names match case-insensitively, so one description serves ROS1's CameraInfo `K` and ROS2's `k`;
fields a version lacks are dropped and fields left out get their zero value (e.g. ROS1's Header.seq).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

_NUMPY = {
    "bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
    "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32,
    "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64,
}
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4


def stamp(ns: int) -> dict[str, int]:
    """A builtin Time value from integer nanoseconds."""
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def build(store: Typestore, typename: str, value: dict[str, Any]) -> Any:
    """The `typename` message of `store` holding `value`."""
    return _builder(store, typename)(value)


_CACHE: dict[tuple[int, str], Callable[[Any], Any]] = {}


def _builder(store: Typestore, typename: str) -> Callable[[Any], Any]:
    # Compiled once per type: the simulator builds hundreds of messages per simulated second.
    key = (id(store), typename)
    fn = _CACHE.get(key)
    if fn is None:
        _, fields = store.fielddefs[typename]
        plan = [(fname, fname.lower(), _converter(store, kind, detail)) for fname, (kind, detail) in fields]
        cls = store.types[typename]

        def fn(value: Any) -> Any:
            given = {k.lower(): v for k, v in (value or {}).items()}
            return cls(**{fname: conv(given.get(low)) for fname, low, conv in plan})

        _CACHE[key] = fn
    return fn


def _converter(store: Typestore, kind: int, detail: Any) -> Callable[[Any], Any]:
    if kind == _BASE:
        base = detail[0]
        if base == "string":
            return lambda v: "" if v is None else str(v)
        if base.startswith("float"):
            return lambda v: 0.0 if v is None else float(v)
        if base == "bool":
            return lambda v: bool(v)
        return lambda v: 0 if v is None else int(v)
    if kind == _NAME:
        return _builder(store, detail)  # a nested message: its own builder, compiled once
    (sub_kind, sub_detail), length = detail
    if sub_kind == _BASE and sub_detail[0] != "string":
        dtype = _NUMPY[sub_detail[0]]

        def numeric(v: Any) -> np.ndarray:
            arr: np.ndarray = np.asarray([] if v is None else v, dtype=dtype).ravel()
            if kind == _ARRAY:
                if arr.size == 0:
                    return np.zeros(length, dtype)
                if arr.size != length:
                    raise ValueError(f"array needs {length} values, got {arr.size}")
            return arr

        return numeric
    item = _converter(store, sub_kind, sub_detail)
    if kind == _ARRAY:
        return lambda v: [item(x) for x in (v if v is not None else [None] * length)]
    return lambda v: [item(x) for x in (v or [])]
