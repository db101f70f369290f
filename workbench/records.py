"""Typed records that cross stages (a model's metadata, the adapt report, topic statistics) to and from the JSON their
files keep: dataclasses inside the program, plain JSON at the edge, with the documented keys unchanged."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, TypeVar

T = TypeVar("T")


def to_json(obj: Any) -> Any:
    """Plain JSON data of a record: dataclass fields in order, an optional field left out while it is None (a key
    that a file of this kind only has sometimes), a field named `extra` merged in (keys kept from the file as read),
    NaN and ±inf as null (JSON has none)."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.name == "extra":
                out.update({k: to_json(v) for k, v in value.items() if k not in out})
            elif value is not None or f.metadata.get("keep_none"):
                out[f.name] = to_json(value)
        return out
    if isinstance(obj, dict):
        return {str(k): to_json(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_json(v) for v in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if hasattr(obj, "item") and callable(obj.item):  # a numpy scalar
        return to_json(obj.item())
    return obj


def keep_none(default: Any = None) -> Any:
    """A field written as null when it is None (the file's key is always there, e.g. an unassigned terrain)."""
    return dataclasses.field(default=default, metadata={"keep_none": True})


class RecordError(ValueError):
    """JSON that does not fit the record: the message names the key path."""


def from_json(cls: type[T], data: Any, where: str = "") -> T:
    """A `cls` record from JSON data: nested records, lists, dicts and optional values by the field types; a key
    the record lacks goes to its `extra` field if it has one, else it is an error; a missing key takes the field's
    default (a key newer than the file) or is an error."""
    return typing.cast(T, _convert(cls, data, where or cls.__name__))


def _convert(hint: Any, value: Any, where: str) -> Any:
    if hint is Any:
        return value
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(arg, value, where)
            except RecordError as e:
                errors.append(str(e))
        raise RecordError(errors[0] if errors else f"{where}: unexpected null")
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise RecordError(f"{where}: expected a list, not {type(value).__name__}")
        (item,) = typing.get_args(hint)[:1] or (Any,)
        items = [_convert(item, v, f"{where}[{i}]") for i, v in enumerate(value)]
        return items if origin is list else tuple(items)
    if origin is dict:
        if not isinstance(value, dict):
            raise RecordError(f"{where}: expected a table, not {type(value).__name__}")
        _, item = typing.get_args(hint) or (str, Any)
        return {k: _convert(item, v, f"{where}.{k}") for k, v in value.items()}
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return _record(hint, value, where)
    if hint is float:
        if value is None:  # written from NaN: an undefined metric
            return math.nan
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
    elif hint is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
    elif isinstance(hint, type) and isinstance(value, hint):
        return value
    raise RecordError(f"{where}: expected {getattr(hint, '__name__', hint)}, not {type(value).__name__}")


def _record(cls: type, value: Any, where: str) -> Any:
    if not isinstance(value, dict):
        raise RecordError(f"{where}: expected a table, not {type(value).__name__}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    kwargs: dict[str, Any] = {}
    extra = {}
    for key, v in value.items():
        if key in fields and key != "extra":
            kwargs[key] = _convert(hints[key], v, f"{where}.{key}")
        else:
            extra[key] = v
    if extra:
        if "extra" not in fields:
            raise RecordError(f"{where}: unknown key(s) {', '.join(sorted(extra))}")
        kwargs["extra"] = extra
    missing = [n for n, f in fields.items() if n not in kwargs and f.default is dataclasses.MISSING
               and f.default_factory is dataclasses.MISSING]
    if missing:
        raise RecordError(f"{where}: missing key(s) {', '.join(missing)}")
    return cls(**kwargs)
