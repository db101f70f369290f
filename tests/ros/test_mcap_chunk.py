"""An MCAP chunk's wanted messages as mcap's breakup_chunk gives them, on every chunk of the sample logs, and on
chunks whose records are not plain (handed to breakup_chunk: the same result, or the same exception)."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import pytest
from mcap.records import Chunk
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader, breakup_chunk

from workbench.ros.mcap_chunk import chunk_messages

ROOT = Path(__file__).resolve().parents[2]


def _outcome(fn, chunk: Chunk, ids: set[int]):
    try:
        return [(m.channel_id, m.sequence, m.log_time, m.publish_time, bytes(m.data)) for m in fn(chunk, ids)]
    except Exception as exc:  # noqa: BLE001 (the same exception either way is what is checked)
        return type(exc), str(exc)


def _reference(chunk: Chunk, ids: set[int]) -> list[McapMessage]:
    return [r for r in breakup_chunk(chunk, validate_crc=True) if isinstance(r, McapMessage) and r.channel_id in ids]


@pytest.mark.parametrize("log", ["concrete_day.mcap", "marble_rocks_day.mcap"])
def test_every_chunk_of_a_sample_log(log):
    with open(ROOT / "recordings" / log, "rb") as f:
        chunks = [r for r in StreamReader(f, emit_chunks=True).records if isinstance(r, Chunk)]
    assert len(chunks) > 3
    for chunk in chunks:
        for ids in ({1}, {1, 2, 3, 4, 5, 6, 7, 8}, set()):
            got = _outcome(chunk_messages, chunk, ids)
            assert got == _outcome(_reference, chunk, ids)
            assert isinstance(got, list)


def _record(opcode: int, body: bytes, length: int | None = None) -> bytes:
    return struct.pack("<BQ", opcode, len(body) if length is None else length) + body


def _text(s: bytes) -> bytes:
    return struct.pack("<I", len(s)) + s


SCHEMA = struct.pack("<H", 1) + _text(b"std_msgs/msg/Empty") + _text(b"ros2msg") + _text(b"")
CHANNEL = struct.pack("<HH", 1, 1) + _text(b"/a") + _text(b"cdr") + struct.pack("<I", 0)
MESSAGE = struct.pack("<HIQQ", 1, 7, 100, 101) + b"\x00\x01\x00\x00"


def _chunk(data: bytes) -> Chunk:
    return Chunk(compression="", data=data, message_start_time=100, message_end_time=100,
                 uncompressed_size=len(data), uncompressed_crc=zlib.crc32(data))


@pytest.mark.parametrize("data", [
    _record(3, SCHEMA) + _record(4, CHANNEL) + _record(5, MESSAGE) + _record(99, b"xyz") + _record(5, MESSAGE),
    _record(3, SCHEMA, len(SCHEMA) + 4) + _record(5, MESSAGE),  # a schema shorter than its length
    _record(3, SCHEMA[:-2]) + _record(5, MESSAGE),  # a schema cut inside its fields
    _record(5, MESSAGE[:10]) + _record(5, MESSAGE),  # a message shorter than its fixed fields
    _record(5, MESSAGE) + _record(5, MESSAGE, 500),  # a length past the chunk's end
    _record(5, MESSAGE) + b"\x05\x00",  # a record header cut short
], ids=["plain", "schema-short", "schema-cut", "message-short", "past-end", "header-cut"])
def test_chunks_that_are_not_plain_read_as_breakup_chunk_reads_them(data):
    chunk = _chunk(data)
    assert _outcome(chunk_messages, chunk, {1}) == _outcome(_reference, chunk, {1})
