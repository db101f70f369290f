"""Terrain labels for samples: one terrain for a whole log, or time ranges from a CSV of start, end, terrain."""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..config import read_user_text
from ..errors import WorkbenchError

NAME = re.compile(r"^[a-z0-9][a-z0-9_\-]*$")  # terrain names are identifiers: they key preferences and tables


@dataclass(frozen=True)
class LabelRange:
    start_s: float  # seconds from the recording's start
    end_s: float
    terrain: str


def check_terrain_name(name: str, where: object = None) -> str:
    if not NAME.match(name):
        raise WorkbenchError(f"terrain name {name!r} must be lower-case letters, digits, '_' or '-'", where)
    return name


def read_label_ranges(path: str | Path) -> list[LabelRange]:
    """Ranges from a CSV with columns start, end, terrain (seconds from the recording's start)."""
    path = Path(path)
    text = read_user_text(path, "labels file")
    reader = csv.DictReader(line for line in text.splitlines() if line.strip() and not line.startswith("#"))
    reader.fieldnames = [f.strip() for f in (reader.fieldnames or [])]
    rows = [{k: (v or "").strip() for k, v in row.items() if k} for row in reader]
    if not rows or not {"start", "end", "terrain"} <= set(reader.fieldnames):
        raise WorkbenchError(f"labels file needs a header row 'start,end,terrain' and at least one range "
                             f"(found header {','.join(reader.fieldnames) or 'none'})", path)
    ranges = []
    for n, row in enumerate(rows, start=2):
        try:
            start, end = float(row["start"]), float(row["end"])
        except (TypeError, ValueError):
            raise WorkbenchError(f"line {n}: start and end must be numbers (seconds)", path) from None
        if not (np.isfinite(start) and np.isfinite(end)):
            raise WorkbenchError(f"line {n}: start and end must be finite seconds", path)
        if start < 0 or end <= start:
            raise WorkbenchError(f"line {n}: range {row['start']}..{row['end']} is empty or negative", path)
        ranges.append(LabelRange(start, end, check_terrain_name((row["terrain"] or "").strip(), path)))
    ranges.sort(key=lambda r: r.start_s)
    for a, b in zip(ranges, ranges[1:]):
        if b.start_s < a.end_s:
            raise WorkbenchError(f"ranges {a.start_s:g}-{a.end_s:g} ({a.terrain}) and {b.start_s:g}-{b.end_s:g} "
                                 f"({b.terrain}) overlap", path)
    return ranges


def check_ranges_fit(ranges: list[LabelRange], duration_s: float, labels_path: object, rec_path: object) -> None:
    for r in ranges:
        if r.start_s >= duration_s:
            raise WorkbenchError(f"range {r.start_s:g}-{r.end_s:g} s ({r.terrain}) starts after the end of "
                                 f"{rec_path} ({duration_s:.1f} s)", labels_path)


def assign(time_s: np.ndarray, terrain: str | None, ranges: list[LabelRange] | None) -> list[str | None]:
    if terrain is not None:
        return [terrain] * len(time_s)
    out: list[str | None] = [None] * len(time_s)
    for r in ranges or []:
        for i in np.flatnonzero((time_s >= r.start_s) & (time_s < r.end_s)):
            out[i] = r.terrain
    return out
