"""Reading a written .rrd back (tests, bench): per entity its archetypes, timelines and logged row counts."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class EntitySummary:
    archetypes: set[str] = field(default_factory=set)  # e.g. "EncodedImage", "Points3D"
    timelines: set[str] = field(default_factory=set)
    rows: int = 0  # temporal rows (one per log call at a time)
    static: bool = False
    sequence: dict[str, list[int]] = field(default_factory=dict)  # values of each sequence timeline, sorted
    times: dict[str, list[int]] = field(default_factory=dict)  # of each timestamp or duration timeline, in ns, sorted


@dataclass
class RrdSummary:
    application_id: str
    entities: dict[str, EntitySummary]
    blueprints: int  # blueprint stores in the file (the layout a viewer opens with)


def read_summary(path: str | Path) -> RrdSummary:
    import pyarrow as pa
    from rerun.chunk import RrdReader

    reader = RrdReader(path)
    recs = reader.recordings()
    if not recs:
        raise ValueError(f"{path}: no recording in the file")
    entities: dict[str, EntitySummary] = {}
    for chunk in reader.stream(store=recs[0]):
        if chunk.entity_path.startswith("/__"):  # rerun's own properties
            continue
        e = entities.setdefault(chunk.entity_path, EntitySummary())
        batch = chunk.to_record_batch()
        for f in batch.schema:
            arch = (f.metadata or {}).get(b"rerun:archetype")
            if arch:
                e.archetypes.add(arch.decode().rsplit(".", 1)[-1])
        if chunk.is_static:
            e.static = True
            continue
        e.timelines.update(chunk.timeline_names)
        e.rows += chunk.num_rows
        for name in chunk.timeline_names:
            col = batch.column(name)
            if pa.types.is_integer(col.type):
                e.sequence[name] = sorted(e.sequence.get(name, []) + col.to_pylist())
            elif pa.types.is_timestamp(col.type) or pa.types.is_duration(col.type):
                ns = col.cast(pa.int64()).to_pylist() if col.type.unit == "ns" else \
                    col.cast(pa.timestamp("ns") if pa.types.is_timestamp(col.type) else pa.duration("ns")
                             ).cast(pa.int64()).to_pylist()
                e.times[name] = sorted(e.times.get(name, []) + ns)
    return RrdSummary(recs[0].application_id, entities, len(reader.blueprints()))
