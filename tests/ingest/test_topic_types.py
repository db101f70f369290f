"""Type names as users' recordings spell them: a ROS2 bag folder whose metadata says `sensor_msgs/Imu` (older
rosbag2 and hand-made bags), a ROS1 bag with the pre-tf2 `tf/tfMessage`; each is shown as `pkg/msg/Type` and takes
its role. A topic map naming a topic of the wrong type lists every type the role accepts. The bags are written
with rosbags' own writers (robot_localization's `test/test1.bag` is a real tf/tfMessage bag)."""

from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.rosbag1 import Writer as Bag1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Bag2Writer

from workbench.errors import WorkbenchError
from workbench.ingest.config import TopicMap
from workbench.ingest.topics import resolve
from workbench.ros.build import build, stamp
from workbench.ros.inspect import format_inspect, inspect_recording
from workbench.ros.reader import open_recording
from workbench.ros.typestore import typestore

T0 = 1_700_000_000_000_000_000
MS = 1_000_000
ROLES = {"/camera/rgb/image_raw/compressed": "sensor_msgs/CompressedImage",
         "/camera/rgb/camera_info": "sensor_msgs/CameraInfo", "/joint_states": "sensor_msgs/JointState",
         "/odom": "nav_msgs/Odometry", "/vectornav/IMU": "sensor_msgs/Imu"}


def _ros2_folder(path: Path, storage: StoragePlugin) -> Path:
    """A folder whose metadata and definitions name the types without `msg/`, as some recorders write them."""
    store = typestore(2)
    with Bag2Writer(path, version=9, storage_plugin=storage) as w:
        for i, (topic, old) in enumerate(ROLES.items()):
            name = old.replace("/", "/msg/")
            conn = w.add_connection(topic, old, msgdef=store.generate_msgdef(name)[0], rihs01=store.hash_rihs01(name))
            for k in range(3):
                msg = build(store, name, {"header": {"stamp": stamp(T0 + k * 100 * MS)}})
                w.write(conn, T0 + k * 100 * MS + i, bytes(store.serialize_cdr(msg, name)))
    return path


@pytest.mark.parametrize("storage", [StoragePlugin.SQLITE3, StoragePlugin.MCAP])
def test_a_ros2_folder_naming_types_without_msg_is_normalised_and_takes_its_roles(tmp_path, storage):
    bag = _ros2_folder(tmp_path / "old_names", storage)
    text = format_inspect(inspect_recording(bag))
    imu_line = next(line for line in text.splitlines() if line.startswith("  /vectornav/IMU "))
    assert imu_line.split() == ["/vectornav/IMU", "sensor_msgs/msg/Imu", "3", "10.00", "Hz", "0.200", "s"]
    with open_recording(bag) as rec:
        assert [t.msgtype for t in rec.topics] == [ROLES[t.name].replace("/", "/msg/") for t in rec.topics]
        imu = list(rec.messages(["/vectornav/IMU"]))
        assert [(m.msgtype, m.msg.header.stamp.sec) for m in imu] == [("sensor_msgs/msg/Imu", 1_700_000_000)] * 3
        roles = resolve(rec, TopicMap())
    assert (roles.imu, roles.odometry, roles.camera_type) == ("/vectornav/IMU", "/odom",
                                                               "sensor_msgs/msg/CompressedImage")


def test_a_ros1_tf_tfmessage_topic_is_the_tf_role(tmp_path):
    store = typestore(1)  # with tf/msg/tfMessage
    path = tmp_path / "old_tf.bag"
    types = {**{topic: old.replace("/", "/msg/") for topic, old in ROLES.items()}, "/tf": "tf/msg/tfMessage",
             "/tf_static": "tf/msg/tfMessage"}
    with Bag1Writer(path) as w:
        for topic, name in types.items():
            conn = w.add_connection(topic, name, typestore=store)
            value = {"transforms": [{"header": {"frame_id": "odom"}, "child_frame_id": "body"}]} \
                if name.startswith("tf/") else {}
            w.write(conn, T0, bytes(store.serialize_ros1(build(store, name, value), name)))
    with open_recording(path) as rec:
        assert {t.name: t.msgtype for t in rec.topics}["/tf"] == "tf/msg/tfMessage"
        roles = resolve(rec, TopicMap())
        assert (roles.tf, roles.tf_static) == ("/tf", "/tf_static")
        [tf] = rec.messages(["/tf"])
        assert tf.msg.transforms[0].child_frame_id == "body"


def test_a_topic_of_the_wrong_type_lists_every_type_the_role_accepts(tmp_path):
    bag = _ros2_folder(tmp_path / "bag", StoragePlugin.SQLITE3)
    with open_recording(bag) as rec, pytest.raises(WorkbenchError) as info:
        resolve(rec, TopicMap(camera="/vectornav/IMU"))
    assert str(info.value) == (f"{bag}: topics.camera is /vectornav/IMU, a sensor_msgs/msg/Imu, not a camera type "
                               "(sensor_msgs/msg/CompressedImage or sensor_msgs/msg/Image)")
