"""Per-terrain sample counts of a dataset's labels, shared by the writer, the reader and `describe`."""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable

NULL_KEY = "null"  # JSON key under which unlabeled samples are counted (JSON objects cannot have a null key)


def per_terrain_counts(labels: Iterable[str | None]) -> dict[str | None, int]:
    """Samples per terrain, sorted by name, with unlabeled samples (None) last; only terrains present appear."""
    counts = Counter(labels)
    out: dict[str | None, int] = {t: counts[t] for t in sorted(t for t in counts if t is not None)}
    if None in counts:
        out[None] = counts[None]
    return out


def counts_to_json(counts: dict[str | None, int]) -> dict[str, int]:
    """`per_terrain_counts` with None spelled as the "null" key, ready for json.dumps."""
    return {NULL_KEY if t is None else t: int(n) for t, n in counts.items()}
