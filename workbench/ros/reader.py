"""Read MCAP (ROS2 or ROS1 profile), ROS1 bags and ROS2 bag folders through one interface,
decoding with each format's own library: mcap + mcap_ros2/mcap_ros1 for MCAP, rosbags for bags."""

from __future__ import annotations

import base64
import json
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator

from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Header, MessageIndex, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.highlevel import AnyReader
from ruamel.yaml import YAML

from ..errors import WorkbenchError
from .typestore import typestore
from .writer import sidecar_path

MCAP_MAGIC = b"\x89MCAP0\r\n"
BAG_MAGIC = b"#ROSBAG V2.0"
SQLITE_MAGIC = b"SQLite format 3\x00"


@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str  # ROS2 spelling, sensor_msgs/msg/Imu, whatever the format
    count: int
    first_ns: int | None
    last_ns: int | None


@dataclass(frozen=True)
class Message:
    topic: str
    msgtype: str
    log_time_ns: int
    msg: Any


def ros2_name(typename: str) -> str:
    """sensor_msgs/Imu -> sensor_msgs/msg/Imu; names already in ROS2 spelling pass through."""
    parts = typename.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 else typename


def stamp_ns(t: Any) -> int:
    """Integer nanoseconds of a builtin Time (sec/nanosec), a genpy Time (secs/nsecs) or a Header."""
    t = getattr(t, "stamp", t)
    for sec, nsec in (("sec", "nanosec"), ("secs", "nsecs")):
        if hasattr(t, sec) and hasattr(t, nsec):
            return int(getattr(t, sec)) * 1_000_000_000 + int(getattr(t, nsec))
    raise TypeError(f"not a ROS time or header: {t!r}")


def field(msg: Any, name: str) -> Any:
    """Field `name` of a decoded message matched case-insensitively (ROS1 CameraInfo.K, ROS2 .k); dots nest."""
    for part in name.split("."):
        msg = _field(msg, part)
    return msg


def _field(msg: Any, name: str) -> Any:
    try:
        return getattr(msg, name)
    except AttributeError:
        pass
    # genpy messages use __slots__, rosbags dataclasses, mcap_ros2 SimpleNamespace
    names = [*getattr(type(msg), "__slots__", ()), *getattr(msg, "__dataclass_fields__", {}),
             *getattr(msg, "__dict__", {})]
    for candidate in names:
        if candidate.lower() == name.lower():
            return getattr(msg, candidate)
    raise AttributeError(f"{type(msg).__name__} has no field {name!r}; it has {', '.join(names)}")


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 240 else text[:237] + "..."


class Recording:
    """An opened recording: summary attributes filled at open, messages decoded on demand."""

    def __init__(self, path: Path, format: str, profile: str, storage: str | None, stats: dict[str, list],
                 metadata: dict[str, dict[str, str]], attachments: dict[str, bytes], warnings: list[str], source: Any):
        self.path, self.format, self.profile, self.storage = path, format, profile, storage
        self.topics = [TopicInfo(name, *stats[name]) for name in sorted(stats)]
        self.metadata, self.attachments, self.warnings, self._source = metadata, attachments, warnings, source
        self.start_ns = min((t.first_ns for t in self.topics if t.first_ns is not None), default=None)
        self.end_ns = max((t.last_ns for t in self.topics if t.last_ns is not None), default=None)
        if not any(t.count for t in self.topics):
            self.warnings.append("no messages in this recording")

    def messages(self, topics: Iterable[str] | None = None) -> Iterator[Message]:
        """Decoded messages in log-time order, of `topics` only if given (unknown names match nothing)."""
        wanted = None if topics is None else ({topics} if isinstance(topics, str) else set(topics))
        try:
            yield from self._source.messages(wanted)
        except WorkbenchError:
            raise
        except Exception as exc:
            raise WorkbenchError(f"cannot read messages: {_one_line(exc)}", self.path) from exc

    def close(self) -> None:
        self._source.close()

    def __enter__(self) -> "Recording":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Recording({str(self.path)!r}, {self.format}, {self.profile}, {len(self.topics)} topics)"


def open_recording(path: str | Path) -> Recording:
    """Open an MCAP file, a ROS1 .bag or a ROS2 bag folder; raises WorkbenchError for anything else."""
    path = Path(path)
    try:
        return _open(path)
    except WorkbenchError:
        raise
    except Exception as exc:  # a library's complaint about the user's file, worded as one line
        raise WorkbenchError(f"cannot read recording: {_one_line(exc)}", path) from exc


def _open(path: Path) -> Recording:
    if path.name == "metadata.yaml" and path.is_file():
        path = path.parent
    if not path.exists():
        raise WorkbenchError("no such file or directory", path)
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise WorkbenchError("a directory without metadata.yaml, so not a ROS2 bag folder", path)
        return _open_rosbag2_folder(path)
    if path.stat().st_size == 0:
        raise WorkbenchError("empty file, not a recording", path)
    with open(path, "rb") as f:
        head = f.read(16)
    if head.startswith(MCAP_MAGIC):
        return _open_mcap(path)
    if head.startswith(BAG_MAGIC):
        if path.suffix != ".bag":  # AnyReader picks the ROS1 reader by suffix alone
            raise WorkbenchError("a ROS1 bag, but it is only read with a .bag suffix; rename it", path)
        return _open_rosbags(path, "bag", None, _read_sidecar(path))
    if head.startswith(SQLITE_MAGIC) and path.suffix == ".db3":
        return _open_rosbags(path, "ros2-bag", "sqlite3", ({}, {}, []))
    raise WorkbenchError("not an MCAP file or ROS bag", path)


def _merge(stats: dict[str, list], topic: str, msgtype: str, count: int, first: int | None, last: int | None) -> None:
    """Fold one channel's [msgtype, count, first, last] into its topic (MCAP allows several channels per topic)."""
    entry = stats.setdefault(topic, [msgtype, 0, None, None])
    entry[1] += count
    entry[2] = min((t for t in (entry[2], first) if t is not None), default=None)
    entry[3] = max((t for t in (entry[3], last) if t is not None), default=None)


def _edge(f: Any, chunks: list, cid: int, last: bool) -> int | None:
    """A channel's first (or last) log time from message indexes; chunks may overlap in time, so reading
    goes on while the next chunk could still hold an earlier (later) message."""
    best = None
    for c in sorted(chunks, key=lambda c: -c.message_end_time if last else c.message_start_time):
        if best is not None and (c.message_end_time <= best if last else c.message_start_time >= best):
            break
        f.seek(c.message_index_offsets[cid])
        index = next(StreamReader(f, skip_magic=True).records)
        if not isinstance(index, MessageIndex):
            raise ValueError(f"no message index at byte {c.message_index_offsets[cid]}")
        times = [t for t, _ in index.records] + ([best] if best is not None else [])
        best = (max if last else min)(times, default=None)
    return best


def _indexed_stats(f: Any, summary: Any) -> dict[str, list] | None:
    """Per-topic [msgtype, count, first, last] from the summary and a few message indexes; None when the
    summary cannot tell (no statistics, unchunked or unindexed messages), so the file must be scanned."""
    if summary is None or summary.statistics is None:
        return None
    stats: dict[str, list] = {}
    for cid, channel in summary.channels.items():
        count = summary.statistics.channel_message_counts.get(cid, 0)
        chunks = [c for c in summary.chunk_indexes if cid in c.message_index_offsets]
        if count and not chunks:
            return None
        schema = summary.schemas.get(channel.schema_id)
        _merge(stats, channel.topic, ros2_name(schema.name) if schema else "", count,
               _edge(f, chunks, cid, last=False), _edge(f, chunks, cid, last=True))
    return stats


class _Stream:
    """MCAP records in file order with chunks opened, stopping quietly at the first damaged or missing byte."""

    def __init__(self, path: Path):
        self.path, self.good_bytes, self.complete = path, len(MCAP_MAGIC), False
        self.schemas, self.channels = {}, {}  # id -> Schema / Channel, as met in the file

    def __iter__(self) -> Iterator[Any]:
        with open(self.path, "rb") as f:
            records = StreamReader(f, emit_chunks=True).records
            while True:
                try:
                    record = next(records)
                    # a chunk cut short fails to decompress or its CRC, so it yields nothing rather than garbage
                    batch = breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]
                except StopIteration:
                    self.complete = True
                    return
                except Exception:  # cut short (or damaged): everything before this record stands
                    return
                self.good_bytes = f.tell()
                for record in batch:
                    if isinstance(record, Schema):
                        self.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        self.channels[record.id] = record
                    yield record


def _open_mcap(path: Path) -> Recording:
    size, summary, header, stats = path.stat().st_size, None, None, None
    with open(path, "rb") as f:
        reader = make_reader(f)
        try:
            # a file cut short has no footer magic at its end; reading a summary there would read garbage
            f.seek(-len(MCAP_MAGIC), 2)
            if size >= 2 * len(MCAP_MAGIC) and f.read() == MCAP_MAGIC:
                header, summary = reader.get_header(), reader.get_summary()
                stats = _indexed_stats(f, summary)
        except Exception:
            stats = None
        if stats is not None:
            encodings = {c.message_encoding for c in summary.channels.values()}
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
            attachments = {a.name: bytes(a.data) for a in reader.iter_attachments()}
            source, warnings = _McapSource(path, streamed=False, in_order=True), []
    if stats is None:  # no usable summary: one pass over the whole file
        stream, stats, metadata, attachments, in_order, last, n = _Stream(path), {}, {}, {}, True, -1, 0
        for record in stream:
            if isinstance(record, Header):
                header = record
            elif isinstance(record, Channel):
                schema = stream.schemas.get(record.schema_id)
                _merge(stats, record.topic, ros2_name(schema.name) if schema else "", 0, None, None)
            elif isinstance(record, McapMessage) and record.channel_id in stream.channels:
                _merge(stats, stream.channels[record.channel_id].topic, "", 1, record.log_time, record.log_time)
                in_order, last, n = in_order and record.log_time >= last, record.log_time, n + 1
            elif isinstance(record, Metadata):
                metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Attachment):
                attachments[record.name] = bytes(record.data)
        encodings = {c.message_encoding for c in stream.channels.values()}
        source, warnings = _McapSource(path, streamed=True, in_order=in_order), []
        if not stream.complete:
            warnings.append(f"truncated: recovered {n} messages from the first {stream.good_bytes} of {size} "
                            "bytes; the rest is lost")
    profile = header.profile if header is not None else ""
    if profile not in ("ros1", "ros2"):
        if encodings - {"cdr", "ros1"}:
            raise WorkbenchError(f"not a ROS recording (message encodings: {', '.join(sorted(encodings))})", path)
        profile = "ros1" if "ros1" in encodings else "ros2"
    return Recording(path, "mcap", profile, None, stats, metadata, attachments, warnings, source)


class _McapSource:
    def __init__(self, path: Path, streamed: bool, in_order: bool):
        self.path, self.streamed, self.in_order = path, streamed, in_order
        # kept for the recording's lifetime: both factories cache generated types per schema
        self.factories = (Ros2DecoderFactory(), Ros1DecoderFactory())
        self.decoders: dict[int, Callable[[bytes], Any]] = {}

    def messages(self, wanted: set[str] | None) -> Iterator[Message]:
        if not self.streamed:
            with open(self.path, "rb") as f:
                reader = make_reader(f, decoder_factories=self.factories)
                for schema, channel, m, decoded in reader.iter_decoded_messages(topics=wanted, log_time_order=True):
                    yield Message(channel.topic, ros2_name(schema.name) if schema else "", m.log_time, decoded)
            return
        stream = _Stream(self.path)
        items = ((stream.schemas.get(ch.schema_id), ch, r) for r in stream if isinstance(r, McapMessage)
                 and (ch := stream.channels.get(r.channel_id)) and (wanted is None or ch.topic in wanted))
        if not self.in_order:  # file order is log-time order in most recordings; only otherwise hold and sort
            items = iter(sorted(items, key=lambda item: item[2].log_time))
        for schema, channel, m in items:
            yield Message(channel.topic, ros2_name(schema.name) if schema else "", m.log_time,
                          self._decoder(schema, channel)(m.data))

    def _decoder(self, schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
        if (decoder := self.decoders.get(channel.id)) is None:
            for factory in self.factories:
                if (decoder := factory.decoder_for(channel.message_encoding, schema)) is not None:
                    break
            else:
                raise WorkbenchError(f"no decoder for {channel.message_encoding} on {channel.topic}", self.path)
            self.decoders[channel.id] = decoder
        return decoder

    def close(self) -> None:
        pass  # each messages() call opens and closes its own file


def _read_sidecar(path: Path) -> tuple[dict, dict, list[str]]:
    """Metadata and attachments that RecordingWriter keeps beside a bag, if the file is there."""
    if not (side := sidecar_path(path)).exists():
        return {}, {}, []
    try:
        data = json.loads(side.read_text())
        metadata = {name: {k: str(v) for k, v in rec.items()} for name, rec in data.get("metadata", {}).items()}
        attachments = {a["name"]: base64.b64decode(a["base64"]) for a in data.get("attachments", [])}
    except Exception as exc:  # a broken sidecar loses metadata only; the bag itself is still readable
        return {}, {}, [f"ignored unreadable {side.name}: {_one_line(exc)}"]
    return metadata, attachments, []


def _open_rosbag2_folder(path: Path) -> Recording:
    info = YAML(typ="safe").load((path / "metadata.yaml").read_text())
    if not isinstance(info, dict) or "rosbag2_bagfile_information" not in info:
        raise WorkbenchError("metadata.yaml is not a rosbag2 description", path)
    info = info["rosbag2_bagfile_information"]
    custom = info.get("custom_data") or {}
    metadata = {"custom_data": {str(k): str(v) for k, v in custom.items()}} if custom else {}
    return _open_rosbags(path, "ros2-bag", info.get("storage_identifier"), (metadata, {}, []), info)


def _open_rosbags(path: Path, fmt: str, storage: str | None, extras: tuple, info: dict | None = None) -> Recording:
    default = typestore(2)
    reader = AnyReader([path], default_typestore=default)
    reader.open()
    try:
        # AnyReader falls back to the default typestore only when *no* connection carries a definition,
        # so types missing from a partly described bag (spot_msgs, say) are added here
        if {c.msgtype for c in reader.connections} - (known := set(reader.typestore.fielddefs)):
            reader.typestore.register({k: v for k, v in default.fielddefs.items() if k not in known})
        stats: dict[str, list] = {}
        for conn in reader.connections:
            _merge(stats, conn.topic, conn.msgtype, conn.msgcount, None, None)
        times = _indexed_times(reader, path, info)
        if times is None:  # no index to ask: read every timestamp, decoding nothing
            times = [(conn.topic, t, t) for conn, t, _ in reader.messages()]
        for topic, first, last in times:
            _merge(stats, topic, "", 0, first, last)
    except BaseException:
        reader.close()
        raise
    metadata, attachments, warnings = extras
    return Recording(path, fmt, "ros1" if fmt == "bag" else "ros2", storage, stats, metadata, attachments,
                     list(warnings), _RosbagsSource(reader))


def _indexed_times(reader: AnyReader, path: Path, info: dict | None) -> list[tuple[str, int, int]] | None:
    """(topic, first, last) log times from the storage's own indexes; None where it has none to ask."""
    if not reader.is2:  # rosbag1 readers load the per-connection index at open
        if not all(hasattr(c.owner, "indexes") for c in reader.connections):
            return None
        return [(c.topic, min(e.time for e in es), max(e.time for e in es))
                for c in reader.connections if (es := c.owner.indexes.get(c.id))]
    files = [path / Path(p).name for p in info.get("relative_file_paths", [])] if info else [path]
    if not files or (info and (info.get("compression_mode") or "").lower() not in ("", "none")):
        return None
    times = []
    for p in files:
        if p.suffix == ".db3":
            with sqlite3.connect(f"{p.resolve().as_uri()}?mode=ro", uri=True) as db:
                times += db.execute("SELECT topics.name, MIN(timestamp), MAX(timestamp) FROM messages "
                                    "JOIN topics ON messages.topic_id = topics.id GROUP BY topics.name").fetchall()
        elif p.suffix == ".mcap":
            with open(p, "rb") as f:
                if (stats := _indexed_stats(f, make_reader(f).get_summary())) is None:
                    return None
            times += [(topic, first, last) for topic, (_, count, first, last) in stats.items() if count]
        else:
            return None
    return times


class _RosbagsSource:
    def __init__(self, reader: AnyReader):
        self.reader = reader

    def messages(self, wanted: set[str] | None) -> Iterator[Message]:
        conns = [c for c in self.reader.connections if wanted is None or c.topic in wanted]
        if not conns:  # AnyReader reads an empty connection filter as "all connections"
            return
        for conn, t, raw in self.reader.messages(connections=conns):
            yield Message(conn.topic, conn.msgtype, t, self.reader.deserialize(raw, conn.msgtype))

    def close(self) -> None:
        if self.reader.stack is not None:
            self.reader.close()
