"""What a loaded dataset holds, for `workbench info DATASET`: a dict for JSON and readable text."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from .checksums import CACHED
from .info import SourceInfo
from .reader import Dataset
from .stats import NULL_KEY, counts_to_json, per_terrain_counts


def describe(ds: Dataset) -> dict[str, Any]:
    """A JSON-ready summary of a loaded dataset, for `workbench info DATASET --json`."""
    info = ds.info
    return {
        "path": str(ds.path),
        "paths": [str(p) for p in ds.paths],
        "format_version": info.version,
        "tool": dict(info.tool),
        "n_samples": len(ds),
        "n_views": info.n_views,
        "n_features": len(info.features.names),
        "feature_groups": dict(info.features.groups),
        "patch": info.patch.to_dict(),
        "valid_views": [int(n) for n in ds.views.sum(axis=0)],  # samples with a usable patch, per view
        # Counted from the labels rather than copied from info.json, so it describes what was loaded.
        "per_terrain": counts_to_json(per_terrain_counts(ds.labels)),
        "duration_s": _total_duration(info.sources),
        # file -> "sha256" (size and hash matched info.json on load) or "size" (size only); {}: none recorded
        "checked": dict(ds.checked),
        # version 2: each shard's folder (relative to the dataset), samples and recordings; None: version 1
        "shards": None if info.shards is None else [
            {"path": s.path, "n_samples": s.n_samples, "n_sources": s.n_sources} for s in info.shards],
        "sources": [{"path": s.path, "sha256": s.sha256, "format": s.format, "duration_s": s.duration_s,
                     "n_samples": s.n_samples, "dropped": dict(s.dropped), "warnings": list(s.warnings)}
                    for s in info.sources],
    }


def format_describe(d: dict[str, Any]) -> str:
    """`describe`'s summary as readable text."""
    groups = d["feature_groups"]
    used = ", ".join(g for g, on in groups.items() if on) or "none"
    missing = ", ".join(g for g, on in groups.items() if not on)
    patch = d["patch"]
    terr = ", ".join(f"{'unlabeled' if t == NULL_KEY else t} {n}" for t, n in d["per_terrain"].items()) or "none"
    duration = "unknown length" if d["duration_s"] is None else f"{d['duration_s']:.1f} s"
    lines = [
        f"dataset   {', '.join(d['paths'])}",
        f"format    workbench-dataset v{d['format_version']}, written by workbench {d['tool'].get('version', '?')}",
        f"samples   {d['n_samples']} from {len(d['sources'])} recording(s), {duration}",
        f"views     {d['n_views']} (valid: {', '.join(str(n) for n in d['valid_views'])})",
        f"patches   {patch['size_px']} px at {patch['px_per_m']:g} px/m ({patch['footprint_m']:.3f} m)",
        f"features  {d['n_features']} ({used}{'; no ' + missing if missing else ''})",
        f"terrain   {terr}",
        f"checksums {_checked(d['checked'])}",
        f"shards    {_shards(d['shards'])}",
    ]
    if d["sources"]:
        lines.append("sources")
    for i, s in enumerate(d["sources"]):
        dropped = ", ".join(f"{r} {n}" for r, n in sorted(s["dropped"].items()))
        lines.append(f"  {i:>3}  {s['path']}  {s['n_samples']} samples  sha256 {s['sha256'][:12]}"
                     + (f"  dropped: {dropped}" if dropped else ""))
        lines += [f"       warning: {w}" for w in s["warnings"]]
    return "\n".join(lines)


def _shards(shards: list[dict[str, Any]] | None) -> str:
    if shards is None:
        return "none (a version-1 dataset: its files are in its own folder)"
    if not shards:
        return "0"
    sizes = [s["n_samples"] for s in shards]
    span = shards[0]["path"] if len(shards) == 1 else f"{shards[0]['path']} .. {shards[-1]['path']}"
    return (f"{len(shards)} ({span}; {min(sizes)}-{max(sizes)} samples each, "
            f"{sum(s['n_sources'] for s in shards)} recordings)")


def _checked(checked: dict[str, str]) -> str:
    if not checked:
        return "none recorded (an older dataset): files checked against info.json's shapes only"
    hashed = list(dict.fromkeys(Path(f).name for f, how in checked.items() if how != "size"))
    sized = list(dict.fromkeys(Path(f).name for f, how in checked.items() if how == "size"))
    cached = sum(how == CACHED for how in checked.values())
    # A hash taken from the cache is what an earlier load computed for the file in its current, unchanged state.
    earlier = (f"; {cached} of {sum(how != 'size' for how in checked.values())} hashes as verified by an earlier "
               "load of the unchanged files (--verify hashes again)") if cached else ""
    if not sized:
        return f"sha256 and size of every file match info.json{earlier}"
    return (f"sha256 of {', '.join(hashed)} and size of {', '.join(sized)} match info.json "
            f"(--verify hashes {', '.join(sized)} too){earlier}")


def _total_duration(sources: list[SourceInfo]) -> float | None:
    durations = [s.duration_s for s in sources]
    if not durations or any(d is None for d in durations):
        return None
    return math.fsum(d for d in durations if d is not None)
