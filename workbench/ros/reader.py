"""Read MCAP (ROS2 or ROS1 profile), ROS1 bags and ROS2 bag folders through one interface,
decoding with each format's own library: mcap + mcap_ros2/mcap_ros1 for MCAP, rosbags for bags.

    with open_recording(path) as rec:
        for m in rec.messages(["/imu"]):
            ...
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..errors import WorkbenchError
from .bag_reader import BAG_MAGIC, SQLITE_MAGIC, open_rosbag2_folder, open_rosbags, read_sidecar
from .mcap_reader import MCAP_MAGIC, open_mcap
from .recording import READ_ERRORS, SCHEMA_ERRORS, Message, Recording, TopicInfo, TopicStats, one_line, ros2_name

__all__ = ["BAG_MAGIC", "MCAP_MAGIC", "READ_ERRORS", "SCHEMA_ERRORS", "SQLITE_MAGIC", "Message", "Recording",
           "TopicInfo", "TopicStats", "field", "open_recording", "ros2_name", "stamp_ns"]


def stamp_ns(t: Any) -> int:
    """Integer nanoseconds of a builtin Time (sec/nanosec), a genpy Time (secs/nsecs) or a Header."""
    t = getattr(t, "stamp", t)
    for sec, nsec in (("sec", "nanosec"), ("secs", "nsecs")):
        if hasattr(t, sec) and hasattr(t, nsec):
            return int(getattr(t, sec)) * 1_000_000_000 + int(getattr(t, nsec))
    raise TypeError(f"not a ROS time or header: {t!r}")


def field(msg: Any, name: str) -> Any:
    """Field `name` of a decoded message matched case-insensitively (ROS1 CameraInfo.K, ROS2 .k); dots nest."""
    for part in name.split("."):
        msg = _field(msg, part)
    return msg


def _field(msg: Any, name: str) -> Any:
    try:
        return getattr(msg, name)
    except AttributeError:
        pass
    # genpy messages use __slots__, rosbags dataclasses, mcap_ros2 SimpleNamespace
    names = [*getattr(type(msg), "__slots__", ()), *getattr(msg, "__dataclass_fields__", {}),
             *getattr(msg, "__dict__", {})]
    for candidate in names:
        if candidate.lower() == name.lower():
            return getattr(msg, candidate)
    raise AttributeError(f"{type(msg).__name__} has no field {name!r}; it has {', '.join(names)}")


def open_recording(path: str | Path, verify: bool = True) -> Recording:
    """Open an MCAP file, a ROS1 .bag or a ROS2 bag folder for reading.

    The Recording is a context manager: `with open_recording(path) as rec: ...`.

    Args:
        path: the recording: an `.mcap` file (ROS2 or ROS1 profile), a `.bag` file or a ROS2 bag folder.
        verify: False: an indexed MCAP's chunks are not decompressed at open (see open_mcap); reading its messages
            still checks each chunk it reads.

    Returns:
        The open recording: its topics, time span, metadata and messages.

    Raises:
        WorkbenchError: for anything that is not a recording, or a file too damaged to read (one line, naming it).
    """
    path = Path(path)
    try:
        return _open(path, verify)
    except READ_ERRORS as exc:  # a library's complaint about the user's file, worded as one line
        raise WorkbenchError(f"cannot read recording: {one_line(exc)}", path) from exc


def _open(path: Path, verify: bool) -> Recording:
    if path.name == "metadata.yaml" and path.is_file():
        path = path.parent
    if not path.exists():
        raise WorkbenchError("no such file or directory", path)
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise WorkbenchError("a directory without metadata.yaml, so not a ROS2 bag folder", path)
        return open_rosbag2_folder(path)
    if path.stat().st_size == 0:
        raise WorkbenchError("empty file, not a recording", path)
    with open(path, "rb") as f:
        head = f.read(16)
    if head.startswith(MCAP_MAGIC):
        return open_mcap(path, verify)
    if head.startswith(BAG_MAGIC):
        if path.suffix != ".bag":  # AnyReader picks the ROS1 reader by suffix alone
            raise WorkbenchError("a ROS1 bag, but it is only read with a .bag suffix; rename it", path)
        return open_rosbags(path, "bag", None, read_sidecar(path))
    if head.startswith(SQLITE_MAGIC) and path.suffix == ".db3":
        return open_rosbags(path, "ros2-bag", "sqlite3", ({}, {}, []))
    raise WorkbenchError("not an MCAP file or ROS bag", path)
