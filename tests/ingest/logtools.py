"""Derive variant recordings from a simulated ROS2 MCAP (profile ros2, CDR), for ingest tests.

Everything goes through the real libraries: `mcap` reads and writes the raw records, the workbench's ROS2
typestore (rosbags) deserializes and serializes the CDR messages, `rosbags.rosbag2.Writer` writes bag folders.
No CDR is written by hand.

A rewrite function gets `(topic, msgtype, log_time_ns, msg)` for every message in file order and returns a
list of such tuples to write instead (an empty list drops the message). `msg` is a rosbags message object
(a dataclass of the typestore); return new objects (`dataclasses.replace`) rather than mutating shared ones.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from workbench.ros.typestore import typestore

Record = tuple[str, str, int, Any]  # topic, msgtype (pkg/msg/Name), log time ns, message
RewriteFn = Callable[[str, str, int, Any], list[Record]]

# The simulator's default (ROS1 Spot driver + paper robot) topic names.
CAMERA = "/camera/rgb/image_raw/compressed"
CAMERA_INFO = "/camera/rgb/camera_info"
IMU = "/vectornav/IMU"
JOINTS = "/joint_states"
FEET = "/spot/status/feet"
ODOM = "/odom"
TF = "/tf"
TF_STATIC = "/tf_static"


# --------------------------------------------------------------------------------------------------- reading


def iter_raw(src: str | os.PathLike) -> Iterator[tuple[str, str, str, int, int, bytes]]:
    """(topic, msgtype, message_encoding, log_time, publish_time, data) in file order."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            yield (channel.topic, schema.name if schema else "", channel.message_encoding, message.log_time,
                   message.publish_time, bytes(message.data))


def iter_messages(src: str | os.PathLike, store: Typestore | None = None) -> Iterator[Record]:
    """Deserialized (topic, msgtype, log_time_ns, msg) in file order."""
    store = store or typestore(2)
    for topic, msgtype, encoding, log_time, _pub, data in iter_raw(src):
        if encoding != "cdr":
            raise ValueError(f"{src}: {topic} is {encoding}, not cdr; logtools needs a ROS2 MCAP")
        yield topic, msgtype, log_time, store.deserialize_cdr(data, msgtype)


def metadata_of(src: str | os.PathLike) -> dict[str, dict[str, str]]:
    with open(src, "rb") as f:
        return {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}


def _attachments_of(src: str | os.PathLike) -> list[Any]:
    with open(src, "rb") as f:
        return list(make_reader(f).iter_attachments())


# --------------------------------------------------------------------------------------------------- writing


def rewrite(src: str | os.PathLike, dst: str | os.PathLike, fn: RewriteFn | None = None, *,
            store: Typestore | None = None, chunk_size: int = 1024 * 1024,
            compression: CompressionType = CompressionType.ZSTD,
            flush: Callable[[], Iterable[Record]] | None = None) -> Path:
    """Write `dst`, a ROS2 MCAP of `fn` applied to every message of `src`, with metadata and attachments kept.

    `store` serializes what `fn` returns and gives the schemas (`generate_msgdef`); default the workbench's
    ROS2 typestore. `flush()`, if given, returns messages to write after the last one (for stateful `fn`s).
    """
    read_store = typestore(2)
    store = store or read_store
    fn = fn or (lambda topic, msgtype, t, msg: [(topic, msgtype, t, msg)])
    dst = Path(dst)
    with open(dst, "wb") as f:
        w = Writer(f, chunk_size=chunk_size, compression=compression)
        w.start(profile="ros2", library="workbench-tests-logtools")
        schemas: dict[str, int] = {}
        channels: dict[tuple[str, str], int] = {}

        def put(records: Iterable[Record]) -> None:
            for topic, msgtype, t, msg in records:
                key = (topic, msgtype)
                if key not in channels:
                    if msgtype not in schemas:
                        msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
                        schemas[msgtype] = w.register_schema(msgtype, "ros2msg", msgdef.encode())
                    channels[key] = w.register_channel(topic, "cdr", schemas[msgtype])
                data = bytes(store.serialize_cdr(msg, msgtype))
                w.add_message(channels[key], log_time=int(t), data=data, publish_time=int(t))

        for topic, msgtype, t, msg in iter_messages(src, read_store):
            put(fn(topic, msgtype, t, msg))
        if flush is not None:
            put(flush())
        _finish_copy(src, w)
    return dst


def _finish_copy(src: str | os.PathLike, w: Writer) -> None:
    """Metadata and attachments of `src` into `w`, and the file finished."""
    for name, data in metadata_of(src).items():
        w.add_metadata(name, data)
    for a in _attachments_of(src):
        w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, bytes(a.data))
    w.finish()


def garble(src: str | os.PathLike, dst: str | os.PathLike, topic: str, which: Callable[[int], bool]) -> Path:
    """The same log, but the k-th messages of `topic` for which `which(k)` holds carry two bytes that do not
    decode as their type (a writer's or a disk's fault, inside a chunk whose CRC is right)."""
    dst = Path(dst)
    with open(src, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    with open(dst, "wb") as f:
        w = Writer(f, chunk_size=1024 * 1024, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library="workbench-tests-logtools")
        schemas = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channels = {c.topic: w.register_channel(c.topic, c.message_encoding, schemas[c.schema_id])
                    for c in summary.channels.values()}
        k = 0
        for t, _type, _enc, log_time, publish_time, data in iter_raw(src):
            if t == topic:
                data, k = (b"\x00\x01" if which(k) else data), k + 1
            w.add_message(channels[t], log_time=log_time, publish_time=publish_time, data=data)
        _finish_copy(src, w)
    return dst


def to_rosbag2(src: str | os.PathLike, dst_dir: str | os.PathLike, storage: str = "sqlite3") -> Path:
    """Copy `src` (ROS2 MCAP) into a ROS2 bag folder with `storage` "sqlite3" or "mcap"; connections carry
    their message definitions; the MCAP's metadata goes to the bag's custom_data (flattened name.key)."""
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Bag2Writer

    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    store = typestore(2)
    dst_dir = Path(dst_dir)
    writer = Bag2Writer(dst_dir, version=9, storage_plugin=plugin)
    writer.open()
    try:
        conns: dict[tuple[str, str], Any] = {}
        for topic, msgtype, encoding, log_time, _pub, data in iter_raw(src):
            if encoding != "cdr":
                raise ValueError(f"{src}: {topic} is {encoding}, not cdr")
            if (topic, msgtype) not in conns:
                msgdef, _ = store.generate_msgdef(msgtype, ros_version=2)
                conns[topic, msgtype] = writer.add_connection(topic, msgtype, typestore=store, msgdef=msgdef,
                                                              rihs01=store.hash_rihs01(msgtype))
            writer.write(conns[topic, msgtype], log_time, data)
        for name, meta in metadata_of(src).items():
            for k, v in meta.items():
                if len(v) < 512:  # keep metadata.yaml readable; big blobs (layout json) are left out
                    writer.set_custom_data(f"{name}.{k}", v)
    finally:
        writer.close()
    return dst_dir


def rechunk(src: str | os.PathLike, dst: str | os.PathLike, chunk_size: int = 64 * 1024) -> Path:
    """The same messages with small chunks, so that a cut file keeps many complete chunks."""
    return rewrite(src, dst, chunk_size=chunk_size)


def truncate(src: str | os.PathLike, dst: str | os.PathLike, fraction: float) -> Path:
    data = Path(src).read_bytes()
    Path(dst).write_bytes(data[: int(len(data) * fraction)])
    return Path(dst)


# --------------------------------------------------------------------------------------------------- variants
# Each returns a Variant (a rewrite function, sometimes a typestore or a flush); `variant(src, dst)` writes it.


@dataclasses.dataclass
class Variant:
    fn: RewriteFn
    store: Typestore | None = None
    flush: Callable[[], Iterable[Record]] | None = None

    def __call__(self, src: str | os.PathLike, dst: str | os.PathLike, **kw) -> Path:
        """Write the variant of `src` to `dst` (keywords go to `rewrite`)."""
        return derive(src, dst, self, **kw)


def derive(src: str | os.PathLike, dst: str | os.PathLike, variant: Variant | RewriteFn, **kw) -> Path:
    if not isinstance(variant, Variant):
        variant = Variant(variant)
    return rewrite(src, dst, variant.fn, store=variant.store, flush=variant.flush, **kw)


def drop_topic(*topics: str) -> Variant:
    drop = set(topics)
    return Variant(lambda topic, mt, t, msg: [] if topic in drop else [(topic, mt, t, msg)])


def rename_topics(mapping: dict[str, str]) -> Variant:
    return Variant(lambda topic, mt, t, msg: [(mapping.get(topic, topic), mt, t, msg)])


def duplicate_topics(mapping: dict[str, str]) -> Variant:
    """Also publish every message of each key topic on the value topic (a second, ambiguous source)."""
    def fn(topic, mt, t, msg):
        out = [(topic, mt, t, msg)]
        if topic in mapping:
            out.append((mapping[topic], mt, t, msg))
        return out
    return Variant(fn)


def chain(*variants: Variant) -> Variant:
    """Apply variants in order (each to the output of the one before); the last typestore wins."""
    def fn(topic, mt, t, msg):
        records = [(topic, mt, t, msg)]
        for v in variants:
            records = [r for rec in records for r in v.fn(*rec)]
        return records
    store = next((v.store for v in reversed(variants) if v.store is not None), None)
    return Variant(fn, store)


def prefix_joint_names(prefix: str = "spot/", topic: str = JOINTS) -> Variant:
    def fn(tp, mt, t, msg):
        if tp == topic:
            msg = dataclasses.replace(msg, name=[prefix + n for n in msg.name])
        return [(tp, mt, t, msg)]
    return Variant(fn)


SPOT_ROS2_TOPICS = {
    ODOM: "/spot/odometry",
    JOINTS: "/spot/joint_states",
    CAMERA: "/spot/camera/frontleft/compressed",
    CAMERA_INFO: "/spot/camera/frontleft/camera_info",
    IMU: "/spot/imu_sensor_broadcaster/imu",
}


def spot_ros2_names(robot: str = "spot") -> Variant:
    """spot_ros2 naming: topics under /<robot>/, IMU from ros2_control, joint names prefixed `<robot>/`."""
    mapping = {k: v.replace("/spot/", f"/{robot}/", 1) for k, v in SPOT_ROS2_TOPICS.items()}
    return chain(prefix_joint_names(f"{robot}/"), rename_topics(mapping))


def edit_messages(topic: str, which: Callable[[int], bool], change: Callable[[Any], Any]) -> Variant:
    """`change(msg)` for the k-th messages of `topic` (counted from 0) for which `which(k)` holds."""
    count = [0]

    def fn(tp, mt, t, msg):
        if tp == topic:
            if which(count[0]):
                msg = change(msg)
            count[0] += 1
        return [(tp, mt, t, msg)]
    return Variant(fn)


def imu_with_nan(at_index: int, topic: str = IMU) -> Variant:
    """The `at_index`-th message of the IMU topic gets NaN angular velocity x."""
    return edit_messages(topic, lambda k: k == at_index, lambda msg: dataclasses.replace(
        msg, angular_velocity=dataclasses.replace(msg.angular_velocity, x=float("nan"))))


def odometry_with_nan_orientation(at_index: int, topic: str = ODOM) -> Variant:
    """The `at_index`-th odometry message gets a NaN orientation (its position stays finite)."""
    def change(msg):
        q = dataclasses.replace(msg.pose.pose.orientation, w=float("nan"))
        pose = dataclasses.replace(msg.pose.pose, orientation=q)
        return dataclasses.replace(msg, pose=dataclasses.replace(msg.pose, pose=pose))
    return edit_messages(topic, lambda k: k == at_index, change)


def tf_with_nan_rotation(topic: str = TF_STATIC) -> Variant:
    """The first transform of the first `topic` message gets a NaN rotation."""
    def change(msg):
        tf = msg.transforms[0]
        rot = dataclasses.replace(tf.transform.rotation, w=float("nan"))
        tf = dataclasses.replace(tf, transform=dataclasses.replace(tf.transform, rotation=rot))
        return dataclasses.replace(msg, transforms=[tf, *msg.transforms[1:]])
    return edit_messages(topic, lambda k: k == 0, change)


def empty_frames(every: int, topic: str = CAMERA) -> Variant:
    """Every `every`-th camera frame carries no bytes at all (a driver hiccup)."""
    return edit_messages(topic, lambda k: k % every == 0,
                         lambda msg: dataclasses.replace(msg, data=np.zeros(0, np.uint8)))


def _decode_jpeg(msg) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(bytes(msg.data), np.uint8), cv2.IMREAD_COLOR)
    if img is None:
        raise ValueError("camera frame does not decode")
    return img  # BGR


def _image(store: Typestore, header, height: int, width: int, encoding: str, step: int, data: np.ndarray):
    return store.types["sensor_msgs/msg/Image"](header=header, height=height, width=width, encoding=encoding,
                                                is_bigendian=0, step=step, data=np.ascontiguousarray(data, np.uint8))


def compressed_to_raw(encoding: str = "rgb8", topic: str = CAMERA, new_topic: str | None = None,
                      pad: int = 0) -> Variant:
    """CompressedImage (JPEG) -> sensor_msgs/msg/Image of the decoded pixels in `encoding` (rgb8, bgr8, mono8),
    each row padded by `pad` bytes (step = width * channels + pad). `new_topic` default: `topic` less /compressed."""
    store = typestore(2)
    new_topic = new_topic or (topic[: -len("/compressed")] if topic.endswith("/compressed") else topic + "/raw")

    def fn(tp, mt, t, msg):
        if tp != topic:
            return [(tp, mt, t, msg)]
        bgr = _decode_jpeg(msg)
        if encoding == "rgb8":
            px = cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)
        elif encoding == "bgr8":
            px = bgr
        elif encoding == "mono8":
            px = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)[..., None]
        else:
            raise ValueError(f"encoding {encoding!r}: use rgb8, bgr8 or mono8")
        h, w, c = px.shape
        rows = px.reshape(h, w * c)
        if pad:
            rows = np.concatenate([rows, np.zeros((h, pad), np.uint8)], 1)
        return [(new_topic, "sensor_msgs/msg/Image", t, _image(store, msg.header, h, w, encoding, w * c + pad,
                                                                rows.ravel()))]
    return Variant(fn)


def jpeg_in_rgb8(topic: str = CAMERA, new_topic: str = "/spot/camera/frontleft/image") -> Variant:
    """The ROS1 Spot driver quirk: sensor_msgs/Image, encoding rgb8, step = 3 * width, data = the JPEG bytes
    (so len(data) != step * height)."""
    store = typestore(2)

    def fn(tp, mt, t, msg):
        if tp != topic:
            return [(tp, mt, t, msg)]
        h, w = _decode_jpeg(msg).shape[:2]
        data = np.frombuffer(bytes(msg.data), np.uint8)
        assert len(data) != 3 * w * h
        return [(new_topic, "sensor_msgs/msg/Image", t, _image(store, msg.header, h, w, "rgb8", 3 * w, data))]
    return Variant(fn)


_FOOT_STATE_NO_TERRAIN = """\
uint8 CONTACT_UNKNOWN=0
uint8 CONTACT_MADE=1
uint8 CONTACT_LOST=2
geometry_msgs/Point foot_position_rt_body
uint8 contact
"""


def no_terrain_typestore(package: str = "spot_ros2_msgs") -> Typestore:
    """A fresh ROS2 typestore (the workbench's types copied in) where `<package>/msg/FootState` has no terrain
    and `<package>/msg/FootStateArray` holds those. With package "spot_msgs" it *replaces* the workbench's
    spot_msgs FootState, as spot_ros2's own spot_msgs does."""
    base = typestore(2)
    fresh = get_typestore(Stores.ROS2_HUMBLE)
    foot, array = f"{package}/msg/FootState", f"{package}/msg/FootStateArray"
    fresh.register({k: v for k, v in base.fielddefs.items() if k not in fresh.fielddefs and k not in (foot, array)})
    types = get_types_from_msg(_FOOT_STATE_NO_TERRAIN, foot)
    types.update(get_types_from_msg(f"{package}/FootState[] states\n", array))
    fresh.register(types)
    return fresh


def feet_without_terrain(package: str = "spot_ros2_msgs", topic: str = FEET, new_topic: str | None = None) -> Variant:
    """spot_ros2-like feet: FootStateArray whose FootState lacks `terrain` (position and contact only), on
    `new_topic` (default: the same name, /spot/status/feet)."""
    store = no_terrain_typestore(package)
    foot_t, array_t = store.types[f"{package}/msg/FootState"], store.types[f"{package}/msg/FootStateArray"]
    point_t = store.types["geometry_msgs/msg/Point"]
    new_topic = new_topic or topic

    def fn(tp, mt, t, msg):
        if tp != topic:
            return [(tp, mt, t, msg)]
        states = [foot_t(foot_position_rt_body=point_t(x=s.foot_position_rt_body.x, y=s.foot_position_rt_body.y,
                                                        z=s.foot_position_rt_body.z), contact=s.contact)
                  for s in msg.states]
        return [(new_topic, f"{package}/msg/FootStateArray", t, array_t(states=states))]
    return Variant(fn, store)


def shuffle_and_duplicate(topic: str, every: int = 10, swap_every: int = 7) -> Variant:
    """Messages of `topic` out of order and some twice: every `swap_every`-th message trades log times with the
    next one (so header stamps run backwards in log order, and the file is not in log-time order either), and
    every `every`-th message is written a second time, 1 µs later in log time, with the same header stamp."""
    state: dict[str, Any] = {"n": 0, "held": None, "msgtype": None}

    def fn(tp, mt, t, msg):
        if tp != topic:
            return [(tp, mt, t, msg)]
        state["msgtype"] = mt
        k = state["n"]
        state["n"] += 1
        out: list[Record] = []
        held = state["held"]
        if held is not None:
            state["held"] = None
            ht, hmsg = held
            out += [(tp, mt, ht, msg), (tp, mt, t, hmsg)]  # the later message logged first
        elif k % swap_every == swap_every - 1:
            state["held"] = (t, msg)
            return []
        else:
            out.append((tp, mt, t, msg))
        if k % every == every - 1:
            out.append((tp, mt, out[-1][2] + 1000, out[-1][3]))
        return out

    def flush():
        held, state["held"] = state["held"], None
        return [(topic, state["msgtype"], held[0], held[1])] if held is not None else []
    return Variant(fn, flush=flush)


def zero_header_stamps(topic: str) -> Variant:
    """Every message of `topic` gets header.stamp = 0 (a driver that fills no stamps)."""
    def fn(tp, mt, t, msg):
        if tp == topic:
            stamp = dataclasses.replace(msg.header.stamp, sec=0, nanosec=0)
            msg = dataclasses.replace(msg, header=dataclasses.replace(msg.header, stamp=stamp))
        return [(tp, mt, t, msg)]
    return Variant(fn)


def log_time_outlier(topic: str, at_index: int, shift_ns: int) -> Variant:
    """The `at_index`-th message of `topic` is logged `shift_ns` later (its header stamp unchanged): one absurd
    log time, as a recorder whose clock jumped writes it."""
    count = [0]

    def fn(tp, mt, t, msg):
        if tp == topic:
            count[0] += 1
            if count[0] - 1 == at_index:
                t += shift_ns
        return [(tp, mt, t, msg)]
    return Variant(fn)


# --------------------------------------------------------------------------------------------------- damage
# Byte-level damage of MCAP files and ROS1 bags, located through the real libraries' own readers.


def flip_byte(src: str | os.PathLike, dst: str | os.PathLike, offset: int) -> Path:
    """A copy of `src` with the byte at `offset` inverted."""
    data = bytearray(Path(src).read_bytes())
    data[offset] ^= 0xFF
    Path(dst).write_bytes(bytes(data))
    return Path(dst)


def mcap_chunks(src: str | os.PathLike) -> list[Any]:
    """The chunk indexes of an MCAP's summary, in file order (chunk_start_offset, chunk_length, times...)."""
    with open(src, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)


def edit_statistics(src: str | os.PathLike, dst: str | os.PathLike, topic: str, add: int, fix_crc: bool) -> Path:
    """A copy of `src` whose Statistics record counts `add` more messages on `topic` (and in all), as an edited
    summary would; with `fix_crc` the footer's summary CRC is recomputed so that only a cross-check finds it."""
    import struct
    import zlib

    data = bytearray(Path(src).read_bytes())
    footer = len(data) - 8 - 29  # the Footer record: opcode, length, summary_start, summary_offset_start, crc
    (summary_start,) = struct.unpack_from("<Q", data, footer + 9)
    with open(src, "rb") as f:
        summary = make_reader(f).get_summary()
    [cid] = [c.id for c in summary.channels.values() if c.topic == topic]
    pos = summary_start
    while data[pos] != 0x0B:  # Statistics
        pos += 9 + struct.unpack_from("<Q", data, pos + 1)[0]
    body = pos + 9
    struct.pack_into("<Q", data, body, struct.unpack_from("<Q", data, body)[0] + add)  # message_count
    entries = body + 8 + 2 + 4 * 4 + 8 + 8 + 4  # past the counts, times and the map's byte length
    while struct.unpack_from("<H", data, entries)[0] != cid:
        entries += 10
    struct.pack_into("<Q", data, entries + 2, struct.unpack_from("<Q", data, entries + 2)[0] + add)
    if fix_crc:
        struct.pack_into("<I", data, footer + 25, zlib.crc32(bytes(data[summary_start: footer + 25])))
    Path(dst).write_bytes(bytes(data))
    return Path(dst)


def rebag(src: str | os.PathLike, dst: str | os.PathLike, compression: str = "none",
          chunk_threshold: int = 64 * 1024) -> Path:
    """The same ROS1 bag rewritten by rosbags with `compression` (none, bz2, lz4) and chunks of about
    `chunk_threshold` bytes, so that a cut copy keeps several complete chunks."""
    from rosbags.rosbag1 import Reader
    from rosbags.rosbag1 import Writer as Bag1Writer

    writer = Bag1Writer(Path(dst))
    if compression != "none":
        writer.set_compression(Bag1Writer.CompressionFormat[compression.upper()])
    writer.chunk_threshold = chunk_threshold
    writer.open()
    with Reader(Path(src)) as reader:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, md5sum=c.digest,
                                             latching=getattr(c.ext, "latching", None)) for c in reader.connections}
        for conn, t, raw in reader.messages():
            writer.write(conns[conn.id], t, raw)
    writer.close()
    return Path(dst)
