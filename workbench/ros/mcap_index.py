"""An MCAP summary checked against the file before it is believed: the summary section's CRC, every chunk's
message indexes (each message's log time, per channel and per chunk, read without decompressing anything), the
Statistics record's counts and times against those indexes, and each chunk's CRC."""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from typing import IO

import numpy as np
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Chunk
from mcap.stream_reader import CRCValidationError, get_chunk_data_stream
from mcap.summary import Summary

from .recording import READ_ERRORS, TopicStats, add_stats, one_line, ros2_name

MAGIC_SIZE = 8
FOOTER_SIZE = 1 + 8 + 8 + 8 + 4  # opcode, record length, summary_start, summary_offset_start, summary_crc


@dataclass(frozen=True)
class ChunkEntry:
    """A chunk as its index and message indexes describe it."""

    offset: int  # of the Chunk record in the file
    start_ns: int  # its earliest message log time
    end_ns: int  # its latest
    times: dict[int, np.ndarray]  # channel id -> log times of its messages, from its message indexes

    @property
    def count(self) -> int:
        return sum(len(t) for t in self.times.values())


@dataclass(frozen=True)
class McapIndex:
    chunks: list[ChunkEntry]  # in file order

    def times(self, skip: frozenset[int] = frozenset()) -> dict[int, np.ndarray]:
        """Channel id -> every message's log time (ns), leaving out the chunks at the offsets in `skip`."""
        per_channel: dict[int, list[np.ndarray]] = {}
        for c in self.chunks:
            if c.offset not in skip:
                for channel, t in c.times.items():
                    per_channel.setdefault(channel, []).append(t)
        return {channel: np.concatenate(ts) for channel, ts in per_channel.items()}


def summary_crc_ok(f: IO[bytes], size: int) -> bool:
    """Whether the summary section (and footer) match the footer's CRC; a CRC of 0 means none was written."""
    f.seek(size - MAGIC_SIZE - FOOTER_SIZE)
    footer = f.read(FOOTER_SIZE)
    summary_start, _offsets, crc = struct.unpack("<QQI", footer[9:])
    if footer[0] != Opcode.FOOTER or crc == 0:
        return footer[0] == Opcode.FOOTER
    begin = summary_start or size - MAGIC_SIZE - FOOTER_SIZE
    if not 0 < begin <= size - MAGIC_SIZE - FOOTER_SIZE:
        return False
    f.seek(begin)
    return zlib.crc32(f.read(size - MAGIC_SIZE - 4 - begin)) == crc


def _message_indexes(block: bytes) -> dict[int, np.ndarray]:
    """Channel id -> log times of the MessageIndex records in `block` (the bytes after a chunk)."""
    times: dict[int, np.ndarray] = {}
    pos = 0
    while pos < len(block):
        opcode, length = struct.unpack_from("<BQ", block, pos)
        body = block[pos + 9: pos + 9 + length]
        if len(body) != length:
            raise ValueError("a message index runs past its chunk's message index section")
        if opcode == Opcode.MESSAGE_INDEX:
            channel, n = struct.unpack_from("<HI", body)
            if n % 16 or 6 + n > length:
                raise ValueError("a message index of the wrong length")
            times[channel] = np.frombuffer(body, "<u8", n // 8, 6)[0::2].astype(np.int64)
        pos += 9 + length
    return times


def read_index(f: IO[bytes], summary: Summary) -> McapIndex | None:
    """Every chunk's message indexes; None where they cannot account for the messages (no chunk indexes, a
    chunk without message indexes), so the file must be scanned."""
    if not summary.chunk_indexes:
        return None
    chunks = []
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        if not ci.message_index_offsets:
            return None  # written without message indexes: only decompressing it would tell what it holds
        f.seek(min(ci.message_index_offsets.values()))
        chunks.append(ChunkEntry(ci.chunk_start_offset, ci.message_start_time, ci.message_end_time,
                                 _message_indexes(f.read(ci.message_index_length))))
    return McapIndex(chunks)


def index_stats(summary: Summary, times: dict[int, np.ndarray]) -> dict[str, TopicStats]:
    """Per-topic statistics from the message indexes' log times (channel id -> times)."""
    stats: dict[str, TopicStats] = {}
    for cid, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        t = times.get(cid, np.zeros(0, np.int64))
        add_stats(stats, channel.topic, TopicStats(ros2_name(schema.name) if schema else "", len(t),
                                                   int(t.min()) if len(t) else None, int(t.max()) if len(t) else None))
    return stats


def indexed_stats(f: IO[bytes], summary: Summary | None) -> dict[str, TopicStats] | None:
    """Per-topic statistics from the message indexes; None where the file must be scanned instead."""
    if summary is None or (index := read_index(f, summary)) is None:
        return None
    return index_stats(summary, index.times())


def statistics_disagreement(summary: Summary, index: McapIndex) -> str | None:
    """A warning where the Statistics record disagrees with the message indexes, else None."""
    st = summary.statistics
    if st is None:
        return None
    found: list[str] = []
    times = index.times()
    for cid, channel in sorted(summary.channels.items()):
        said, counted = st.channel_message_counts.get(cid, 0), len(times.get(cid, ()))
        if said != counted:
            found.append(f"{said} messages on {channel.topic} (the indexes list {counted})")
    total = sum(len(t) for t in times.values())
    if st.message_count != total:
        found.append(f"{st.message_count} messages in all (the indexes list {total})")
    if st.chunk_count != len(index.chunks):
        found.append(f"{st.chunk_count} chunks (there are {len(index.chunks)})")
    if total:
        first = min(int(t.min()) for t in times.values() if len(t))
        last = max(int(t.max()) for t in times.values() if len(t))
        if (st.message_start_time, st.message_end_time) != (first, last):
            found.append(f"messages from {st.message_start_time} to {st.message_end_time} ns "
                         f"(the indexes say {first} to {last})")
    if not found:
        return None
    return ("damaged: the summary's Statistics record disagrees with the chunks' message indexes: it says "
            + "; ".join(found) + "; counts and times shown are the indexes'")


def read_chunk(f: IO[bytes], offset: int) -> Chunk:
    """The Chunk record at `offset`, its data still compressed."""
    f.seek(offset)
    if f.read(1) != bytes([Opcode.CHUNK]):
        raise ValueError(f"no chunk at byte {offset}")
    f.seek(8, 1)
    return Chunk.read(ReadDataStream(f))


def chunk_problem(exc: BaseException) -> str:
    """What went wrong with a chunk, for a warning."""
    if isinstance(exc, CRCValidationError):
        return "fails its CRC check"
    return f"does not decompress or parse ({one_line(exc)})"


def verify_chunks(f: IO[bytes], chunks: list[ChunkEntry]) -> dict[int, str]:
    """Chunk offset -> what is wrong with it, for the chunks that do not decompress or fail their CRC."""
    bad = {}
    for c in chunks:
        try:
            get_chunk_data_stream(read_chunk(f, c.offset), validate_crc=True)
        except READ_ERRORS as exc:
            bad[c.offset] = chunk_problem(exc)
    return bad
