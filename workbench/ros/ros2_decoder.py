"""ROS2 (CDR) messages of an MCAP file decoded by rosbags' generated deserializers, from the file's own ros2msg
schemas: about twice as fast as mcap_ros2's dynamic decoder on Spot's 200 Hz IMU and foot states, which made
decoding half of an ingest (bench/ingest.py). Messages are rosbags dataclasses, as a bag's are. Each definition is
first parsed by mcap_ros2 (ROS2's own rosidl parser, vendored), which refuses what rosbags' laxer grammar takes (a
constant `int32 A=one`): a damaged definition is found by `check` when the file is opened (its channel is then
skipped, the others read), before any message; one that ROS2 takes and rosbags does not is decoded by mcap_ros2."""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache, partial
from typing import Any

from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from rosbags.typesys import Stores, TypesysError, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from .recording import ros2_name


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

    def check(self, message_encoding: str, schema: Schema | None) -> None:
        """Raise for a definition that does not parse (ROS2's grammar; kept, and used by decoder_for)."""
        self._check.decoder_for(message_encoding, schema)

    def decoder_for(self, message_encoding: str, schema: Schema | None) -> Callable[[bytes], Any] | None:
        if message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
            return None
        reference = self._check.decoder_for(message_encoding, schema)  # raises for a definition that does not parse
        name = ros2_name(schema.name)  # rosbags registers sensor_msgs/Imu as sensor_msgs/msg/Imu
        try:
            store = _store(name, schema.data.decode())
        except (TypesysError, KeyError):
            # What ROS2's grammar takes and rosbags' does not (CRLF line ends, wstring, short separators): decoded by
            # mcap_ros2, as before, only slower.
            return reference
        return partial(store.deserialize_cdr, typename=name)
