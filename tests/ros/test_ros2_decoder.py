"""MCAP ROS2 messages decoded by rosbags: the values mcap_ros2 decodes, under every spelling of a definition that ROS2
takes (a type named without /msg/, CRLF line ends: those rosbags' grammar refuses are decoded by mcap_ros2)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter

from workbench.ros.build import build, stamp
from workbench.ros.reader import open_recording
from workbench.ros.typestore import typestore

from .test_reader import MS, T0


def _imu_log(path: Path, name: str, text: str) -> Path:
    store = typestore(2)
    with open(path, "wb") as f:
        writer = McapWriter(f, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="test")
        channel = writer.register_channel("/imu", "cdr", writer.register_schema(name, "ros2msg", text.encode()))
        for i in range(5):
            t = T0 + i * 5 * MS
            msg = build(store, "sensor_msgs/msg/Imu", {"header": {"stamp": stamp(t), "frame_id": "imu"},
                                                       "linear_acceleration": {"x": 0.5 * i, "z": 9.81}})
            writer.add_message(channel, log_time=t, publish_time=t,
                               data=bytes(store.serialize_cdr(msg, "sensor_msgs/msg/Imu")))
        writer.finish()
    return path


@pytest.mark.parametrize("name, crlf", [("sensor_msgs/msg/Imu", False), ("sensor_msgs/Imu", False),
                                        ("sensor_msgs/msg/Imu", True)])
def test_every_spelling_ros2_takes_decodes_to_the_same_values(tmp_path, name, crlf):
    text, _ = typestore(2).generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)
    path = _imu_log(tmp_path / "imu.mcap", name, text.replace("\n", "\r\n") if crlf else text)
    with open_recording(path) as rec:
        got = list(rec.messages())
        assert rec.warnings == []
    assert [m.msgtype for m in got] == ["sensor_msgs/msg/Imu"] * 5
    assert [m.msg.linear_acceleration.x for m in got] == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert all(m.msg.linear_acceleration.z == 9.81 and m.msg.header.frame_id == "imu" for m in got)
    assert [m.msg.header.stamp.nanosec for m in got] == [(T0 + i * 5 * MS) % 10**9 for i in range(5)]
