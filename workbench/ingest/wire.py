"""The IMU fields ingest uses, read straight from a sensor_msgs/Imu message's serialized bytes: the 200 Hz IMU is
most of a log's messages, and building each whole message (a header, quaternion, three vectors and three
covariance arrays as objects) cost more than the rest of reading it.

Only a message of exactly the standard layout is read here, and only where every decoder the readers use would
give the very same values: little-endian CDR or ROS1, a frame id that is valid UTF-8 (and, in CDR, ends in its
NUL), no byte after the last covariance, and (ROS1) a stamp that is the same read signed or unsigned. Anything
else returns None, and the caller decodes the message as before. That the log's definition of the type is the
standard one is checked on the first message (`ImuReader`): both ways must agree, else every message of the log
is decoded."""

from __future__ import annotations

import struct
from typing import Any

from ..ros.reader import stamp_ns
from ..ros.recording import Raw

_CDR_STAMP = struct.Struct("<iII")  # sec, nanosec, frame_id length (with its NUL)
_ROS1_STAMP = struct.Struct("<IIII")  # seq, secs, nsecs, frame_id length
_F64 = struct.Struct("<d")
_BODY = 37 * 8  # orientation (4), its covariance (9), angular velocity (3), covariance, linear acceleration (3), cov.
_ANGULAR = 13 * 8  # where angular_velocity starts in the body
_LINEAR_Z = 25 * 8 + 16  # where linear_acceleration.z is
_CDR_LE = b"\x00\x01"  # CDR encapsulation: plain CDR, little endian


def imu_fields(data: bytes | memoryview, wire: str) -> tuple[int, float, float, float] | None:
    """(header stamp in ns, angular velocity x, y, linear acceleration z) of a serialized sensor_msgs/Imu, or None
    where the message is not of the plain standard layout (see the module's docstring)."""
    try:
        if wire == "cdr":
            if bytes(data[:2]) != _CDR_LE:
                return None
            sec, nsec, n = _CDR_STAMP.unpack_from(data, 4)
            text = 16  # the frame id's first byte: 4 (encapsulation) + 12
            if n < 1 or data[text + n - 1] != 0:
                return None
            body = 4 + ((12 + n + 7) & ~7)  # float64s align to 8 from the end of the encapsulation header
            name = bytes(data[text:text + n - 1])
        elif wire == "ros1":
            _, sec, nsec, n = _ROS1_STAMP.unpack_from(data, 0)
            if sec >= 2**31:  # rosbags reads secs as int32, genpy as uint32: only where both agree
                return None
            text = body = 16
            body += n
            name = bytes(data[text:text + n])
        else:
            return None
        if len(data) != body + _BODY:
            return None
        name.decode()  # what the decoders refuse (rosbags) or replace (genpy) is not read here
        wx, wy = _F64.unpack_from(data, body + _ANGULAR)[0], _F64.unpack_from(data, body + _ANGULAR + 8)[0]
        az = _F64.unpack_from(data, body + _LINEAR_Z)[0]
    except (struct.error, UnicodeDecodeError, IndexError):
        return None
    return sec * 1_000_000_000 + nsec, wx, wy, az


class ImuReader:
    """The IMU fields of each message of one recording's IMU topic (given undecoded: `Raw`), from its bytes where
    `imu_fields` reads them and the first message read both ways agreed, else decoded; None for a message that
    does not decode (its reader has a warning for it)."""

    def __init__(self) -> None:
        self.direct: bool | None = None  # whether the bytes are read directly (None: not known yet)

    def __call__(self, msg: Any) -> tuple[int, float, float, float] | None:
        if not isinstance(msg, Raw):  # a reader that decoded it anyway
            return _decoded(msg)
        fields = imu_fields(msg.data, msg.wire) if self.direct is not False else None
        if fields is not None and self.direct:
            return fields
        if (full := msg.decode()) is None:
            return None
        decoded = _decoded(full)
        if fields is not None:  # the first message read both ways: is the log's Imu the standard one?
            self.direct = fields == decoded
        return decoded


def _decoded(full: Any) -> tuple[int, float, float, float]:
    w, a = full.angular_velocity, full.linear_acceleration
    return stamp_ns(full.header), w.x, w.y, a.z

