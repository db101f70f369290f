"""Summarise a recording without decoding its messages: a dict for JSON and a table like `mcap info`."""

from __future__ import annotations

from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from .reader import TopicInfo, open_recording

CELL = 100  # longest metadata value shown in the table; the dict keeps it whole


def iso_utc(ns: int | None) -> str | None:
    """2023-11-14T22:13:20.123456789Z: nanoseconds kept, since log stamps often differ by less than 1 µs."""
    if ns is None:
        return None
    sec, nsec = divmod(ns, 1_000_000_000)
    return datetime.fromtimestamp(sec, tz=UTC).strftime("%Y-%m-%dT%H:%M:%S") + f".{nsec:09d}Z"


def _size(path: Path) -> int:
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size


def rate_hz(t: TopicInfo, duration_s: float | None) -> float | None:
    """Mean rate over the recording's span, (count - 1) / duration: exact for a topic published all through it, and
    a topic published only in part of it (10 /rosout lines in 21.7 s) is not shown at the rate of its burst. None
    for fewer than two messages or a recording of no span."""
    if t.count < 2 or not duration_s:
        return None
    return (t.count - 1) / duration_s


def span_s(t: TopicInfo) -> float | None:
    """The topic's own span, first to last message; None without messages."""
    return (t.last_ns - t.first_ns) / 1e9 if t.first_ns is not None and t.last_ns is not None else None


def _topic_dict(t: TopicInfo, duration_s: float | None) -> dict[str, Any]:
    return {"name": t.name, "msgtype": t.msgtype, "count": t.count, "rate_hz": rate_hz(t, duration_s),
            "span_s": span_s(t), "first_ns": t.first_ns, "last_ns": t.last_ns, "skipped": t.skipped}


def inspect_recording(path: str | Path, verify: bool = False) -> dict[str, Any]:
    """What is in a recording, as `workbench inspect` prints it (`format_inspect`) or `--json` writes it.

    An indexed MCAP is read from its summary and message indexes alone, like `mcap info`.

    Args:
        path: the recording (any format `open_recording` reads).
        verify: also decompress every chunk and check its CRC (an MCAP), or read every message (a bag), so that
            damage there is found.

    Returns:
        Format, time span, topics with counts and mean rates, metadata, attachments and warnings.

    Raises:
        WorkbenchError: where the file is no recording or cannot be read.
    """
    with open_recording(path, verify=verify) as rec:
        if verify and rec.format != "mcap":
            for _ in rec.messages():  # damage adds a warning or raises a one-line error
                pass
        start, end = rec.start_ns, rec.end_ns
        duration = (end - start) / 1e9 if start is not None and end is not None else None
        return {
            "path": str(rec.path), "format": rec.format, "profile": rec.profile, "storage": rec.storage,
            "size_bytes": _size(rec.path), "duration_s": duration,
            "start_ns": start, "end_ns": end, "start_iso": iso_utc(start), "end_iso": iso_utc(end),
            "n_messages": sum(t.count for t in rec.topics), "topics": [_topic_dict(t, duration) for t in rec.topics],
            "metadata": {name: dict(values) for name, values in rec.metadata.items()},
            "attachments": [{"name": name, "size": len(data)} for name, data in rec.attachments.items()],
            "warnings": list(rec.warnings),
        }


def _human_bytes(n: int) -> str:
    if n < 1024:
        return f"{n} B"
    size = n / 1024
    for unit in ("KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.1f} {unit}"
        size /= 1024
    raise AssertionError("unreachable")


def _clip(text: str, width: int = CELL) -> str:
    text = " ".join(str(text).split())  # a multi-line value would break the table
    return text if len(text) <= width else text[: width - 3] + "..."


def _table(rows: list[list[str]], right: set[int]) -> list[str]:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]

    def cell(i: int, text: str) -> str:
        return text.rjust(widths[i]) if i in right else text.ljust(widths[i])

    return ["  " + "  ".join(cell(i, text) for i, text in enumerate(row)).rstrip() for row in rows]


def format_inspect(info: dict[str, Any]) -> str:
    """The readable form of `inspect_recording`'s dict."""
    kind = info["format"] + (f" ({info['storage']})" if info.get("storage") else "")
    lines = [
        f"path:        {info['path']}",
        f"format:      {kind}, profile {info['profile']}",
        f"size:        {_human_bytes(info['size_bytes'])}",
        f"messages:    {info['n_messages']}",
    ]
    if info["start_ns"] is not None:
        lines += [
            f"duration:    {info['duration_s']:.3f} s",
            f"start:       {info['start_iso']} ({info['start_ns']})",
            f"end:         {info['end_iso']} ({info['end_ns']})",
        ]
    lines.append(f"topics:      {len(info['topics'])}")
    if info["topics"]:
        rows = [["topic", "type", "count", "rate", "span"]]
        for t in info["topics"]:
            rate = f"{t['rate_hz']:.2f} Hz" if t["rate_hz"] is not None else "-"
            span = f"{t['span_s']:.3f} s" if t["span_s"] is not None else "-"
            rows.append([t["name"], t["msgtype"], str(t["count"]), rate, span]
                        + ([f"skipped: {t['skipped']}"] if t.get("skipped") else []))
        width = max(map(len, rows))
        lines += _table([row + [""] * (width - len(row)) for row in rows], right={2, 3, 4})
    lines.append(f"metadata:    {len(info['metadata'])}")
    for name, values in info["metadata"].items():
        lines.append(f"  {name}:")
        lines += [f"    {key}: {_clip(value)}" for key, value in values.items()]
    lines.append(f"attachments: {len(info['attachments'])}")
    if info["attachments"]:
        lines += _table([[a["name"], _human_bytes(a["size"])] for a in info["attachments"]], right={1})
    for warning in info["warnings"]:
        lines.append(f"warning:     {warning}")
    return "\n".join(lines)


def format_summary(infos: list[dict[str, Any]]) -> str:
    """One line per recording, for `workbench inspect` over several files; one that could not be read (an entry
    with an `error`) is its path and the error, in its place."""
    rows = [["recording", "format", "duration", "messages", "scenario"]]
    for info in infos:
        if "error" in info:
            rows.append([info["path"], "", "", "", ""])
            continue
        sim = info["metadata"].get("workbench.simulation", {})
        scene = f"{sim['scenario']} ({sim.get('lighting', '?')})" if "scenario" in sim else "-"
        dur = f"{info['duration_s']:.1f} s" if info["duration_s"] is not None else "-"
        rows.append([info["path"], f"{info['format']}/{info['profile']}", dur, str(info["n_messages"]), scene])
    width = max(len(row[0]) for row in rows)
    lines = _table(rows, right={2, 3})
    for i, info in enumerate(infos, 1):
        if "error" in info:
            lines[i] = f"  {info['path'].ljust(width)}  error: {info['error']}"
    return "\n".join(lines)
