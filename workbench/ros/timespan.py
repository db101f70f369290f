"""The consistent time span of a recording: log times far outside the rest (a clock that jumped, an edited or
damaged timestamp) are named in a warning and left out of start, end and duration, which would otherwise say
the log lasts centuries."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from .recording import TopicStats

# An outlier lies beyond the central 98 % of all log times (so at most 1 % of the messages at either end) and is
# cut off from them by a gap longer than both that central span and a minute: a slow topic before the busy ones
# start, or a recording that pauses, keeps its messages; a time years (or minutes, in a short log) away does not.
TAIL = 0.01
MIN_GAP_NS = 60_000_000_000
MIN_MESSAGES = 20  # fewer messages than this say too little about what is "the rest"


@dataclass(frozen=True)
class Span:
    """The log-time window that the bulk of a recording's messages fill, inclusive."""

    first_ns: int
    last_ns: int


def consistent_span(times: np.ndarray) -> Span | None:
    """The window of `times` (ns, any order) without isolated outliers; None without times."""
    if len(times) == 0:
        return None
    # Python ints from here: the differences of damaged times near ±2**63 would overflow int64
    t = np.sort(np.asarray(times, np.int64)).tolist()
    if len(t) < MIN_MESSAGES:
        return Span(int(t[0]), int(t[-1]))
    lo_i, hi_i = int(TAIL * (len(t) - 1)), int(np.ceil((1 - TAIL) * (len(t) - 1)))
    gap = max(t[hi_i] - t[lo_i], MIN_GAP_NS)
    first, last = lo_i, hi_i
    while first > 0 and t[first] - t[first - 1] <= gap:
        first -= 1
    while last < len(t) - 1 and t[last + 1] - t[last] <= gap:
        last += 1
    return Span(int(t[first]), int(t[last]))


def clip_outliers(stats: dict[str, TopicStats], times: Mapping[str, np.ndarray]) -> list[str]:
    """Narrow each topic's first/last log time in `stats` (in place) to the recording's consistent span, and
    return a warning naming what lies outside it; `times` holds every message's log time per topic."""
    every = np.concatenate([np.asarray(v, np.int64) for v in times.values()]) if times else np.zeros(0, np.int64)
    span = consistent_span(every)
    if span is None:
        return []
    outside = {topic: v[(v < span.first_ns) | (v > span.last_ns)] for topic, v in times.items()}
    outside = {topic: v for topic, v in outside.items() if len(v)}
    if not outside:
        return []
    for topic, v in times.items():
        if topic in outside:
            inside = v[(v >= span.first_ns) & (v <= span.last_ns)]
            old = stats[topic]
            stats[topic] = TopicStats(old.msgtype, old.count, int(inside.min()) if len(inside) else None,
                                      int(inside.max()) if len(inside) else None)
    odd = np.concatenate(list(outside.values()))
    far = max(span.first_ns - int(odd.min()), int(odd.max()) - span.last_ns) / 1e9
    n, where = len(odd), ", ".join(f"{len(v)} on {topic}" for topic, v in sorted(outside.items()))
    return [f"log time outliers: {n} message{'s' if n > 1 else ''} ({where}) logged up to {far:.3g} s away from the "
            f"other {len(every) - n}; start, end and duration span the others "
            f"({(span.last_ns - span.first_ns) / 1e9:.3f} s)"]
