"""Write a recording as MCAP (ROS2 CDR or ROS1 profile) or a ROS1 bag, atomically, with message definitions embedded."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Writer as Bag1Writer

from ..files import install, partial_path, remove, write_error, writing
from .build import build
from .typestore import typestore

FORMATS = ("mcap", "mcap-ros1", "bag")
# MCAP chunk size before compression, bytes: what `ros2 bag record` writes (rosbag2's MCAP storage keeps the mcap
# C++ writer's default, itself ROS1 rosbag's chunk threshold), so that a truncated log keeps all but its last
# chunk, a couple of seconds of a camera log.
CHUNK_BYTES = 768 * 1024
SIDECAR_SUFFIX = ".workbench.json"  # bags have no metadata records, so metadata travels beside them


@dataclass(frozen=True)
class Attachment:
    name: str
    media_type: str
    data: bytes


def ros1_name(typename: str) -> str:
    """ROS1 spelling of a ROS2-style type name: sensor_msgs/msg/Imu -> sensor_msgs/Imu."""
    pkg, _, name = typename.split("/")
    return f"{pkg}/{name}"


def sidecar_path(path: Path) -> Path:
    return path.with_name(path.name + SIDECAR_SUFFIX)


class RecordingWriter:
    """Append messages given as plain nested values; `close()` renames the finished file into place.

    If the writer is left through an exception nothing is left at `path`.
    """

    def __init__(self, path: str | os.PathLike, fmt: str = "mcap", latched: tuple[str, ...] = ("/tf_static",),
                 spot_msgs: str = "spot_ros"):
        if fmt not in FORMATS:
            raise ValueError(f"unknown format {fmt!r}; choose one of {', '.join(FORMATS)}")
        self.path = Path(path)
        self.fmt = fmt
        self.ros_version = 2 if fmt == "mcap" else 1
        self.store = typestore(self.ros_version, spot_msgs)  # spot_msgs: which driver's definitions
        self._latched = latched
        self._tmp = partial_path(self.path)  # the recording is built here and installed at `path` by close()
        self._side_tmp = partial_path(sidecar_path(self.path))  # and a bag's sidecar here
        for tmp in (self._tmp, self._side_tmp):
            remove(tmp)
        self._channels: dict[str, tuple[Any, str]] = {}
        self._metadata: dict[str, dict[str, str]] = {}
        self._attachments: list[Attachment] = []
        try:  # a Ctrl-C or SIGTERM here, before `with` has the writer, must not leave the partial file behind
            with writing(self.path, self._side_tmp):
                self._start()
        except BaseException:
            if fmt != "bag" and hasattr(self, "_stream"):
                self._close_quietly(self._stream)
            self._remove_partials()
            raise

    def _start(self) -> None:
        if self.fmt == "bag":
            self._bag = Bag1Writer(self._tmp)
            self._bag.open()
        else:
            self._stream = open(self._tmp, "wb")
            self._mcap = McapWriter(self._stream, compression=CompressionType.ZSTD, chunk_size=CHUNK_BYTES)
            self._mcap.start(profile="ros2" if self.fmt == "mcap" else "ros1", library="workbench")

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        self._metadata[name] = {k: str(v) for k, v in data.items()}

    def add_attachment(self, attachment: Attachment) -> None:
        self._attachments.append(attachment)

    def write(self, topic: str, typename: str, log_time_ns: int, value: dict[str, Any]) -> None:
        """Write one message; `typename` in ROS2 spelling (pkg/msg/Name), whatever the format."""
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._channels[topic] = (self._open_channel(topic, typename), typename)
        elif channel[1] != typename:
            raise ValueError(f"topic {topic} already carries {channel[1]}, not {typename}")
        msg = build(self.store, typename, value)
        if self.ros_version == 2:
            data = bytes(self.store.serialize_cdr(msg, typename))
        else:
            data = bytes(self.store.serialize_ros1(msg, typename))
        try:
            if self.fmt == "bag":
                self._bag.write(channel[0], log_time_ns, data)
            else:
                self._mcap.add_message(channel[0], log_time=log_time_ns, publish_time=log_time_ns, data=data)
        except OSError as e:  # a full disk, a quota: one line naming the recording
            raise write_error(e, self.path) from None

    def _open_channel(self, topic: str, typename: str) -> Any:
        if self.fmt == "bag":
            return self._bag.add_connection(
                topic, typename, typestore=self.store, latching=1 if topic in self._latched else None
            )
        msgdef, _md5 = self.store.generate_msgdef(typename, ros_version=self.ros_version)
        if self.fmt == "mcap":
            schema = self._mcap.register_schema(typename, "ros2msg", msgdef.encode())
            return self._mcap.register_channel(topic, "cdr", schema, metadata={})
        schema = self._mcap.register_schema(ros1_name(typename), "ros1msg", msgdef.encode())
        meta = {"md5sum": _md5, "latching": "1"} if topic in self._latched else {"md5sum": _md5}
        return self._mcap.register_channel(topic, "ros1", schema, metadata=meta)

    def close(self) -> Path:
        """Finish the file and install it at `path` (a bag's sidecar first); a failure removes the partial files."""
        try:
            with writing(self.path, self._side_tmp, sidecar_path(self.path)):
                if self.fmt == "bag":
                    self._bag.close()
                    self._side_tmp.write_text(json.dumps(self._sidecar(), indent=1, sort_keys=True))
                    install(self._side_tmp, sidecar_path(self.path))
                else:
                    for name, data in self._metadata.items():
                        self._mcap.add_metadata(name, data)
                    for att in self._attachments:
                        self._mcap.add_attachment(0, 0, att.name, att.media_type, att.data)
                    self._mcap.finish()
                    self._stream.close()
                install(self._tmp, self.path)
        except BaseException:
            if self.fmt != "bag":
                self._close_quietly(self._stream)
            raise
        finally:
            self._remove_partials()
        return self.path

    def _sidecar(self) -> dict[str, Any]:
        import base64

        return {
            "metadata": self._metadata,
            "attachments": [
                {"name": a.name, "media_type": a.media_type, "base64": base64.b64encode(a.data).decode()}
                for a in self._attachments
            ],
        }

    def abort(self) -> None:
        """Give up: close what is open and remove the partial files, leaving nothing at `path`."""
        try:
            self._close_quietly(self._bag if self.fmt == "bag" else self._stream)
        finally:
            self._remove_partials()

    @staticmethod
    def _close_quietly(f: Any) -> None:
        """Close a file given up on: what it still held cannot reach a full disk, and it is deleted anyway."""
        try:
            f.close()
        except OSError:
            pass

    def _remove_partials(self) -> None:
        for tmp in (self._tmp, self._side_tmp):
            remove(tmp)

    def __enter__(self) -> RecordingWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()
