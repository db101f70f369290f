"""A package's public names, imported on first use: `import workbench.ingest` must not import torch, OpenCV and
rerun (the command starts in half a second, not ten), yet `workbench.ingest.ingest` is the package's entry point.

A package lists its names in `__all__` and imports them under `if TYPE_CHECKING:` (so that mypy, ruff and the API
reference see where each comes from), then sets `__getattr__ = lazy_exports(__name__, __file__)`, which reads
those imports from its source and imports a name's module when the name is first asked for."""

from __future__ import annotations

import ast
import importlib
import sys
from collections.abc import Callable
from pathlib import Path


def _type_checking_imports(source: str) -> dict[str, str]:
    """Name -> relative module, for every `from .m import name` inside `if TYPE_CHECKING:`."""
    found: dict[str, str] = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.If) and isinstance(node.test, ast.Name) and node.test.id == "TYPE_CHECKING":
            for stmt in node.body:
                if isinstance(stmt, ast.ImportFrom):
                    for alias in stmt.names:
                        found[alias.asname or alias.name] = "." * stmt.level + (stmt.module or "")
    return found


def lazy_exports(package: str, init_file: str) -> Callable[[str], object]:
    """The module `__getattr__` of `package` (whose `__init__.py` is `init_file`)."""
    where = _type_checking_imports(Path(init_file).read_text(encoding="utf-8"))

    def __getattr__(name: str) -> object:
        module = where.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        setattr(sys.modules[package], name, value)  # found once: later lookups do not come here
        return value

    return __getattr__
