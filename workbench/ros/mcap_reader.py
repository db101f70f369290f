"""MCAP files of either profile, decoded with rosbags (ROS2 CDR) / mcap_ros1: statistics from the summary when it is
whole and agrees with the file (mcap_index.py checks it), else from one pass over the records that stops where a
truncated file ends. Chunks that fail their CRC or do not decompress are skipped with a warning, and so are
messages that do not decode; what the rest of the file holds is still read."""

from __future__ import annotations

import heapq
import struct
from collections.abc import Callable, Collection, Iterable, Iterator
from functools import partial
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np
from mcap.exceptions import EndOfFile
from mcap.opcode import Opcode
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Header, MessageIndex, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader, breakup_chunk

from ..errors import WorkbenchError
from .anyreader import schema_kind
from .mcap_chunk import chunk_messages
from .mcap_index import (
    MAGIC_SIZE,
    ChunkEntry,
    chunk_problem,
    index_stats,
    read_chunk,
    read_index,
    statistics_disagreement,
    summary_crc_ok,
    verify_chunks,
)
from .recording import (
    READ_ERRORS,
    SCHEMA_ERRORS,
    Message,
    Raw,
    Recording,
    TopicStats,
    add_stats,
    one_line,
    ros2_name,
)
from .ros1_decoder import Ros1DecoderFactory
from .ros2_decoder import Ros2CdrDecoderFactory
from .timespan import clip_outliers

MCAP_MAGIC = b"\x89MCAP0\r\n"


def _type_of(schema: Schema | None) -> str:
    return ros2_name(schema.name) if schema else ""


def _lost_chunk(chunk_start: int, chunk_end: int, origin: int | None, offset: int, problem: str, n: int) -> str:
    span = (f"{(chunk_start - origin) / 1e9:.2f}-{(chunk_end - origin) / 1e9:.2f} s from the log's start"
            if origin is not None else f"log times {chunk_start}-{chunk_end} ns")
    return f"damaged: the chunk at byte {offset} ({span}) {problem}; its {n} messages are skipped"


class _Damaged(NamedTuple):
    """A chunk met while scanning whose record is whole but whose data is not."""

    offset: int
    chunk: Chunk
    problem: str


class _Stream:
    """MCAP records in file order with chunks opened: a chunk that fails its CRC or does not decompress is left
    out (and listed in `damaged`, with the messages its message indexes list); reading stops quietly at the first
    record that cannot be read, where a truncated file ends."""

    def __init__(self, path: Path):
        self.path, self.good_bytes, self.complete = path, len(MCAP_MAGIC), False
        self.schemas: dict[int, Schema] = {}  # as met in the file
        self.channels: dict[int, Channel] = {}
        self.damaged: list[tuple[_Damaged, int]] = []  # and how many messages it held
        self.ran_past_end = False  # the last record was cut short by the end of the file
        self._counting = False  # reading the message indexes right after a damaged chunk

    def __iter__(self) -> Iterator[Any]:
        with open(self.path, "rb") as f:
            records = StreamReader(f, emit_chunks=True).records
            while True:
                start = self.good_bytes
                try:
                    record = next(records)
                except StopIteration:
                    self.complete = True
                    return
                except EndOfFile:
                    self.ran_past_end = True
                    return
                except READ_ERRORS:  # cut short (or damaged): everything before this record stands
                    return
                self.good_bytes = f.tell()
                batch: list[Any] = [record]
                if isinstance(record, MessageIndex) and self._counting:
                    # the message indexes right after a damaged chunk say how many messages it held
                    last, n = self.damaged[-1]
                    self.damaged[-1] = (last, n + len(record.records))
                    continue
                self._counting = False
                if isinstance(record, Chunk):
                    try:
                        batch = breakup_chunk(record, validate_crc=True)
                    except READ_ERRORS as exc:  # the record is whole, so the records after it still read
                        self.damaged.append((_Damaged(start, record, chunk_problem(exc)), 0))
                        self._counting = True
                        continue
                for item in batch:
                    if isinstance(item, Schema):
                        self.schemas[item.id] = item
                    elif isinstance(item, Channel):
                        self.channels[item.id] = item
                    yield item


class _Contents(NamedTuple):
    """What opening an MCAP file finds, from its summary or from a scan."""

    header: Header | None
    stats: dict[str, TopicStats]
    times: dict[str, np.ndarray]  # topic -> every message's log time
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    encodings: set[str]  # message encodings of the channels
    source: _McapSource
    skipped: dict[str, str]  # topic -> why its messages are not read (a service's schema)


def _skipped(source: _McapSource, channels: Iterable[Channel], schemas: dict[int, Schema]) -> dict[str, str]:
    """The topics whose messages no decoder reads, and why: a service's or an action's schema, or one that does
    not parse, found at open as a bag folder's are (parsed, not yet compiled: `inspect` stays fast)."""
    out = {}
    for ch in channels:
        schema = schemas.get(ch.schema_id)
        if schema is not None and (kind := schema_kind(schema.name, schema.data.decode(errors="replace"))) is not None:
            out[ch.topic] = kind
            continue
        try:
            source.check(schema, ch)
        except SCHEMA_ERRORS as exc:  # a damaged message definition: this channel's messages alone are lost
            out[ch.topic] = f"its definition does not parse ({one_line(exc)})"
    return out


def open_mcap(path: Path, verify: bool = True) -> Recording:
    """`verify`: decompress every chunk of an indexed file and check its CRC now, so that the summary leaves out
    what cannot be read; else (`inspect` without --verify) the summary and message indexes alone, like `mcap info`,
    and a damaged chunk is found (and skipped with a warning) when its messages are read."""
    size, warnings = path.stat().st_size, list[str]()
    with open(path, "rb") as f:
        contents = _indexed(path, f, size, warnings, verify)
    if contents is None:  # no usable summary: one pass over the whole file
        contents = _scan(path, size, warnings)
    header, stats, times, metadata, attachments, encodings, source, skipped = contents
    warnings += clip_outliers(stats, times)
    profile = header.profile if header is not None else ""
    if profile not in ("ros1", "ros2"):
        if encodings - {"cdr", "ros1"}:
            raise WorkbenchError(f"not a ROS recording (message encodings: {', '.join(sorted(encodings))})", path)
        profile = "ros1" if "ros1" in encodings else "ros2"
    rec = Recording(path, "mcap", profile, None, stats, metadata, attachments, warnings, source, skipped)
    source.skipped = set(skipped)
    source.warnings = rec.warnings  # what reading messages finds is added to the recording's warnings
    if source.origin_ns is None:
        source.origin_ns = rec.start_ns
    return rec


def _indexed(path: Path, f: IO[bytes], size: int, warnings: list[str], verify: bool) -> _Contents | None:
    """What a whole file's summary and indexes say; None where the file must be scanned instead."""
    reader = make_reader(f)
    try:
        # a file cut short has no footer magic at its end; reading a summary there would read garbage
        f.seek(-len(MCAP_MAGIC), 2)
        if size < 2 * len(MCAP_MAGIC) or f.read() != MCAP_MAGIC:
            return None
        if not summary_crc_ok(f, size):
            warnings.append("damaged: the summary section fails its CRC check, so it is ignored; what is shown "
                            "comes from a pass over the records")
            return None
        header, summary = reader.get_header(), reader.get_summary()
        index = read_index(f, summary) if summary is not None else None
    except READ_ERRORS:
        return None
    if summary is None or index is None:
        return None
    if (disagreement := statistics_disagreement(summary, index)) is not None:
        warnings.append(disagreement)
    bad = verify_chunks(f, index.chunks) if verify else {}
    by_channel = index.times(frozenset(bad))
    times: dict[str, list[np.ndarray]] = {}
    for cid, t in by_channel.items():
        if cid in summary.channels:
            times.setdefault(summary.channels[cid].topic, []).append(t)
    topic_times = {topic: np.concatenate(ts) for topic, ts in times.items()}
    origin = min(c.start_ns for c in index.chunks)  # lost chunks' times are given from the log's own start
    warnings += [_lost_chunk(c.start_ns, c.end_ns, origin, c.offset, bad[c.offset], c.count)
                 for c in index.chunks if c.offset in bad]
    source = _McapSource(path, streamed=False, in_order=True)
    source.origin_ns = origin
    source.chunks, source.channels, source.schemas = [c for c in index.chunks if c.offset not in bad], \
        summary.channels, summary.schemas
    return _Contents(header, index_stats(summary, by_channel), topic_times,
                     {m.name: dict(m.metadata) for m in reader.iter_metadata()},
                     {a.name: bytes(a.data) for a in reader.iter_attachments()},
                     {c.message_encoding for c in summary.channels.values()}, source,
                     _skipped(source, summary.channels.values(), summary.schemas))


def _scan(path: Path, size: int, warnings: list[str]) -> _Contents:
    """What one pass over the records finds, as far as they can be read."""
    stream, header, in_order, last = _Stream(path), None, True, -1
    stats: dict[str, TopicStats] = {}
    times: dict[str, list[int]] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    for record in stream:
        if isinstance(record, Header):
            header = record
        elif isinstance(record, Channel):
            add_stats(stats, record.topic, TopicStats(_type_of(stream.schemas.get(record.schema_id)), 0, None, None))
        elif isinstance(record, McapMessage) and record.channel_id in stream.channels:
            topic = stream.channels[record.channel_id].topic
            add_stats(stats, topic, TopicStats("", 1, record.log_time, record.log_time))
            times.setdefault(topic, []).append(record.log_time)
            in_order, last = in_order and record.log_time >= last, record.log_time
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment):
            attachments[record.name] = bytes(record.data)
    if header is None:  # every MCAP starts with one: none read is garbage after the magic, or a file cut inside it
        raise WorkbenchError(f"not a readable MCAP: {_no_header(path)}", path)
    origin = min([*(min(t) for t in times.values()), *(d.chunk.message_start_time for d, _ in stream.damaged)],
                 default=None)
    warnings += [_lost_chunk(d.chunk.message_start_time, d.chunk.message_end_time, origin, d.offset, d.problem, n)
                 for d, n in stream.damaged]
    n = sum(len(t) for t in times.values())
    if not stream.complete:
        with open(path, "rb") as f:  # a file of full length (its end magic there) is damaged, not cut short
            f.seek(max(size - MAGIC_SIZE, 0))
            whole = f.read() == MCAP_MAGIC and not stream.ran_past_end
        warnings.append(f"damaged: the records stop parsing at byte {stream.good_bytes} of {size}; recovered {n} "
                        "messages before it, the rest is lost" if whole else
                        f"truncated: recovered {n} messages from the first {stream.good_bytes} of {size} "
                        "bytes; the rest is lost")
    source = _McapSource(path, streamed=True, in_order=in_order)
    return _Contents(header, stats, {topic: np.array(t, np.int64) for topic, t in times.items()}, metadata,
                     attachments, {c.message_encoding for c in stream.channels.values()},
                     source, _skipped(source, stream.channels.values(), stream.schemas))


def _no_header(path: Path) -> str:
    """Why a scan met no Header record, the first record of every MCAP."""
    with open(path, "rb") as f:
        f.seek(len(MCAP_MAGIC))
        head = f.read(9)  # opcode, uint64 length
    if head and head[0] != Opcode.HEADER:
        return "its magic is followed by garbage, not a header record"
    if len(head) < 9 or len(MCAP_MAGIC) + 9 + struct.unpack_from("<Q", head, 1)[0] > path.stat().st_size:
        return "cut short inside its header record"
    return "its header record does not parse"


Item = tuple[Schema | None, Channel, McapMessage]


class _McapSource:
    def __init__(self, path: Path, streamed: bool, in_order: bool):
        self.path, self.streamed, self.in_order = path, streamed, in_order
        # from the summary, where it is read: the chunks to read (those that passed their check at open)
        self.chunks: list[ChunkEntry] = []
        self.channels: dict[int, Channel] = {}
        self.schemas: dict[int, Schema] = {}
        self.origin_ns: int | None = None  # the recording's start, for times in warnings
        self.warnings: list[str] = []  # the recording's, to add what reading messages finds
        # kept for the recording's lifetime: both factories cache generated types per schema
        self.factories = (Ros2CdrDecoderFactory(), Ros1DecoderFactory())
        self.decoders: dict[int, Callable[[bytes], Any]] = {}
        self.skipped: set[str] = set()  # topics whose messages are not read (the recording warns of each)

    def messages(self, wanted: set[str] | None, raw: Collection[str] = ()) -> Iterator[Message]:
        if not self.streamed:
            yield from self._decoded(self._indexed(wanted), raw)
            return
        stream = _Stream(self.path)
        items: Iterable[Item] = (
            (stream.schemas.get(ch.schema_id), ch, r) for r in stream if isinstance(r, McapMessage)
            and (ch := stream.channels.get(r.channel_id)) and self._wanted(ch, wanted))
        if not self.in_order:  # file order is log-time order in most recordings; only otherwise hold and sort
            items = sorted(items, key=lambda item: item[2].log_time)
        yield from self._decoded(items, raw)

    def _wanted(self, channel: Channel, wanted: set[str] | None) -> bool:
        return (wanted is None or channel.topic in wanted) and channel.topic not in self.skipped

    def _indexed(self, wanted: set[str] | None) -> Iterator[Item]:
        """The chunks' messages in log-time order (ties in file order), as mcap's own reader merges them: a
        chunk is opened when no message still held can come after its first."""
        ids = {cid for cid, ch in self.channels.items() if self._wanted(ch, wanted)}
        held: list[tuple[int, int, int, Item]] = []
        with open(self.path, "rb") as f:
            for c in sorted(self.chunks, key=lambda c: (c.start_ns, c.offset)):
                if not ids & c.times.keys():
                    continue
                while held and held[0][0] < c.start_ns:
                    yield heapq.heappop(held)[3]
                try:
                    records = chunk_messages(read_chunk(f, c.offset), ids)
                except READ_ERRORS as exc:  # changed since it was opened
                    self._warn(_lost_chunk(c.start_ns, c.end_ns, self.origin_ns, c.offset, chunk_problem(exc), c.count))
                    continue
                for i, r in enumerate(records):
                    ch = self.channels[r.channel_id]
                    heapq.heappush(held, (r.log_time, c.offset, i, (self.schemas.get(ch.schema_id), ch, r)))
        while held:
            yield heapq.heappop(held)[3]

    def _decoded(self, items: Iterable[Item], raw: Collection[str] = ()) -> Iterator[Message]:
        failed: dict[str, tuple[int, int, str]] = {}  # topic -> messages that did not decode, first time, why

        def decoded(decode: Callable[[bytes], Any], m: McapMessage, topic: str) -> Any:
            try:
                return decode(m.data)
            except READ_ERRORS as exc:  # this message's bytes, not its definition: the rest still decode
                n, first, why = failed.get(topic, (0, m.log_time, one_line(exc)))
                failed[topic] = (n + 1, first, why)
                return None

        try:
            for schema, channel, m in items:
                decode = self._decoder(schema, channel)
                if channel.topic in raw and channel.message_encoding in ("cdr", "ros1"):
                    msg: Any = Raw(m.data, channel.message_encoding, partial(decoded, decode, m, channel.topic),
                                   self.path)
                elif (msg := decoded(decode, m, channel.topic)) is None:
                    continue
                yield Message(channel.topic, _type_of(schema), m.log_time, msg)
        finally:
            for topic, (n, first, why) in sorted(failed.items()):
                at = f"{(first - self.origin_ns) / 1e9:.2f} s" if self.origin_ns is not None else f"{first} ns"
                what = f"{n} messages on {topic} do not" if n > 1 else f"a message on {topic} does not"
                self._warn(f"damaged: {what} decode (the first at {at}: {why}); skipped")

    def _warn(self, text: str) -> None:
        if text not in self.warnings:
            self.warnings.append(text)

    def check(self, schema: Schema | None, channel: Channel) -> None:
        """Raise SCHEMA_ERRORS where `channel`'s definition does not parse; the decoder is made when first used."""
        for factory in self.factories:
            factory.check(channel.message_encoding, schema)

    def _decoder(self, schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
        if (decoder := self.decoders.get(channel.id)) is None:
            try:
                decoder = next((d for factory in self.factories
                                if (d := factory.decoder_for(channel.message_encoding, schema)) is not None), None)
            except SCHEMA_ERRORS as exc:  # a damaged message definition that parses (opening skips the others)
                raise WorkbenchError(f"cannot read messages on {channel.topic} ({_type_of(schema)}): its definition "
                                     f"does not parse: {one_line(exc)}", self.path) from exc
            if decoder is None:
                raise WorkbenchError(f"no decoder for {channel.message_encoding} on {channel.topic}", self.path)
            self.decoders[channel.id] = decoder
        return decoder

    def close(self) -> None:
        pass  # each messages() call opens and closes its own file
