"""Fill configuration dataclasses from TOML tables, rejecting keys the dataclass does not have."""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from .errors import WorkbenchError

T = TypeVar("T")


def read_user_text(path: str | Path, what: str) -> str:
    """The text of a file the user named (`what` it should be, for the message), or a one-line error."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8-sig")  # an editor's or Excel's byte-order mark is not content
    except FileNotFoundError:
        raise WorkbenchError(f"no such {what}", path) from None
    except IsADirectoryError:
        raise WorkbenchError(f"is a directory, not a {what}", path) from None
    except OSError as e:
        raise WorkbenchError(f"cannot read the {what}: {e.strerror}", path) from None
    except UnicodeDecodeError:
        raise WorkbenchError(f"the {what} is not UTF-8 text", path) from None


def load_toml(path: str | Path) -> dict[str, Any]:
    text = read_user_text(path, "TOML file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise WorkbenchError(f"not valid TOML: {e}", path) from None


def load_config(cls: type[T], path: str | Path, base: T | None = None, *,
                adjust: Callable[[T], T] | None = None) -> T:
    """A `cls` instance from a TOML file the user named, then `adjust` (the command-line flags, which win over the
    file and are checked by the caller), then the configuration's own `validate()` if it has one: every error
    names the file and the setting."""
    try:
        config = from_dict(cls, load_toml(path), base)
        if adjust is not None:
            config = adjust(config)
        check = getattr(config, "validate", None)
        if callable(check):
            check()
        return config
    except WorkbenchError as e:
        if e.path is not None:
            raise
        raise WorkbenchError(str(e), path) from None


def from_dict(cls: type[T], data: dict[str, Any], base: T | None = None, where: str = "",
              source: object | None = None) -> T:
    """A `cls` instance: `base` (or the defaults) with the values of `data` replaced, nested tables included.
    An unknown key or a value of the wrong type is a WorkbenchError naming the setting (and `source`, the file)."""
    hints = typing.get_type_hints(cls)
    known = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]  # T is a dataclass (typing cannot say)
    current_base: Any = base if base is not None else cls()
    changes = {}
    for key, value in data.items():
        if key not in known:
            raise WorkbenchError(f"unknown setting {where + key!r}; known: {', '.join(known)}", source)
        hint = hints[key]
        current = getattr(current_base, key)
        if dataclasses.is_dataclass(current):
            if not isinstance(value, dict):
                raise WorkbenchError(f"setting {where + key!r} must be a table", source)
            changes[key] = from_dict(type(current), value, current, f"{where}{key}.", source)
        else:
            changes[key] = _coerce(value, hint, f"{where}{key}", source)
    return typing.cast(T, dataclasses.replace(current_base, **changes))


def _coerce(value: Any, hint: Any, name: str, source: object | None) -> Any:
    origin = typing.get_origin(hint)
    if origin is tuple:
        return tuple(value)
    allowed = typing.get_args(hint) if origin in (typing.Union, types.UnionType) else (hint,)
    if value is None and type(None) in allowed:
        return None
    for t in allowed:
        if t is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if isinstance(t, type) and isinstance(value, t):
            return value
    raise WorkbenchError(f"setting {name!r} has the wrong type ({type(value).__name__})", source)
