"""The operator's preference order: a TOML `order` list, most preferred first, equal terrains grouped."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..config import load_toml
from ..errors import WorkbenchError


@dataclass(frozen=True)
class Preferences:
    """An operator's ranking of terrains, most preferred first; equal ones share a group."""

    order: tuple[tuple[str, ...], ...]  # rank groups, most preferred first

    @property
    def rank(self) -> dict[str, int]:
        """terrain -> rank (0 = most preferred); equal-preference terrains share a rank."""
        return {t: r for r, group in enumerate(self.order) for t in group}

    @property
    def terrains(self) -> list[str]:
        return [t for group in self.order for t in group]

    def restricted(self, terrains) -> Preferences:
        """The ranking of only these terrains (groups left empty are dropped)."""
        keep = set(terrains)
        return Preferences(tuple(g for g in (tuple(t for t in grp if t in keep) for grp in self.order) if g))

    def to_json(self) -> list[list[str]]:
        return [list(g) for g in self.order]


def parse(order: object, where: object = None) -> Preferences:
    if not isinstance(order, list) or not order:
        raise WorkbenchError('needs `order = ["most preferred", ..., "least preferred"]` (a non-empty list)', where)
    groups = []
    for entry in order:
        group = entry if isinstance(entry, list) else [entry]
        if not group or not all(isinstance(t, str) and t for t in group):
            raise WorkbenchError(f"order entries must be terrain names or lists of them, not {entry!r}", where)
        groups.append(tuple(group))
    names = [t for g in groups for t in g]
    dup = sorted({t for t in names if names.count(t) > 1})
    if dup:
        raise WorkbenchError(f"terrain(s) ranked twice: {', '.join(dup)}", where)
    return Preferences(tuple(groups))


def read_preferences(path: str | Path) -> Preferences:
    """Read an operator's ranking.

    Args:
        path: a TOML file holding `order = ["concrete", ["dirt", "gravel"], "grass"]`, most preferred first;
            terrains of equal preference share a list.

    Returns:
        The ranking.

    Raises:
        WorkbenchError: naming the file and what is wrong with it.
    """
    data = load_toml(path)
    unknown = sorted(set(data) - {"order"})
    if unknown:
        raise WorkbenchError(f"unknown key(s) {', '.join(unknown)}; the file holds `order = [...]`", path)
    if "order" not in data:
        raise WorkbenchError('no `order = [...]` list of terrains, most preferred first', path)
    return parse(data["order"], path)
