"""ROS2 (CDR) messages of an MCAP file decoded by rosbags' generated deserializers, from the file's own ros2msg
schemas: about twice as fast as mcap_ros2's dynamic decoder on Spot's 200 Hz IMU and foot states, which made
decoding half of an ingest (bench/ingest.py). Messages are rosbags dataclasses, as a bag's are. Each definition is
first parsed by mcap_ros2 (ROS2's own rosidl parser, vendored), which refuses what rosbags' laxer grammar takes (a
constant `int32 A=one`): a damaged definition is an error before any message, as it was."""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache, partial
from typing import Any

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore


@lru_cache(maxsize=256)
def _store(name: str, text: str) -> Typestore:
    """A typestore of one schema's definitions, its deserializers generated: made once per process for each
    schema met (a worker ingesting many recordings of one robot generates them once)."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(text, name))
    store.get_msgdef(name)  # generates the code now: a definition that names an unknown type fails here, not later
    return store


class Ros2CdrDecoderFactory:
    """mcap's decoder-factory protocol for "cdr" messages with "ros2msg" schemas."""

    def __init__(self) -> None:
        self._check = Ros2DecoderFactory()

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Callable[[bytes], Any] | None:
        if message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
            return None
        self._check.decoder_for(message_encoding, schema)  # raises for a definition that does not parse
        return partial(_store(schema.name, schema.data.decode()).deserialize_cdr, typename=schema.name)
