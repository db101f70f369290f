"""The fields ingest uses of its two most frequent kinds of message, read straight from their serialized bytes: the
200 Hz IMU is most of a log's messages, and building each whole message (a header, quaternion, three vectors and
three covariance arrays as objects) cost more than the rest of reading it; a camera frame is read twice (its stamp
in the first pass, its pixels in the second), and building the message copies its image bytes each time.

Only a message of exactly the standard layout is read here, and only where every decoder the readers use would
give the very same values (and would decode it at all: what they refuse is decoded, and refused, as before):
little-endian CDR or ROS1, text that is valid UTF-8 (and, in CDR, ends in its NUL), no byte after the last field
(a CDR CompressedImage: no more than its up to 3 bytes of padding to 4), and (ROS1) a stamp that is the same read
signed or unsigned. Anything else returns None, and the caller decodes the message as before. That the log's
definition of the type is the standard one is checked on the first message (`ImuReader`, `FrameReader`): both ways
must agree, else every message of the log is decoded."""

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


class _Checked:
    """The fields of each message of one recording's topic (given undecoded: `Raw`), from its bytes where `_fields`
    reads them and the first message read both ways agreed, else decoded; None for a message that does not decode
    (its reader has a warning for it)."""

    def __init__(self) -> None:
        self.direct: bool | None = None  # whether the bytes are read directly (None: not known yet)

    def __call__(self, msg: Any) -> Any:
        if not isinstance(msg, Raw):  # a reader that decoded it anyway
            return self._decoded(msg)
        fields = self._fields(msg.data, msg.wire) if self.direct is not False else None
        if fields is not None and self.direct:
            return fields
        if (full := msg.decode()) is None:
            return None
        decoded = self._decoded(full)
        if fields is not None:  # the first message read both ways: is the log's type the standard one?
            self.direct = self._same(fields, decoded)
        return decoded

    @staticmethod
    def _fields(data: bytes | memoryview, wire: str) -> Any:
        raise NotImplementedError

    @staticmethod
    def _decoded(full: Any) -> Any:
        raise NotImplementedError

    @staticmethod
    def _same(a: Any, b: Any) -> bool:
        return bool(a == b)


class ImuReader(_Checked):
    """(stamp ns, angular velocity x, y, linear acceleration z) of each IMU message."""

    _fields = staticmethod(imu_fields)

    @staticmethod
    def _decoded(full: Any) -> tuple[int, float, float, float]:
        w, a = full.angular_velocity, full.linear_acceleration
        return stamp_ns(full.header), w.x, w.y, a.z


_U32 = struct.Struct("<I")


def compressed_image_fields(data: bytes | memoryview, wire: str) -> tuple[int, str, memoryview] | None:
    """(header stamp in ns, frame id, the image's bytes: a view, not a copy) of a serialized
    sensor_msgs/CompressedImage, or None where the message is not of the plain standard layout (see the module's
    docstring)."""
    view = memoryview(data)
    try:
        if wire == "cdr":
            if bytes(view[:2]) != _CDR_LE:
                return None
            sec, nsec, n = _CDR_STAMP.unpack_from(view, 4)
            base, pos, nul = 4, 8, 1  # CDR aligns from the end of the encapsulation header; strings end in NUL
        elif wire == "ros1":
            _, sec, nsec, n = _ROS1_STAMP.unpack_from(view, 0)
            if sec >= 2**31:  # rosbags reads secs as int32, genpy as uint32: only where both agree
                return None
            base, pos, nul = 0, 12, 0
        else:
            return None
        texts = []  # the header's frame id, then the format; `pos`: where the text's length is, from `base`
        for k in range(2):
            if k:
                n = _U32.unpack_from(view, base + pos)[0]
            start, end = base + pos + 4, base + pos + 4 + n
            if n < nul or end > len(view) or (nul and view[end - 1] != 0):
                return None
            texts.append(bytes(view[start:end - nul]).decode())
            pos = (pos + 4 + n + 3) & ~3 if nul else pos + 4 + n  # CDR: the next length aligns to 4
        size = _U32.unpack_from(view, base + pos)[0]
        start = base + pos + 4
        end = start + size
        pad = len(view) - end  # CDR may pad a message to 4 bytes; ROS1 has no padding
        if not (0 <= pad <= (3 if nul else 0)):
            return None
    except (struct.error, UnicodeDecodeError, IndexError):
        return None
    return sec * 1_000_000_000 + nsec, texts[0], view[start:end]


class FrameReader(_Checked):
    """(stamp ns, frame id, image bytes) of each CompressedImage message."""

    _fields = staticmethod(compressed_image_fields)

    @staticmethod
    def _decoded(full: Any) -> tuple[int, str, Any]:
        return stamp_ns(full.header), str(full.header.frame_id), full.data

    @staticmethod
    def _same(a: Any, b: Any) -> bool:
        return a[:2] == b[:2] and bytes(a[2]) == bytes(b[2])
