"""A recording with a service (or an action, or a definition that does not parse) on one channel: that channel is
listed with the reason and skipped, the rest is read. The bags are written with rosbags' own rosbag2 writer, as
rosbag2 records a service: the `.srv` text is the definition of the `/…/_service_event` channel (rosbag2's
`bag_with_topics_and_service_events` is the real one)."""

from __future__ import annotations

from pathlib import Path

import pytest
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

from workbench.ros.inspect import format_inspect, inspect_recording
from workbench.ros.reader import open_recording

SRV = "bool bool_value\nbyte byte_value\n---\nbool bool_value\nbyte byte_value\n"
ACTION = "int32 order\n---\nint32[] sequence\n---\nint32[] partial_sequence\n"
T0 = 1_700_000_000_000_000_000
STORE = get_typestore(Stores.ROS2_HUMBLE)
SKIPPED = {"service": ("/test_service/_service_event", "test_msgs/srv/BasicTypes_Event", SRV,
                       "service event schema"),
           "action": ("/fibonacci/_action/feedback", "example_interfaces/action/Fibonacci_FeedbackMessage", ACTION,
                      "action schema"),
           "broken": ("/broken", "test_msgs/msg/Broken", "float64 1x\n", "its definition does not parse")}


def write_bag(path: Path, storage: StoragePlugin, kind: str = "service") -> Path:
    topic, msgtype, text, _ = SKIPPED[kind]
    String = STORE.types["std_msgs/msg/String"]
    with Writer(path, version=9, storage_plugin=storage) as w:
        chatter = w.add_connection("/chatter", "std_msgs/msg/String", typestore=STORE)
        other = w.add_connection(topic, msgtype, msgdef=text, rihs01="RIHS01_" + "0" * 64)
        for i in range(3):
            data = STORE.serialize_cdr(String(data=f"hello {i}"), "std_msgs/msg/String")
            w.write(chatter, T0 + i * 100_000_000, data)
        w.write(other, T0 + 50_000_000, bytes(12))
    return path


STORAGES = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


@pytest.mark.parametrize("storage", STORAGES)
@pytest.mark.parametrize("kind", SKIPPED)
def test_a_bag_folder_with_a_service_reads_the_other_topics(tmp_path, storage, kind):
    topic, msgtype, _, reason = SKIPPED[kind]
    bag = write_bag(tmp_path / "bag", STORAGES[storage], kind)
    with open_recording(bag) as rec:
        assert [(t.name, t.msgtype, t.count, t.skipped is not None) for t in rec.topics] == sorted(
            [("/chatter", "std_msgs/msg/String", 3, False), (topic, msgtype, 1, True)])
        assert next(t.skipped for t in rec.topics if t.name == topic).startswith(reason)
        assert [(m.topic, m.log_time_ns, m.msg.data) for m in rec.messages()] == [
            ("/chatter", T0 + i * 100_000_000, f"hello {i}") for i in range(3)]
        assert list(rec.messages([topic])) == []
        assert rec.warnings[0].startswith(f"skipped {topic} ({msgtype}): {reason}")


def test_inspect_lists_the_skipped_channel_with_its_reason(tmp_path):
    bag = write_bag(tmp_path / "bag_with_topics_and_service_events", StoragePlugin.MCAP)
    text = format_inspect(inspect_recording(bag))
    assert "  /test_service/_service_event  test_msgs/srv/BasicTypes_Event      1         -  0.000 s  " \
           "skipped: service event schema" in text.splitlines()
    assert ("warning:     skipped /test_service/_service_event (test_msgs/srv/BasicTypes_Event): service event "
            "schema; its messages are not read") in text.splitlines()
    info = inspect_recording(bag)
    assert [t["skipped"] for t in info["topics"]] == [None, "service event schema"]


def test_the_mcap_alone_skips_its_service_channel(tmp_path):
    bag = write_bag(tmp_path / "bag", StoragePlugin.MCAP)
    with open_recording(bag / "bag.mcap") as rec:
        assert [(t.name, t.skipped) for t in rec.topics] == [("/chatter", None), ("/test_service/_service_event",
                                                                                   "service event schema")]
        assert [m.msg.data for m in rec.messages()] == ["hello 0", "hello 1", "hello 2"]


def test_a_definition_that_does_not_match_its_hash_skips_that_channel_only(tmp_path):
    String = STORE.types["std_msgs/msg/String"]
    with Writer(tmp_path / "bag", version=9, storage_plugin=StoragePlugin.SQLITE3) as w:
        good = w.add_connection("/chatter", "std_msgs/msg/String", typestore=STORE)
        odd = w.add_connection("/odd", "std_msgs/msg/Header", msgdef=STORE.generate_msgdef("std_msgs/msg/Header")[0],
                               rihs01="RIHS01_" + "0" * 64)
        w.write(good, T0, STORE.serialize_cdr(String(data="hello"), "std_msgs/msg/String"))
        w.write(odd, T0 + 1, bytes(12))
    with open_recording(tmp_path / "bag") as rec:
        assert [(t.name, t.skipped) for t in rec.topics] == [
            ("/chatter", None), ("/odd", "its definition does not match its hash")]
        assert [m.msg.data for m in rec.messages()] == ["hello"]


# A ros2msg field name that is not an identifier: mcap_ros2's parser raises NameError for it, which is the data's
# fault here, not the code's; the others are a bad string bound, a bad constant, a type nobody defines.
@pytest.mark.parametrize("schema_text", ["float64 1x\n", "string<=3x name\n", "int32 A=one\n", "pkg/msg/Nope x\n"])
@pytest.mark.parametrize("whole", [True, False], ids=["indexed", "scanned"])
def test_a_standalone_mcap_skips_a_channel_whose_definition_does_not_parse(tmp_path, schema_text, whole):
    """One `.mcap` file, not a bag folder: the broken channel is listed with the reason at open (from the summary,
    or from a pass over the records of a file cut short), and the other channel is read."""
    path = tmp_path / "bad_schema.mcap"
    String = STORE.types["std_msgs/msg/String"]
    with open(path, "wb") as f:
        writer = McapWriter(f, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="test")
        bad = writer.register_channel("/imu", "cdr", writer.register_schema("sensor_msgs/msg/Imu", "ros2msg",
                                                                             schema_text.encode()))
        good = writer.register_channel("/chatter", "cdr", writer.register_schema(
            "std_msgs/msg/String", "ros2msg", STORE.generate_msgdef("std_msgs/msg/String")[0].encode()))
        writer.add_message(bad, log_time=T0, publish_time=T0, data=bytes(48))
        for i in range(3):
            data = bytes(STORE.serialize_cdr(String(data=f"hello {i}"), "std_msgs/msg/String"))
            writer.add_message(good, log_time=T0 + i * 100_000_000, publish_time=T0, data=data)
        writer.finish()
    if not whole:  # its summary and end magic cut off: opening scans the records
        path.write_bytes(path.read_bytes()[:-200])
    with open_recording(path) as rec:
        assert [(t.name, t.count) for t in rec.topics] == [("/chatter", 3), ("/imu", 1)]
        why = next(t.skipped for t in rec.topics if t.name == "/imu")
        assert why is not None and why.startswith("its definition does not parse (") and "\n" not in why
        assert next(t.skipped for t in rec.topics if t.name == "/chatter") is None
        assert [(m.topic, m.msg.data) for m in rec.messages()] == [("/chatter", f"hello {i}") for i in range(3)]
        assert f"skipped /imu (sensor_msgs/msg/Imu): {why}; its messages are not read" in rec.warnings
    info = inspect_recording(path)
    assert [(t["name"], t["count"], t["skipped"]) for t in info["topics"]] == [("/chatter", 3, None), ("/imu", 1, why)]
