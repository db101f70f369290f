"""One MCAP chunk's messages on some channels, read straight from the decompressed bytes: mcap's `breakup_chunk`
makes a Python record object (and a copy) of every record in the chunk through a byte stream, which was a third of
reading an ingest's camera topic; here a record that is not wanted costs one `unpack_from`.

A chunk this reader does not take as plain (a record whose length runs past the chunk's end, a Message shorter
than its fixed fields, a Schema or Channel record that does not fill its length exactly) is handed to
`breakup_chunk` whole, so what a damaged chunk raises, or yields, is what it always did."""

from __future__ import annotations

import struct
from collections.abc import Collection
from io import BytesIO

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Schema
from mcap.records import Message as McapMessage
from mcap.stream_reader import breakup_chunk, get_chunk_data_stream

_RECORD = struct.Struct("<BQ")  # opcode, length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time
_FIXED = _MESSAGE.size  # a Message record's fields before its data


def chunk_messages(chunk: Chunk, channel_ids: Collection[int]) -> list[McapMessage]:
    """The chunk's Message records on `channel_ids`, in file order; its CRC checked as breakup_chunk checks it."""
    stream, size = get_chunk_data_stream(chunk, validate_crc=True)
    data = stream.read(size)
    out, pos, end = [], 0, len(data)
    while pos < end:
        if pos + _RECORD.size > end:
            return _slow(chunk, channel_ids)
        opcode, length = _RECORD.unpack_from(data, pos)
        body = pos + _RECORD.size
        if body + length > end or (opcode == Opcode.MESSAGE and length < _FIXED) or \
                (opcode in _DEFINITIONS and not _whole(_DEFINITIONS[opcode], data[body:body + length])):
            return _slow(chunk, channel_ids)
        if opcode == Opcode.MESSAGE:
            channel_id, sequence, log_time, publish_time = _MESSAGE.unpack_from(data, body)
            if channel_id in channel_ids:
                out.append(McapMessage(channel_id=channel_id, log_time=log_time, data=data[body + _FIXED:body + length],
                                       publish_time=publish_time, sequence=sequence))
        pos = body + length
    return out


_DEFINITIONS = {Opcode.SCHEMA: Schema, Opcode.CHANNEL: Channel}


def _whole(kind: type[Schema] | type[Channel], body: bytes) -> bool:
    """Whether a Schema or Channel record parses and fills its length exactly, as breakup_chunk reads it (the
    summary's records are the ones used)."""
    stream = ReadDataStream(BytesIO(body))
    try:
        kind.read(stream)
    except Exception:  # noqa: BLE001 (whatever it raises, breakup_chunk raises it, or reads on past the record)
        return False
    return stream.count == len(body)


def _slow(chunk: Chunk, channel_ids: Collection[int]) -> list[McapMessage]:
    return [r for r in breakup_chunk(chunk, validate_crc=True)
            if isinstance(r, McapMessage) and r.channel_id in channel_ids]
