"""The reader gives the same topics, values and metadata for every format, and one-line errors for bad input."""

from __future__ import annotations

import os
import shutil
import sqlite3
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Bag2Writer

from workbench.errors import WorkbenchError
from workbench.ros.build import build, stamp
from workbench.ros.reader import Message, TopicInfo, field, open_recording, stamp_ns
from workbench.ros.typestore import typestore
from workbench.ros.writer import Attachment, RecordingWriter, sidecar_path

T0 = 1_700_000_000_000_000_000  # 2023-11-14T22:13:20Z
MS = 1_000_000
K = [552.0, 0.0, 320.5, 0.0, 553.0, 240.5, 0.0, 0.0, 1.0]
D = [0.01, -0.02, 0.0, 0.0, 0.003]
JOINTS = ["fl.hx", "fl.hy", "fl.kn"]
METADATA = {"robot": {"name": "spot-01", "site": "ahg"}, "run": {"terrain": "grass", "operator": "kb"}}
ATTACHMENTS = {"calib.yaml": b"fx: 552.0\nfy: 553.0\n", "notes.bin": bytes(range(256))}

FILE_FORMATS = ("mcap", "mcap-ros1", "bag")
ALL_FORMATS = FILE_FORMATS + ("ros2-sqlite3", "ros2-mcap")


def payload(i: int) -> bytes:
    return b"\xff\xd8" + bytes([i]) * 40 + b"\xff\xd9"


def sample() -> list[tuple[str, str, int, dict]]:
    """(topic, type, log time, value), written topic by topic, so not in log-time order."""
    out = []
    for i in range(20):  # 200 Hz
        t = T0 + i * 5 * MS
        out.append(("/imu", "sensor_msgs/msg/Imu", t, {
            "header": {"stamp": stamp(t - 1000), "frame_id": "body"},
            "linear_acceleration": {"z": 9.81 + 0.01 * i}, "angular_velocity": {"x": 0.1 * i},
            "orientation": {"w": 1.0}}))
    for i in range(10):
        t = T0 + i * 10 * MS + 1 * MS
        out.append(("/joint_states", "sensor_msgs/msg/JointState", t, {
            "header": {"stamp": stamp(t)}, "name": JOINTS, "position": [i, 2 * i, 3 * i]}))
    for i in range(4):
        t = T0 + i * 50 * MS + 2 * MS
        out.append(("/camera/image/compressed", "sensor_msgs/msg/CompressedImage", t, {
            "header": {"stamp": stamp(t), "frame_id": "camera"}, "format": "jpeg",
            "data": np.frombuffer(payload(i), np.uint8)}))
    for i in range(2):
        t = T0 + i * 100 * MS + 3 * MS
        out.append(("/camera/camera_info", "sensor_msgs/msg/CameraInfo", t, {
            "header": {"stamp": stamp(t)}, "width": 640, "height": 480, "distortion_model": "plumb_bob",
            "k": K, "d": D}))
    for i in range(10):
        t = T0 + i * 10 * MS + 4 * MS
        out.append(("/feet", "spot_msgs/msg/FootStateArray", t, {"states": [
            {"foot_position_rt_body": {"x": 0.3, "z": -0.5 - 0.01 * foot}, "contact": 1 if foot != i % 4 else 2,
             "terrain": {"ground_mu_est": 0.8, "frame_name": "odom",
                         "visual_surface_ground_penetration_mean": 0.01 * i}} for foot in range(4)]}))
    for i in range(5):
        t = T0 + i * 40 * MS + 6 * MS
        out.append(("/tf", "tf2_msgs/msg/TFMessage", t, {"transforms": [{
            "header": {"stamp": stamp(t), "frame_id": "odom"}, "child_frame_id": "body",
            "transform": {"translation": {"x": 0.1 * i}, "rotation": {"w": 1.0}}}]}))
    out.append(("/tf_static", "tf2_msgs/msg/TFMessage", T0 + 7 * MS, {"transforms": [{
        "header": {"stamp": stamp(T0), "frame_id": "body"}, "child_frame_id": "camera",
        "transform": {"translation": {"x": 0.34, "z": 0.733}, "rotation": {"w": 1.0}}}]}))
    return out


def expected_topics() -> list[TopicInfo]:
    by_topic: dict[str, list] = {}
    for topic, typename, t, _ in sample():
        by_topic.setdefault(topic, [typename, []])[1].append(t)
    return [TopicInfo(name, typename, len(ts), min(ts), max(ts)) for name, (typename, ts) in sorted(by_topic.items())]


def write_sample(path: Path, fmt: str) -> Path:
    """The sample in one of ALL_FORMATS: files through RecordingWriter, ROS2 bag folders through rosbags."""
    if fmt.startswith("ros2-"):
        store = typestore(2)
        plugin = StoragePlugin.SQLITE3 if fmt == "ros2-sqlite3" else StoragePlugin.MCAP
        writer = Bag2Writer(path, version=9, storage_plugin=plugin)
        writer.set_custom_data("robot", "spot-01")
        writer.open()
        conns: dict[str, object] = {}
        for topic, typename, t, value in sample():
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, typename, typestore=store)
            writer.write(conns[topic], t, bytes(store.serialize_cdr(build(store, typename, value), typename)))
        writer.close()
        return path
    with RecordingWriter(path, fmt) as writer:
        for topic, typename, t, value in sample():
            writer.write(topic, typename, t, value)
        for name, data in METADATA.items():
            writer.add_metadata(name, data)
        for name, data in ATTACHMENTS.items():
            writer.add_attachment(Attachment(name, "application/octet-stream", data))
    return path


SUFFIX = {"mcap": ".mcap", "mcap-ros1": ".ros1.mcap", "bag": ".bag", "ros2-sqlite3": "", "ros2-mcap": ""}


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("recordings")
    return {fmt: write_sample(root / f"sample-{fmt}{SUFFIX[fmt]}", fmt) for fmt in ALL_FORMATS}


def by_topic(path: Path, topic: str) -> list[Message]:
    with open_recording(path) as rec:
        return list(rec.messages([topic]))


@pytest.mark.parametrize("fmt", ALL_FORMATS)
def test_same_topics_counts_and_types_in_every_format(recordings, fmt):
    with open_recording(recordings[fmt]) as rec:
        assert rec.topics == expected_topics()
        assert rec.start_ns == T0 and rec.end_ns == max(t for _, _, t, _ in sample())
        assert rec.warnings == []
        assert (rec.format, rec.profile, rec.storage) == {
            "mcap": ("mcap", "ros2", None), "mcap-ros1": ("mcap", "ros1", None), "bag": ("bag", "ros1", None),
            "ros2-sqlite3": ("ros2-bag", "ros2", "sqlite3"), "ros2-mcap": ("ros2-bag", "ros2", "mcap")}[fmt]


@pytest.mark.parametrize("fmt", ALL_FORMATS)
def test_messages_come_in_log_time_order(recordings, fmt):
    written = [t for _, _, t, _ in sample()]
    assert written != sorted(written)  # the sample really is written out of order
    with open_recording(recordings[fmt]) as rec:
        got = list(rec.messages())
    assert [m.log_time_ns for m in got] == sorted(written)
    assert {(m.topic, m.msgtype) for m in got} == {(t, typename) for t, typename, _, _ in sample()}


@pytest.mark.parametrize("fmt", ALL_FORMATS)
def test_decoded_values_agree_across_formats(recordings, fmt):
    path = recordings[fmt]
    imu = by_topic(path, "/imu")
    assert [m.msg.linear_acceleration.z for m in imu] == pytest.approx([9.81 + 0.01 * i for i in range(20)])
    assert [stamp_ns(m.msg.header) for m in imu] == [T0 + i * 5 * MS - 1000 for i in range(20)]
    assert [stamp_ns(m.msg.header.stamp) for m in imu] == [m.log_time_ns - 1000 for m in imu]
    assert imu[3].msg.header.frame_id == "body"

    info = by_topic(path, "/camera/camera_info")[1].msg
    assert list(field(info, "k")) == pytest.approx(K) and list(field(info, "K")) == pytest.approx(K)
    assert list(field(info, "d")) == pytest.approx(D)
    assert (info.width, info.height, info.distortion_model) == (640, 480, "plumb_bob")
    assert stamp_ns(field(info, "header.stamp")) == T0 + 103 * MS

    joints = by_topic(path, "/joint_states")
    assert list(joints[4].msg.name) == JOINTS and list(joints[4].msg.position) == pytest.approx([4, 8, 12])

    images = by_topic(path, "/camera/image/compressed")
    assert [bytes(m.msg.data) for m in images] == [payload(i) for i in range(4)]
    assert images[0].msg.format == "jpeg"

    feet = by_topic(path, "/feet")[5].msg.states
    assert [s.contact for s in feet] == [1, 2, 1, 1]
    assert feet[2].foot_position_rt_body.z == pytest.approx(-0.52)
    assert feet[0].terrain.ground_mu_est == pytest.approx(0.8, rel=1e-6)  # float32 on the wire
    assert feet[0].terrain.visual_surface_ground_penetration_mean == pytest.approx(0.05, rel=1e-6)
    assert feet[0].terrain.frame_name == "odom"

    tf = by_topic(path, "/tf")
    assert [m.msg.transforms[0].transform.translation.x for m in tf] == pytest.approx([0.1 * i for i in range(5)])
    assert tf[0].msg.transforms[0].child_frame_id == "body"
    static = by_topic(path, "/tf_static")[0].msg.transforms[0]
    assert (static.header.frame_id, static.child_frame_id) == ("body", "camera")


@pytest.mark.parametrize("fmt", ALL_FORMATS)
def test_topic_filter(recordings, fmt):
    with open_recording(recordings[fmt]) as rec:
        both = list(rec.messages(["/imu", "/joint_states"]))
        assert {m.topic for m in both} == {"/imu", "/joint_states"} and len(both) == 30
        assert [m.log_time_ns for m in both] == sorted(m.log_time_ns for m in both)
        assert len(list(rec.messages("/feet"))) == 10  # one topic given as a plain string
        assert list(rec.messages([])) == [] and list(rec.messages(["/nope"])) == []


@pytest.mark.parametrize("fmt", FILE_FORMATS)
def test_metadata_and_attachments_round_trip(recordings, fmt):
    with open_recording(recordings[fmt]) as rec:
        assert rec.metadata == METADATA
        assert rec.attachments == ATTACHMENTS


@pytest.mark.parametrize("fmt", ["ros2-sqlite3", "ros2-mcap"])
def test_ros2_folder_custom_data_is_metadata(recordings, fmt):
    with open_recording(recordings[fmt]) as rec:
        assert rec.metadata == {"custom_data": {"robot": "spot-01"}}
    with open_recording(recordings[fmt] / "metadata.yaml") as rec:  # the folder's metadata.yaml opens it too
        assert rec.topics == expected_topics()


def test_bag_without_sidecar_has_no_metadata(recordings, tmp_path):
    bare = tmp_path / "bare.bag"
    shutil.copy(recordings["bag"], bare)
    with open_recording(bare) as rec:
        assert rec.metadata == {} and rec.attachments == {} and rec.topics == expected_topics()
    sidecar_path(bare).write_text("{not json")
    with open_recording(bare) as rec:
        assert rec.metadata == {} and "ignored unreadable" in rec.warnings[0]


def test_ros2_bag_missing_some_definitions_uses_packaged_spot_msgs(tmp_path):
    path = write_sample(tmp_path / "partial", "ros2-sqlite3")
    with sqlite3.connect(path / "partial.db3") as db:  # as if recorded where spot_msgs was not sourced
        db.execute("DELETE FROM message_definitions WHERE topic_type LIKE 'spot_msgs/%'")
    feet = by_topic(path, "/feet")
    assert len(feet) == 10 and feet[5].msg.states[1].contact == 2


def test_empty_mcap_is_fine_but_reported(tmp_path):
    with RecordingWriter(tmp_path / "nothing.mcap", "mcap"):
        pass
    with open_recording(tmp_path / "nothing.mcap") as rec:
        assert rec.topics == [] and rec.start_ns is None and list(rec.messages()) == []
        assert any("no messages" in w for w in rec.warnings)


def write_chunky_mcap(path: Path, n: int) -> None:
    """An IMU-only MCAP cut into many small chunks, so that a cut file still holds whole chunks."""
    store = typestore(2)
    msgdef, _ = store.generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)
    with open(path, "wb") as f:
        writer = McapWriter(f, chunk_size=2048, compression=CompressionType.ZSTD)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("sensor_msgs/msg/Imu", "ros2msg", msgdef.encode())
        channel = writer.register_channel("/imu", "cdr", schema)
        for i in range(n):
            t = T0 + i * 5 * MS
            msg = build(store, "sensor_msgs/msg/Imu", {"header": {"stamp": stamp(t)}, "linear_acceleration": {"z": i}})
            data = bytes(store.serialize_cdr(msg, msg.__msgtype__))
            writer.add_message(channel, log_time=t, publish_time=t, data=data)
        writer.finish()


def test_truncated_mcap_recovers_complete_chunks(tmp_path):
    path, total = tmp_path / "cut.mcap", 400
    write_chunky_mcap(path, total)
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * 0.6)])
    with open_recording(path) as rec:
        [topic] = rec.topics
        assert 0 < topic.count < total
        assert len(rec.warnings) == 1 and rec.warnings[0].startswith("truncated:")
        assert f"recovered {topic.count} messages" in rec.warnings[0]
        assert f"of {int(len(data) * 0.6)} bytes" in rec.warnings[0]
        got = list(rec.messages())
    assert [m.msg.linear_acceleration.z for m in got] == list(range(topic.count))
    assert [stamp_ns(m.msg.header) for m in got] == [T0 + i * 5 * MS for i in range(topic.count)]
    assert (topic.first_ns, topic.last_ns) == (T0, T0 + (topic.count - 1) * 5 * MS)


@pytest.mark.parametrize("fmt", ["mcap", "mcap-ros1"])
@pytest.mark.parametrize("keep", [0.2, 0.6, 0.95])
def test_any_cut_of_a_writer_mcap_opens_with_a_warning(recordings, tmp_path, fmt, keep):
    data = recordings[fmt].read_bytes()
    path = tmp_path / f"cut-{fmt}.mcap"
    path.write_bytes(data[: int(len(data) * keep)])
    with open_recording(path) as rec:
        n = sum(t.count for t in rec.topics)
        assert rec.warnings[0].startswith(f"truncated: recovered {n} messages")
        assert rec.profile == ("ros2" if fmt == "mcap" else "ros1")
        assert len(list(rec.messages())) == n <= len(sample())


def bad_inputs(tmp_path: Path, recordings: dict[str, Path]) -> dict[str, Path]:
    rng = np.random.default_rng(7)
    paths = {"missing": tmp_path / "missing.mcap", "empty": tmp_path / "empty.mcap"}
    paths["empty"].write_bytes(b"")
    for suffix in (".mcap", ".bag", ".bin"):
        paths[f"noise{suffix}"] = tmp_path / f"noise{suffix}"
        paths[f"noise{suffix}"].write_bytes(rng.bytes(5000))
    paths["magic-garbage"] = tmp_path / "magic_garbage.mcap"  # the magic, then noise: nothing of an MCAP
    paths["magic-garbage"].write_bytes(b"\x89MCAP0\r\n" + rng.bytes(5000))
    paths["cut-header"] = tmp_path / "cut_header.mcap"  # cut inside the header record that follows the magic
    paths["cut-header"].write_bytes(recordings["mcap"].read_bytes()[:14])
    paths["folder"] = tmp_path / "not_a_bag_folder"
    paths["folder"].mkdir()
    (paths["folder"] / "data.db3").write_bytes(b"")
    paths["bad-yaml"] = tmp_path / "bad_yaml_folder"
    paths["bad-yaml"].mkdir()
    (paths["bad-yaml"] / "metadata.yaml").write_text("rosbag2_bagfile_information: [unclosed\n  - x: {")
    data = recordings["bag"].read_bytes()
    paths["cut-bag"] = tmp_path / "cut.bag"
    paths["cut-bag"].write_bytes(data[: int(len(data) * 0.6)])
    paths["bag-renamed"] = tmp_path / "bag_without_suffix.dat"
    shutil.copy(recordings["bag"], paths["bag-renamed"])
    return paths


BAD = {"missing": "no such file", "empty": "empty file, not a recording", "noise.mcap": "not an MCAP file or ROS bag",
       "noise.bag": "not an MCAP file or ROS bag", "noise.bin": "not an MCAP file or ROS bag",
       "magic-garbage": "not a readable MCAP: its magic is followed by garbage, not a header record",
       "cut-header": "not a readable MCAP: cut short inside its header record",
       "folder": "without metadata.yaml", "bad-yaml": "", "cut-bag": "", "bag-renamed": ".bag suffix"}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_input_is_one_line_naming_the_file(recordings, tmp_path, case):
    path = bad_inputs(tmp_path, recordings)[case]
    with pytest.raises(WorkbenchError) as info:
        with open_recording(str(path)) as rec:
            list(rec.messages())
    text = str(info.value)
    assert "\n" not in text and path.name in text and BAD[case] in text
    assert text.startswith(f"{path}: ")


def test_stamp_ns_and_field_helpers():
    assert stamp_ns(SimpleNamespace(sec=3, nanosec=25)) == 3_000_000_025
    assert stamp_ns(SimpleNamespace(secs=3, nsecs=25)) == 3_000_000_025
    assert stamp_ns(SimpleNamespace(stamp=SimpleNamespace(sec=1, nanosec=2), frame_id="x")) == 1_000_000_002
    with pytest.raises(TypeError):
        stamp_ns(12)
    msg = SimpleNamespace(K=[1, 2], header=SimpleNamespace(stamp=SimpleNamespace(sec=1, nanosec=0)))
    assert field(msg, "k") == [1, 2] and field(msg, "Header.Stamp.sec") == 1
    with pytest.raises(AttributeError, match="no field 'p'"):
        field(msg, "p")


def test_messages_can_be_read_twice_and_recording_closes(recordings):
    rec = open_recording(os.fspath(recordings["bag"]))
    assert len(list(rec.messages())) == len(list(rec.messages())) == len(sample())
    rec.close()
