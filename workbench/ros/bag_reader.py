"""ROS1 bags and ROS2 bag folders (sqlite3 or MCAP storage), read and decoded with rosbags; a bag's metadata
and attachments come from the sidecar that RecordingWriter writes beside it."""

from __future__ import annotations

import base64
import json
import sqlite3
from collections.abc import Collection, Iterator
from contextlib import closing
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from ruamel.yaml import YAML

from ..errors import WorkbenchError
from .anyreader import Reader
from .bag_scan import ScanSource, bag_typestore, lost_warnings, recovery_warning, scan_bag, scan_stats
from .mcap_index import indexed_stats
from .recording import READ_ERRORS, Message, Raw, Recording, TopicStats, add_stats, one_line, ros2_name
from .timespan import clip_outliers
from .typestore import shared, typestore
from .writer import sidecar_path

BAG_MAGIC = b"#ROSBAG V2.0"
SQLITE_MAGIC = b"SQLite format 3\x00"

Extras = tuple[dict[str, dict[str, str]], dict[str, bytes], list[str]]  # metadata, attachments, warnings


def read_sidecar(path: Path) -> Extras:
    """Metadata and attachments that RecordingWriter keeps beside a bag, if the file is there."""
    if not (side := sidecar_path(path)).exists():
        return {}, {}, []
    try:
        data = _object(json.loads(side.read_text()), "the file")
        metadata = {str(name): {str(k): str(v) for k, v in _object(rec, f"metadata {name!r}").items()}
                    for name, rec in _object(data.get("metadata", {}), "metadata").items()}
        entries = data.get("attachments", [])
        if not isinstance(entries, list):
            raise ValueError("attachments is not a list")
        attachments = {str(a["name"]): base64.b64decode(_text(a["base64"])) for a in map(_attachment, entries)}
    # unreadable; not JSON, not base64 or not the shape written (ValueError); an entry without its key: a broken
    # sidecar loses metadata only, the bag itself still reads
    except (OSError, ValueError, KeyError) as exc:
        return {}, {}, [f"ignored unreadable {side.name}: {one_line(exc)}"]
    return metadata, attachments, []


def _object(value: Any, what: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ValueError(f"{what} is not a JSON object")
    return value


def _attachment(value: Any) -> dict[str, Any]:
    return _object(value, "an attachment")


def _text(value: Any) -> str:
    if not isinstance(value, str):
        raise ValueError("attachment data is not base64 text")
    return value


def open_rosbag2_folder(path: Path) -> Recording:
    info = YAML(typ="safe").load((path / "metadata.yaml").read_text())
    if not isinstance(info, dict) or not isinstance(info.get("rosbag2_bagfile_information"), dict):
        raise WorkbenchError("metadata.yaml is not a rosbag2 description", path)
    info = info["rosbag2_bagfile_information"]
    if (wrong := _mistyped(info)) is not None:
        raise WorkbenchError(f"metadata.yaml: {wrong}", path)
    custom = info.get("custom_data") or {}
    metadata = {"custom_data": {str(k): str(v) for k, v in custom.items()}} if custom else {}
    return open_rosbags(path, "ros2-bag", info.get("storage_identifier"), (metadata, {}, []), info)


_KINDS = {int: "an integer", str: "a string", list: "a list", dict: "a mapping"}


def _mistyped(info: dict[str, Any]) -> str | None:
    """The first metadata.yaml value of the wrong type among those that rosbags uses without checking (it would
    fail deep inside, or only when the bag is closed) and those read here; rosbags reports the rest itself."""
    def get(table: Any, key: str, default: Any) -> Any:
        return table.get(key, default) if isinstance(table, dict) else default

    checks: list[tuple[str, Any, type]] = [
        ("custom_data", info.get("custom_data") or {}, dict), ("files", info.get("files", []), list),
        ("duration.nanoseconds", get(info.get("duration"), "nanoseconds", 0), int),
        ("starting_time.nanoseconds_since_epoch", get(info.get("starting_time"), "nanoseconds_since_epoch", 0), int)]
    entries = info.get("topics_with_message_count")
    for i, entry in enumerate(entries if isinstance(entries, list) else []):
        where, topic = f"topics_with_message_count[{i}]", get(entry, "topic_metadata", {})
        checks += [(f"{where}.message_count", get(entry, "message_count", 0), int),
                   (f"{where}.topic_metadata.name", get(topic, "name", ""), str),
                   (f"{where}.topic_metadata.type", get(topic, "type", ""), str)]
    for name, value, kind in checks:
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            return f"{name} is not {_KINDS[kind]}"
    return None


def open_rosbags(path: Path, fmt: str, storage: str | None, extras: Extras, info: dict | None = None) -> Recording:
    default = typestore(2)
    reader = Reader([path], default_typestore=default)
    try:
        reader.open()
    except READ_ERRORS as exc:
        if fmt != "bag":
            raise
        return _recovered(path, extras, exc)  # rosbags reads a ROS1 bag only through its index
    try:
        # AnyReader falls back to the default typestore only when *no* connection carries a definition,
        # so types missing from a partly described bag (spot_msgs, say) are added here
        if {ros2_name(c.msgtype) for c in reader.connections} - (known := set(reader.typestore.fielddefs)):
            reader.typestore.register({k: v for k, v in default.fielddefs.items() if k not in known})
        reader.typestore = shared(reader.typestore)  # deserializers generated once per process
        stats: dict[str, TopicStats] = {}
        for conn in [*reader.connections, *(c for c, _ in reader.skipped)]:
            add_stats(stats, conn.topic, TopicStats(conn.msgtype, conn.msgcount, None, None))
        times = _indexed_times(reader, path, info)
        if times is None:  # no index to ask: read every timestamp, decoding nothing
            times = [(conn.topic, t, t) for conn, t, _ in reader.messages()]
        for topic, first, last in times:
            add_stats(stats, topic, TopicStats("", 0, first, last))
        metadata, attachments, warnings = extras
        return Recording(path, fmt, "ros1" if fmt == "bag" else "ros2", storage, stats, metadata, attachments,
                         list(warnings), _RosbagsSource(reader, path), {c.topic: why for c, why in reader.skipped})
    except BaseException:
        reader.close()
        raise


def _recovered(path: Path, extras: Extras, why: BaseException) -> Recording:
    """A ROS1 bag whose index rosbags could not read, from a scan of its records; `why` is raised where the scan
    recovers no message either."""
    try:
        scan = scan_bag(path)
    except (ValueError, OSError):
        raise why from None
    if not any(e.conn in scan.connections for e in scan.entries):
        if scan.truncated:
            raise WorkbenchError("truncated before the end of its first chunk: no message to recover", path)
        raise why
    stats = scan_stats(scan)
    by_topic: dict[str, list[int]] = {}
    for e in scan.entries:
        if (conn := scan.connections.get(e.conn)) is not None:
            by_topic.setdefault(conn.topic, []).append(e.time)
    metadata, attachments, side_warnings = extras
    warnings = [*side_warnings, recovery_warning(scan, path.stat().st_size, why)]
    warnings += clip_outliers(stats, {topic: np.array(t, np.int64) for topic, t in by_topic.items()})
    origin = min((s.first_ns for s in stats.values() if s.first_ns is not None), default=None)
    warnings += lost_warnings(scan, origin)
    store = bag_typestore(list(scan.connections.values()), typestore(2))
    return Recording(path, "bag", "ros1", None, stats, metadata, attachments, warnings, ScanSource(path, scan, store))


Times = list[tuple[str, int | None, int | None]]  # (topic, first, last) log times


def _indexed_times(reader: Reader, path: Path, info: dict | None) -> Times | None:
    """(topic, first, last) log times from the storage's own indexes; None where it has none to ask."""
    if not reader.is2:  # rosbag1 readers load the per-connection index at open
        owners: list[Any] = [c.owner for c in reader.connections]  # typed `object` by rosbags
        if not all(hasattr(owner, "indexes") for owner in owners):
            return None
        return [(c.topic, min(e.time for e in es), max(e.time for e in es))
                for c, owner in zip(reader.connections, owners) if (es := owner.indexes.get(c.id))]
    files = [path / Path(p).name for p in info.get("relative_file_paths", [])] if info else [path]
    if not files or (info and (info.get("compression_mode") or "").lower() not in ("", "none")):
        return None
    times: Times = []
    for p in files:
        if p.suffix == ".db3":
            with closing(sqlite3.connect(f"{p.resolve().as_uri()}?mode=ro", uri=True)) as db:
                times += db.execute("SELECT topics.name, MIN(timestamp), MAX(timestamp) FROM messages "
                                    "JOIN topics ON messages.topic_id = topics.id GROUP BY topics.name").fetchall()
        elif p.suffix == ".mcap":
            with open(p, "rb") as f:
                if (stats := indexed_stats(f, make_reader(f).get_summary())) is None:
                    return None
            times += [(topic, s.first_ns, s.last_ns) for topic, s in stats.items() if s.count]
        else:
            return None
    return times


class _RosbagsSource:
    def __init__(self, reader: Reader, path: Path):
        self.reader, self.path = reader, path

    def messages(self, wanted: set[str] | None, raw: Collection[str] = ()) -> Iterator[Message]:
        conns = [c for c in self.reader.connections if wanted is None or c.topic in wanted]
        if not conns:  # AnyReader reads an empty connection filter as "all connections"
            return
        wire = "cdr" if self.reader.is2 else "ros1"
        for conn, t, data in self.reader.messages(connections=conns):
            if not isinstance(data, (bytes, bytearray, memoryview)):  # a damaged .db3 row: sqlite keeps any type
                raise ValueError(f"a message on {conn.topic} at {t} ns is stored as {type(data).__name__}, not bytes")
            msgtype = ros2_name(conn.msgtype)  # a ROS2 folder's metadata may say sensor_msgs/Imu
            yield Message(conn.topic, msgtype, t,
                          Raw(data, wire, partial(self.reader.deserialize, data, msgtype), self.path)
                          if conn.topic in raw else self.reader.deserialize(data, msgtype))

    def close(self) -> None:
        if self.reader.stack is not None:
            self.reader.close()
