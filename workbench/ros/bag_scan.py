"""ROS1 bags (format 2.0) read record by record, for a bag whose index rosbags cannot read: one cut short while
it was recorded or copied (the index, written last, is missing), never indexed, or damaged there. Every complete
chunk is recovered; one that does not decompress or parse is skipped with a warning that says what it held (from
the index records after it). Messages are deserialized with the typestore built from the bag's own message
definitions, as rosbags' AnyReader builds it.

A record is a header (uint32 length, then fields `len name=value`) and data (uint32 length, bytes); the field
`op` says what it is. Chunks hold connection and message records, compressed as their `compression` field says."""

from __future__ import annotations

import bz2
import struct
from collections.abc import Collection, Iterator
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import IO

import lz4.frame  # type: ignore[import-untyped]
from rosbags.rosbag1.reader import normalize
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.msg import normalize_msgtype
from rosbags.typesys.store import Typestore

from .recording import READ_ERRORS, Message, Raw, TopicStats, add_stats, one_line

MAGIC = b"#ROSBAG V2.0\n"
OP_MESSAGE, OP_BAG_HEADER, OP_INDEX, OP_CHUNK, OP_CHUNK_INFO, OP_CONNECTION = 2, 3, 4, 5, 6, 7
DECOMPRESS = {"none": bytes, "bz2": bz2.decompress, "lz4": lz4.frame.decompress}
# What a chunk's data can raise when it is damaged: bz2 and lz4 raise OSError, ValueError or RuntimeError, the
# record parsing struct.error, ValueError or KeyError (a missing field), IndexError (an empty `op`).
_CHUNK_ERRORS: tuple[type[BaseException], ...] = (*READ_ERRORS, IndexError)


class _Short(Exception):
    """The file ends inside a record."""


@dataclass(frozen=True)
class BagConnection:
    id: int
    topic: str
    msgtype: str  # ROS2 spelling, as rosbags names it
    msgdef: str  # the message definition the bag carries, "" if none


@dataclass(frozen=True)
class BagChunk:
    data_pos: int  # where its (compressed) data starts in the file
    data_size: int
    compression: str
    size: int  # uncompressed


@dataclass(frozen=True)
class Entry:
    """Where one recovered message is: log time, chunk (index into BagScan.chunks), offset in the chunk's data."""

    time: int
    chunk: int
    offset: int
    conn: int


@dataclass
class BagScan:
    connections: dict[int, BagConnection] = field(default_factory=dict)
    chunks: list[BagChunk] = field(default_factory=list)
    entries: list[Entry] = field(default_factory=list)
    lost: list[tuple[int, int, int]] = field(default_factory=list)  # damaged chunks: messages, first, last time
    listed_chunks: int = 0  # as the bag header says, 0 where it was never finished
    index_pos: int = 0  # where the bag header says the index starts (after the last chunk), 0 if never finished
    truncated: bool = False  # the file ends inside a record
    stopped_at: int | None = None  # the byte where records stopped parsing, if they did before the end
    read_to: int = 0  # the end of the last record read

    def index_only(self) -> bool:
        """Whether every chunk the bag header lists was read whole, and only what comes after them (the index)
        failed to read: nothing is lost."""
        return (0 < self.listed_chunks == len(self.chunks) and not self.lost and 0 < self.index_pos <= self.read_to)


def _fields(buf: bytes) -> dict[str, bytes]:
    out, pos = {}, 0
    while pos < len(buf):
        (n,) = struct.unpack_from("<I", buf, pos)
        name, sep, value = buf[pos + 4: pos + 4 + n].partition(b"=")
        if not sep or pos + 4 + n > len(buf):
            raise ValueError("a record header field does not parse")
        out[name.decode()] = value
        pos += 4 + n
    return out


def _u32(fields: dict[str, bytes], name: str) -> int:
    return int(struct.unpack("<I", fields[name])[0])


def _time(raw: bytes) -> int:
    sec, nsec = struct.unpack("<II", raw)
    return sec * 1_000_000_000 + nsec


def _op(fields: dict[str, bytes]) -> int:
    return fields["op"][0]


def _read(f: IO[bytes], n: int) -> bytes:
    data = f.read(n)
    if len(data) != n:
        raise _Short
    return data


def _record(f: IO[bytes], skip_data: bool = False) -> tuple[dict[str, bytes], bytes] | None:
    """The next record of the file (its data skipped if asked), None at a clean end of file."""
    head = f.read(4)
    if not head:
        return None
    if len(head) < 4:
        raise _Short
    fields = _fields(_read(f, struct.unpack("<I", head)[0]))
    (size,) = struct.unpack("<I", _read(f, 4))
    if skip_data:
        here = f.tell()
        if f.seek(0, 2) < here + size:
            raise _Short
        f.seek(here + size)
        return fields, b""
    return fields, _read(f, size)


def _records(data: bytes) -> Iterator[tuple[int, dict[str, bytes], bytes]]:
    """(offset, header fields, data) of the records in a chunk's uncompressed data."""
    pos = 0
    while pos < len(data):
        (n,) = struct.unpack_from("<I", data, pos)
        fields = _fields(data[pos + 4: pos + 4 + n])
        (size,) = struct.unpack_from("<I", data, pos + 4 + n)
        body = data[pos + 8 + n: pos + 8 + n + size]
        if len(body) != size:
            raise ValueError("a record runs past the end of its chunk")
        yield pos, fields, body
        pos += 8 + n + size


def _connection(fields: dict[str, bytes], data: bytes) -> BagConnection:
    info = _fields(data)
    return BagConnection(_u32(fields, "conn"), normalize(fields["topic"].decode()),
                         normalize_msgtype(info["type"].decode()), info.get("message_definition", b"").decode())


def scan_bag(path: Path) -> BagScan:
    """Every record of the bag that can be read: connections, complete chunks and their messages' places."""
    scan = BagScan()
    with open(path, "rb") as f:
        if f.readline() != MAGIC:
            raise ValueError("not a ROS bag of format 2.0")
        try:
            record = _record(f)
            if record is None or _op(record[0]) != OP_BAG_HEADER:
                raise ValueError("no bag header after the magic")
            scan.listed_chunks = _u32(record[0], "chunk_count")
            scan.index_pos = int(struct.unpack("<Q", record[0]["index_pos"])[0])
        except (_Short, KeyError, struct.error) as exc:
            raise ValueError("the bag header does not read") from exc
        lost: tuple[int, int, int] | None = None  # a damaged chunk's messages, first and last time, by its indexes
        while True:
            at = scan.read_to = f.tell()
            try:
                record = _record(f)
            except _Short:
                scan.truncated = True
                break
            except (ValueError, KeyError, struct.error):
                scan.stopped_at = at
                break
            if record is None:
                break
            fields, data = record
            try:
                op = _op(fields)
                if op == OP_INDEX and lost is not None:
                    times = [_time(data[i: i + 8]) for i in range(0, len(data), 12)]
                    lost = (lost[0] + len(times), min([lost[1], *times]), max([lost[2], *times]))
                    continue
                if lost is not None:
                    scan.lost.append(lost)
                    lost = None
                if op == OP_CONNECTION:
                    conn = _connection(fields, data)
                    scan.connections.setdefault(conn.id, conn)
                elif op == OP_CHUNK:
                    if not _chunk(scan, fields, data, f.tell() - len(data)):
                        lost = (0, 2**63, -1)
            except (ValueError, KeyError, IndexError, struct.error):
                scan.stopped_at = at
                break
        if lost is not None:
            scan.lost.append(lost)
    return scan


def lost_warnings(scan: BagScan, origin: int | None) -> list[str]:
    """A warning per damaged chunk, its time range in seconds from `origin` (the recording's start)."""
    out = []
    for n, first, last in scan.lost:
        span = f" ({(first - origin) / 1e9:.2f}-{(last - origin) / 1e9:.2f} s)" if n and origin is not None else ""
        out.append(f"damaged: a chunk{span} does not decompress or parse; its {n} messages are skipped")
    return out


def _chunk(scan: BagScan, fields: dict[str, bytes], data: bytes, data_pos: int) -> bool:
    """Add a chunk's connections and messages to `scan`; False (adding nothing) where it does not read."""
    compression = fields["compression"].decode()
    try:
        raw = DECOMPRESS[compression](data)
        if len(raw) != _u32(fields, "size"):
            raise ValueError("a chunk of the wrong size")
        records = list(_records(raw))
        entries = [Entry(_time(f["time"]), len(scan.chunks), pos, _u32(f, "conn"))
                   for pos, f, _ in records if _op(f) == OP_MESSAGE]
        conns = [_connection(f, body) for _, f, body in records if _op(f) == OP_CONNECTION]
    except _CHUNK_ERRORS:
        return False
    for conn in conns:
        scan.connections.setdefault(conn.id, conn)
    scan.chunks.append(BagChunk(data_pos, len(data), compression, len(raw)))
    scan.entries += entries
    return True


def bag_typestore(connections: list[BagConnection], default: Typestore) -> Typestore:
    """The bag's own definitions, then the default's types that they leave out (spot_msgs, say)."""
    types = {}
    for conn in connections:
        if conn.msgdef:
            types.update(get_types_from_msg(conn.msgdef, conn.msgtype))
    store = get_typestore(Stores.EMPTY)
    store.register(types)
    store.register({k: v for k, v in default.fielddefs.items() if k not in store.fielddefs})
    return store


def scan_stats(scan: BagScan) -> dict[str, TopicStats]:
    stats: dict[str, TopicStats] = {}
    for conn in scan.connections.values():
        add_stats(stats, conn.topic, TopicStats(conn.msgtype, 0, None, None))
    for e in scan.entries:
        if e.conn in scan.connections:
            add_stats(stats, scan.connections[e.conn].topic, TopicStats("", 1, e.time, e.time))
    return stats


def recovery_warning(scan: BagScan, size: int, why: BaseException) -> str:
    """What the scan recovered, and why it was needed."""
    n, k = sum(e.conn in scan.connections for e in scan.entries), len(scan.chunks)
    times = [e.time for e in scan.entries]
    upto = f" up to {(max(times) - min(times)) / 1e9:.2f} s" if times else ""
    listed = f" (the bag header lists {scan.listed_chunks})" if scan.listed_chunks > k else ""
    if scan.index_only():
        return (f"damaged: the bag's index does not read ({one_line(why)}); it was rebuilt from the {k} "
                f"chunk{'s' * (k != 1)}, which hold{'s' * (k == 1)} all {n} messages: nothing is lost")
    if scan.truncated:
        return (f"truncated: recovered {n} messages in {k} complete chunk{'s' * (k != 1)}{upto}{listed}; the rest "
                "is lost")
    if scan.stopped_at is not None:
        return (f"damaged: the records stop parsing at byte {scan.stopped_at} of {size}; recovered {n} messages "
                f"in {k} chunk{'s' * (k != 1)}{upto} before it{listed}, the rest is lost")
    return (f"damaged: the bag's index does not read ({one_line(why)}); recovered {n} messages in {k} "
            f"chunk{'s' * (k != 1)}{upto}")


class ScanSource:
    """Messages of a scanned bag in log-time order (ties in file order), each chunk decompressed when reached."""

    def __init__(self, path: Path, scan: BagScan, store: Typestore):
        self.path, self.scan, self.store = path, scan, store
        self.order = sorted((e for e in scan.entries if e.conn in scan.connections),
                            key=lambda e: (e.time, e.chunk, e.offset))

    def messages(self, wanted: set[str] | None, raw: Collection[str] = ()) -> Iterator[Message]:
        current, data = -1, b""
        with open(self.path, "rb") as f:
            for e in self.order:
                conn = self.scan.connections[e.conn]
                if wanted is not None and conn.topic not in wanted:
                    continue
                if e.chunk != current:
                    chunk = self.scan.chunks[e.chunk]
                    f.seek(chunk.data_pos)
                    current, data = e.chunk, DECOMPRESS[chunk.compression](f.read(chunk.data_size))
                (n,) = struct.unpack_from("<I", data, e.offset)
                (size,) = struct.unpack_from("<I", data, e.offset + 4 + n)
                body = data[e.offset + 8 + n: e.offset + 8 + n + size]
                yield Message(conn.topic, conn.msgtype, e.time,
                              Raw(body, "ros1", partial(self.store.deserialize_ros1, body, conn.msgtype), self.path)
                              if conn.topic in raw else self.store.deserialize_ros1(body, conn.msgtype))

    def close(self) -> None:
        pass  # each messages() call opens and closes its own file
