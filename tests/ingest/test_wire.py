"""The IMU's fields and the camera frames' stamps, frame ids and image bytes read from their bytes: the values every
decoder gives, on every message of the sample logs (CDR and ROS1, rosbags and genpy); None for anything but the
plain standard layout; and a log whose Imu is defined otherwise (same size, fields in another order) is decoded,
not misread."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from workbench.ingest.wire import FrameReader, ImuReader, compressed_image_fields, imu_fields
from workbench.ros.reader import open_recording, stamp_ns

ROOT = Path(__file__).resolve().parents[2]
LOGS = sorted(p for p in (ROOT / "recordings").iterdir() if p.suffix in (".mcap", ".bag") and "spot_ros2" not in p.name)


def _decoded(full) -> tuple[int, float, float, float]:
    w, a = full.angular_velocity, full.linear_acceleration
    return stamp_ns(full.header), w.x, w.y, a.z


def _imu(rec) -> str:
    return next(t.name for t in rec.topics if t.msgtype == "sensor_msgs/msg/Imu")


@pytest.mark.parametrize("log", LOGS, ids=lambda p: p.name)
def test_every_sample_imu_message_reads_as_decoded(log):
    with open_recording(log) as rec:
        raw = list(rec.messages([_imu(rec)], raw=[_imu(rec)]))
        assert len(raw) > 2000
        assert all(imu_fields(m.msg.data, m.msg.wire) == _decoded(m.msg.decode()) for m in raw)


IMU, FRAME = "sensor_msgs/msg/Imu", "sensor_msgs/msg/CompressedImage"


def _one(log: str, msgtype: str) -> tuple[bytes, str]:
    with open_recording(ROOT / "recordings" / log) as rec:
        topic = next(t.name for t in rec.topics if t.msgtype == msgtype)
        m = next(iter(rec.messages([topic], raw=[topic])))
        return bytes(m.msg.data), m.msg.wire


# each reader of bytes, the type it reads, and how many bytes may follow its last field (CDR pads a message to 4
# bytes; the IMU's reader takes none, and leaves a padded message to the decoder)
READERS = [(imu_fields, IMU, 0), (compressed_image_fields, FRAME, 3)]


@pytest.mark.parametrize(("fields", "msgtype", "padding"), READERS, ids=["imu", "frame"])
def test_anything_but_the_plain_layout_is_left_to_the_decoder(fields, msgtype, padding):
    cdr, wire = _one("concrete_day.mcap", msgtype)
    assert wire == "cdr" and fields(cdr, "cdr") is not None and fields(cdr + b"\x00" * padding, "cdr") is not None
    n = struct.unpack_from("<I", cdr, 12)[0]  # frame id length, its NUL included
    for bad in (b"\x00\x00" + cdr[2:],  # big-endian CDR
                cdr + b"\x00" * (padding + 1),  # a byte after the last field (or its padding)
                cdr[:-1],  # cut short
                cdr[:16 + n - 1] + b"x" + cdr[16 + n:],  # no NUL after the frame id
                cdr[:16] + b"\xff" + cdr[17:]):  # a frame id that is not UTF-8
        assert fields(bad, "cdr") is None
    assert fields(cdr, "xml") is None
    ros1, wire = _one("grass_day.bag", msgtype)
    assert wire == "ros1" and fields(ros1, "ros1") is not None
    late = ros1[:4] + struct.pack("<I", 2**31) + ros1[8:]  # a stamp rosbags and genpy read differently
    for bad in (late, ros1 + b"\x00", ros1[:-1]):
        assert fields(bad, "ros1") is None


# sensor_msgs/Imu of the standard size, its vectors swapped: imu_fields reads it, wrongly, as the standard one
SWAPPED = """std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
"""


def test_a_log_whose_imu_is_defined_otherwise_is_decoded(tmp_path):
    humble, store = get_typestore(Stores.ROS2_HUMBLE), get_typestore(Stores.EMPTY)
    store.register({name: humble.fielddefs[name] for name in ("std_msgs/msg/Header", "builtin_interfaces/msg/Time",
                                                               "geometry_msgs/msg/Quaternion",
                                                               "geometry_msgs/msg/Vector3")})
    store.register(get_types_from_msg(SWAPPED, "sensor_msgs/msg/Imu"))
    text, _ = store.generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)  # with its dependencies, as logs have it
    cls, vec = store.types["sensor_msgs/msg/Imu"], store.types["geometry_msgs/msg/Vector3"]
    header, quat = store.types["std_msgs/msg/Header"], store.types["geometry_msgs/msg/Quaternion"]
    time, cov = store.types["builtin_interfaces/msg/Time"], [0.0] * 9
    path = tmp_path / "swapped.mcap"
    with open(path, "wb") as f:
        writer = McapWriter(f, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="test")
        channel = writer.register_channel("/imu", "cdr", writer.register_schema("sensor_msgs/msg/Imu", "ros2msg", text.encode()))
        for i in range(4):
            msg = cls(header(time(1_700_000_000, i), "imu"), quat(0.0, 0.0, 0.0, 1.0), np.array(cov),
                      vec(0.1 * i, 0.2, 9.81), np.array(cov), vec(1.0, 2.0 + i, 3.0), np.array(cov))
            writer.add_message(channel, log_time=i + 1, publish_time=i + 1,
                               data=bytes(store.serialize_cdr(msg, "sensor_msgs/msg/Imu")))
        writer.finish()
    with open_recording(path) as rec:
        raw = [m.msg for m in rec.messages(["/imu"], raw=["/imu"])]
    assert imu_fields(raw[0].data, "cdr") is not None  # the bytes alone cannot tell
    read = ImuReader()
    got = [read(m) for m in raw]
    assert read.direct is False
    assert got == [(1_700_000_000_000_000_000 + i, 1.0, 2.0 + i, 9.81) for i in range(4)]


def _camera(rec) -> str:
    return next(t.name for t in rec.topics if t.msgtype == FRAME)


@pytest.mark.parametrize("log", LOGS, ids=lambda p: p.name)
def test_every_sample_camera_frame_reads_as_decoded(log):
    with open_recording(log) as rec:  # a bag decodes only while open
        raw = list(rec.messages([_camera(rec)], raw=[_camera(rec)]))
        full = [m.msg.decode() for m in raw]
        read = FrameReader()
        stamps = [read(m.msg)[0] for m in raw]
    assert len(raw) > 100 and read.direct
    assert stamps == [stamp_ns(f.header) for f in full]
    for m, f in zip(raw, full):
        stamp, frame_id, data = compressed_image_fields(m.msg.data, m.msg.wire)
        assert (stamp, frame_id) == (stamp_ns(f.header), f.header.frame_id) and frame_id
        assert bytes(data) == bytes(f.data) and len(data) > 1000
