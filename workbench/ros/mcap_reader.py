"""MCAP files of either profile, decoded with mcap_ros2 / mcap_ros1: statistics from the summary when it is
whole, else from one pass over the records that stops quietly where a damaged or truncated file goes bad."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import IO, Any, NamedTuple

from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, ChunkIndex, Header, MessageIndex, Metadata, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.summary import Summary
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from ..errors import WorkbenchError
from .recording import READ_ERRORS, SCHEMA_ERRORS, Message, Recording, TopicStats, add_stats, one_line, ros2_name

MCAP_MAGIC = b"\x89MCAP0\r\n"


def _type_of(schema: Schema | None) -> str:
    return ros2_name(schema.name) if schema else ""


def _edge(f: IO[bytes], chunks: list[ChunkIndex], cid: int, last: bool) -> int | None:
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


def indexed_stats(f: IO[bytes], summary: Summary | None) -> dict[str, TopicStats] | None:
    """Per-topic statistics from the summary and a few message indexes; None when the summary cannot tell
    (no statistics, unchunked or unindexed messages), so the file must be scanned."""
    if summary is None or summary.statistics is None:
        return None
    stats: dict[str, TopicStats] = {}
    for cid, channel in summary.channels.items():
        count = summary.statistics.channel_message_counts.get(cid, 0)
        chunks = [c for c in summary.chunk_indexes if cid in c.message_index_offsets]
        if count and not chunks:
            return None
        add_stats(stats, channel.topic, TopicStats(_type_of(summary.schemas.get(channel.schema_id)), count,
                                                   _edge(f, chunks, cid, last=False), _edge(f, chunks, cid, last=True)))
    return stats


class _Stream:
    """MCAP records in file order with chunks opened, stopping quietly at the first damaged or missing byte."""

    def __init__(self, path: Path):
        self.path, self.good_bytes, self.complete = path, len(MCAP_MAGIC), False
        self.schemas: dict[int, Schema] = {}  # as met in the file
        self.channels: dict[int, Channel] = {}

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
                except READ_ERRORS:  # cut short (or damaged): everything before this record stands
                    return
                self.good_bytes = f.tell()
                for record in batch:
                    if isinstance(record, Schema):
                        self.schemas[record.id] = record
                    elif isinstance(record, Channel):
                        self.channels[record.id] = record
                    yield record


class _Contents(NamedTuple):
    """What opening an MCAP file finds, from its summary or from a scan."""

    header: Header | None
    stats: dict[str, TopicStats]
    metadata: dict[str, dict[str, str]]
    attachments: dict[str, bytes]
    encodings: set[str]  # message encodings of the channels
    source: _McapSource
    warnings: list[str]


def open_mcap(path: Path) -> Recording:
    size = path.stat().st_size
    with open(path, "rb") as f:
        contents = _indexed(path, f, size)
    if contents is None:  # no usable summary: one pass over the whole file
        contents = _scan(path, size)
    header, stats, metadata, attachments, encodings, source, warnings = contents
    profile = header.profile if header is not None else ""
    if profile not in ("ros1", "ros2"):
        if encodings - {"cdr", "ros1"}:
            raise WorkbenchError(f"not a ROS recording (message encodings: {', '.join(sorted(encodings))})", path)
        profile = "ros1" if "ros1" in encodings else "ros2"
    return Recording(path, "mcap", profile, None, stats, metadata, attachments, warnings, source)


def _indexed(path: Path, f: IO[bytes], size: int) -> _Contents | None:
    """What a whole file's summary and indexes say; None where the file must be scanned instead."""
    reader = make_reader(f)
    try:
        # a file cut short has no footer magic at its end; reading a summary there would read garbage
        f.seek(-len(MCAP_MAGIC), 2)
        if size < 2 * len(MCAP_MAGIC) or f.read() != MCAP_MAGIC:
            return None
        header, summary = reader.get_header(), reader.get_summary()
        stats = indexed_stats(f, summary)
    except READ_ERRORS:
        return None
    if summary is None or stats is None:
        return None
    return _Contents(header, stats, {m.name: dict(m.metadata) for m in reader.iter_metadata()},
                     {a.name: bytes(a.data) for a in reader.iter_attachments()},
                     {c.message_encoding for c in summary.channels.values()},
                     _McapSource(path, streamed=False, in_order=True), [])


def _scan(path: Path, size: int) -> _Contents:
    """What one pass over the records finds, as far as they can be read."""
    stream, header, in_order, last, n = _Stream(path), None, True, -1, 0
    stats: dict[str, TopicStats] = {}
    metadata: dict[str, dict[str, str]] = {}
    attachments: dict[str, bytes] = {}
    for record in stream:
        if isinstance(record, Header):
            header = record
        elif isinstance(record, Channel):
            add_stats(stats, record.topic, TopicStats(_type_of(stream.schemas.get(record.schema_id)), 0, None, None))
        elif isinstance(record, McapMessage) and record.channel_id in stream.channels:
            add_stats(stats, stream.channels[record.channel_id].topic,
                      TopicStats("", 1, record.log_time, record.log_time))
            in_order, last, n = in_order and record.log_time >= last, record.log_time, n + 1
        elif isinstance(record, Metadata):
            metadata[record.name] = dict(record.metadata)
        elif isinstance(record, Attachment):
            attachments[record.name] = bytes(record.data)
    warnings = []
    if not stream.complete:
        warnings.append(f"truncated: recovered {n} messages from the first {stream.good_bytes} of {size} "
                        "bytes; the rest is lost")
    return _Contents(header, stats, metadata, attachments, {c.message_encoding for c in stream.channels.values()},
                     _McapSource(path, streamed=True, in_order=in_order), warnings)


class _McapSource:
    def __init__(self, path: Path, streamed: bool, in_order: bool):
        self.path, self.streamed, self.in_order = path, streamed, in_order
        # kept for the recording's lifetime: both factories cache generated types per schema
        self.factories = (Ros2DecoderFactory(), Ros1DecoderFactory())
        self.decoders: dict[int, Callable[[bytes], Any]] = {}

    def messages(self, wanted: set[str] | None) -> Iterator[Message]:
        if not self.streamed:
            with open(self.path, "rb") as f:
                yield from self._decoded(make_reader(f).iter_messages(topics=wanted, log_time_order=True))
            return
        stream = _Stream(self.path)
        items: Iterable[tuple[Schema | None, Channel, McapMessage]] = (
            (stream.schemas.get(ch.schema_id), ch, r) for r in stream if isinstance(r, McapMessage)
            and (ch := stream.channels.get(r.channel_id)) and (wanted is None or ch.topic in wanted))
        if not self.in_order:  # file order is log-time order in most recordings; only otherwise hold and sort
            items = sorted(items, key=lambda item: item[2].log_time)
        yield from self._decoded(items)

    def _decoded(self, items: Iterable[tuple[Schema | None, Channel, McapMessage]]) -> Iterator[Message]:
        for schema, channel, m in items:
            yield Message(channel.topic, _type_of(schema), m.log_time, self._decoder(schema, channel)(m.data))

    def _decoder(self, schema: Schema | None, channel: Channel) -> Callable[[bytes], Any]:
        if (decoder := self.decoders.get(channel.id)) is None:
            try:
                decoder = next((d for factory in self.factories
                                if (d := factory.decoder_for(channel.message_encoding, schema)) is not None), None)
            except SCHEMA_ERRORS as exc:  # a damaged message definition
                raise WorkbenchError(f"cannot read messages: {one_line(exc)}", self.path) from exc
            if decoder is None:
                raise WorkbenchError(f"no decoder for {channel.message_encoding} on {channel.topic}", self.path)
            self.decoders[channel.id] = decoder
        return decoder

    def close(self) -> None:
        pass  # each messages() call opens and closes its own file
