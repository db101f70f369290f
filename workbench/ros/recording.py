"""What every reader returns: a Recording with per-topic statistics and messages decoded on demand, and the
exceptions that the reading libraries raise for a recording that is damaged or cut short."""

from __future__ import annotations

import importlib
import re
import sqlite3
import struct
from collections.abc import Callable, Collection, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import apsw
import zstandard
from mcap.exceptions import McapError
from mcap_ros1.decoder import dynamic as ros1_dynamic
from mcap_ros2._vendor.rosidl_adapter.parser import InvalidSpecification, InvalidValue
from rosbags.highlevel import AnyReaderError
from rosbags.rosbag1 import ReaderError as Bag1ReaderError
from rosbags.rosbag2 import ReaderError as Bag2ReaderError
from rosbags.serde import SerdeError
from rosbags.typesys import TypesysError
from ruamel.yaml import YAMLError

from ..errors import WorkbenchError

# The parsers the MCAP decoders use raise exception types of their own, which only their modules name: mcap_ros2's
# vendored rosidl_adapter (imported above), and the genmsg and genpy that mcap_ros1 decodes with (a ROS1
# installation's if there is one, else its vendored copy).
_genmsg = ros1_dynamic.genmsg
_genpy_message = importlib.import_module(f"{ros1_dynamic.__package__}.message")

# What reading a damaged or truncated recording raises. Only these become "cannot read" errors (or, while
# MCAP records are scanned, the end of what could be recovered); anything else, a TypeError or AttributeError
# in our own code say, is a bug and propagates with its traceback.
READ_ERRORS: tuple[type[BaseException], ...] = (
    McapError,  # mcap: bad magic, a read past the end (EndOfFile), a record longer than the limit, no decoder
    struct.error,  # a fixed-size field cut short (mcap records, rosbag1 headers)
    ValueError,  # chunk CRC mismatches, text that is not UTF-8, CDR data too short, bz2 data cut short, bad JSON
    KeyError,  # a record or key that is not there (rosbag1 connection ids, sidecar entries)
    OverflowError,  # a damaged length inside an MCAP chunk, too large for any buffer
    MemoryError,  # a damaged length that the mcap reader allocates a buffer of before reading
    OSError,  # the file system, and rosbag1 bz2 chunks that do not decompress
    RuntimeError,  # lz4 frames that do not decompress; CDR reads that seek outside the message (mcap_ros2)
    AssertionError,  # rosbag1's reader checks its index and record headers with assert
    zstandard.ZstdError,  # zstd chunks (MCAP, compressed rosbag2) that do not decompress
    AnyReaderError, Bag1ReaderError, Bag2ReaderError,  # rosbags: a damaged bag, index or metadata.yaml
    SerdeError, TypesysError,  # rosbags: a message that does not deserialize, a definition that does not parse
    sqlite3.Error, apsw.Error,  # a damaged rosbag2 .db3: we query it with sqlite3, rosbags reads it with apsw
    YAMLError,  # a rosbag2 metadata.yaml that is not YAML
    _genpy_message.DeserializationError,  # a ROS1 message that does not deserialize (mcap_ros1)
)

# What turning an MCAP schema into a decoder raises for a damaged message definition, besides READ_ERRORS;
# caught only around the decoder factories, where a NameError or TypeError means the data, not our code.
SCHEMA_ERRORS: tuple[type[BaseException], ...] = READ_ERRORS + (
    InvalidSpecification,  # mcap_ros2: a ros2msg definition that does not parse
    InvalidValue,  # mcap_ros2: a constant or default value that does not fit its type
    NameError,  # mcap_ros2: a field name that is not a valid identifier (rosidl_adapter raises NameError)
    TypeError,  # mcap_ros2: a malformed constant, array size or string bound (rosidl_adapter raises TypeError)
    _genmsg.InvalidMsgSpec, _genmsg.MsgNotFound,  # mcap_ros1: a ros1msg definition that does not parse
    _genmsg.MsgGenerationException,  # mcap_ros1: one it cannot generate a message class from
)


@dataclass(frozen=True)
class TopicStats:
    """What a recording's summary (or one pass over its records) says about one topic, nothing decoded."""

    msgtype: str  # ROS2 spelling (sensor_msgs/msg/Imu), "" where no schema names it; the first one met stays
    count: int  # messages on the topic
    first_ns: int | None  # earliest log time, ns; None while no message time is known
    last_ns: int | None  # latest log time, ns; None while no message time is known

    def merge(self, other: TopicStats) -> TopicStats:
        """Both together (MCAP allows several channels per topic): counts add up, the time span widens."""
        first = min((t for t in (self.first_ns, other.first_ns) if t is not None), default=None)
        last = max((t for t in (self.last_ns, other.last_ns) if t is not None), default=None)
        return TopicStats(self.msgtype, self.count + other.count, first, last)


def add_stats(stats: dict[str, TopicStats], topic: str, new: TopicStats) -> None:
    """Fold `new` into `topic`'s entry of `stats`, starting it if there is none."""
    old = stats.get(topic)
    stats[topic] = new if old is None else old.merge(new)


@dataclass(frozen=True)
class TopicInfo:
    """A topic of an opened recording: its name and its TopicStats, as `Recording.topics` lists them."""

    name: str
    msgtype: str  # ROS2 spelling, sensor_msgs/msg/Imu, whatever the format
    count: int  # messages on the topic
    first_ns: int | None  # earliest log time, ns; None without messages
    last_ns: int | None  # latest log time, ns; None without messages
    skipped: str | None = None  # why its messages are not read (a service's schema, say); None: they are


@dataclass(frozen=True)
class Message:
    """One message of a recording: its topic, type (ROS2 spelling), log time and decoded content."""

    topic: str
    msgtype: str
    log_time_ns: int
    msg: Any  # the decoded message, or a Raw one where `Recording.messages(raw=...)` asked for its topic


class Raw:
    """A message left undecoded: its serialized bytes and their wire format, for a reader of a few fixed fields
    (ingest's 200 Hz IMU) that need not build the whole message; `decode()` gives the message as the reader
    would have. A message that does not decode is what it is to the reader: an MCAP reader skips it with a warning
    (None here), a bag reader stops with a one-line error (raised here)."""

    __slots__ = ("_decode", "_path", "data", "wire")

    def __init__(self, data: bytes | memoryview, wire: str, decode: Callable[[], Any], path: Path):
        self.data, self.wire = data, wire  # wire: "cdr" (ROS2, encapsulation header first) or "ros1"
        self._decode, self._path = decode, path

    def decode(self) -> Any:
        try:
            return self._decode()
        except READ_ERRORS as exc:  # as Recording.messages words what a reader raises
            raise WorkbenchError(f"cannot read messages: {one_line(exc)}", self._path) from exc


def ros2_name(typename: str) -> str:
    """sensor_msgs/Imu -> sensor_msgs/msg/Imu, as every format's types are shown and matched; names already in
    ROS2 spelling (test_msgs/srv/BasicTypes_Event too) pass through."""
    parts = typename.split("/")
    return f"{parts[0]}/msg/{parts[1]}" if len(parts) == 2 and all(parts) else typename


def one_line(exc: BaseException) -> str:
    """An exception as one line of text for a user: its arguments' own words, never a repr of its args tuple
    (rosbags raises ReaderError(*other.args) and writes `{err.args}` into some messages)."""
    if isinstance(exc, KeyError) and len(exc.args) == 1:  # str() of a KeyError is the key's repr
        return f"missing key: {exc.args[0]}"
    parts = [str(a) for a in exc.args] if len(exc.args) > 1 else [str(exc)]
    text = " ".join(_unwrap_args("; ".join(parts)).split()) or type(exc).__name__
    return text if len(text) <= 240 else text[:237] + "..."


def _unwrap_args(text: str) -> str:
    """('Header could not be read from file.',) -> Header could not be read from file."""
    return re.sub(r"""\(\s*(['"])(.*?)\1\s*,\s*\)""", r"\2", text)


# Warnings that mean part of the file is lost or its summary cannot be trusted start with one of these; `inspect`
# exits non-zero for them. Other warnings (no messages, an unreadable sidecar, log time outliers) describe
# what a readable file holds.
DAMAGE_PREFIXES = ("truncated:", "damaged:")


def is_damage(warning: str) -> bool:
    return warning.startswith(DAMAGE_PREFIXES)


class Source(Protocol):
    """Where a Recording's messages come from: one per format."""

    def messages(self, wanted: set[str] | None, raw: Collection[str] = ()) -> Iterator[Message]: ...

    def close(self) -> None: ...


class Recording:
    """An opened recording: summary attributes filled at open, messages decoded on demand.

    Use it with `with` (or call `close()`): a bag keeps its files open until then."""

    def __init__(self, path: Path, format: str, profile: str, storage: str | None, stats: dict[str, TopicStats],
                 metadata: dict[str, dict[str, str]], attachments: dict[str, bytes], warnings: list[str],
                 source: Source, skipped: dict[str, str] | None = None):
        """`skipped`: topic -> why its messages are not read; each is also a warning naming its topic and type."""
        self.path, self.format, self.profile, self.storage = path, format, profile, storage
        skipped = skipped or {}
        self.topics = [TopicInfo(name, ros2_name(s.msgtype), s.count, s.first_ns, s.last_ns, skipped.get(name))
                       for name, s in sorted(stats.items())]
        self.metadata, self.attachments, self.warnings, self._source = metadata, attachments, warnings, source
        self.start_ns = min((t.first_ns for t in self.topics if t.first_ns is not None), default=None)
        self.end_ns = max((t.last_ns for t in self.topics if t.last_ns is not None), default=None)
        self.warnings += [f"skipped {t.name} ({t.msgtype}): {t.skipped}; its messages are not read"
                          for t in self.topics if t.skipped]
        if not any(t.count for t in self.topics):
            self.warnings.append("no messages in this recording")

    def messages(self, topics: Iterable[str] | None = None, raw: Collection[str] = ()) -> Iterator[Message]:
        """Decoded messages in log-time order, of `topics` only if given (unknown names match nothing); those on
        the `raw` topics are left undecoded (`Raw`)."""
        wanted = None if topics is None else ({topics} if isinstance(topics, str) else set(topics))
        try:
            yield from self._source.messages(wanted, frozenset(raw))
        except READ_ERRORS as exc:
            raise WorkbenchError(f"cannot read messages: {one_line(exc)}", self.path) from exc

    def close(self) -> None:
        self._source.close()

    def __enter__(self) -> Recording:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Recording({str(self.path)!r}, {self.format}, {self.profile}, {len(self.topics)} topics)"
