"""Damage inside a whole file, found and recovered from: MCAP chunks that fail their CRC or do not decompress,
messages that do not decode, a summary that disagrees with the file, a log time far from the rest, ROS1 bags cut
short; and no genpy folders left in TMPDIR. Recordings come from the simulator, damaged byte by byte."""

from __future__ import annotations

import itertools
import json
import re
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from ingest import logtools
from mcap.reader import make_reader
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.rosbag1 import Reader as Bag1Reader

from workbench.cli import main
from workbench.errors import WorkbenchError
from workbench.ros.bag_scan import scan_bag
from workbench.ros.build import build, stamp
from workbench.ros.inspect import inspect_recording
from workbench.ros.reader import open_recording, stamp_ns
from workbench.ros.recording import one_line
from workbench.ros.timespan import consistent_span
from workbench.ros.typestore import typestore

from .test_reader import MS, T0

IMU = logtools.IMU
S = 1_000_000_000


@pytest.fixture(scope="module")
def small_chunks(make_recording, tmp_path_factory) -> dict[str, Path]:
    """A simulated ROS2 MCAP rewritten in 64 KiB chunks, zstd-compressed and uncompressed."""
    src, root = make_recording("concrete", duration=3.0), tmp_path_factory.mktemp("chunks")
    return {name: logtools.rewrite(src, root / f"{name}.mcap", chunk_size=64 * 1024, compression=compression)
            for name, compression in (("zstd", CompressionType.ZSTD), ("none", CompressionType.NONE))}


def _all(path: Path) -> list:
    with open_recording(path) as rec:
        return list(rec.messages())


def _in_chunk(src: Path, chunk) -> set[tuple[str, int]]:
    """(topic, log time) of the messages that the chunk at `chunk.chunk_start_offset` holds."""
    with open(src, "rb") as f:
        summary = make_reader(f).get_summary()
        f.seek(chunk.chunk_start_offset)
        [record] = itertools.islice(StreamReader(f, skip_magic=True, emit_chunks=True).records, 1)
    return {(summary.channels[r.channel_id].topic, r.log_time) for r in breakup_chunk(record)
            if isinstance(r, McapMessage)}


def _imu_values(messages) -> list[tuple[int, int, float]]:
    return [(m.log_time_ns, stamp_ns(m.msg.header), m.msg.linear_acceleration.z) for m in messages if m.topic == IMU]


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_a_flipped_byte_in_a_chunk_loses_that_chunk_only(small_chunks, tmp_path, compression):
    src = small_chunks[compression]
    chunks = logtools.mcap_chunks(src)
    assert len(chunks) >= 5
    bad = chunks[2]
    path = logtools.flip_byte(src, tmp_path / "flipped.mcap", bad.chunk_start_offset + bad.chunk_length // 2)
    whole, held = _all(src), _in_chunk(src, bad)
    lost = [m for m in whole if (m.topic, m.log_time_ns) in held]
    with open_recording(path) as rec:
        [warning] = rec.warnings
        got = list(rec.messages())
        assert rec.warnings == [warning]  # reading it again says nothing new
        assert sum(t.count for t in rec.topics) == len(whole) - len(lost)
    start = (bad.message_start_time - chunks[0].message_start_time) / S
    end = (bad.message_end_time - chunks[0].message_start_time) / S
    assert warning.startswith(f"damaged: the chunk at byte {bad.chunk_start_offset} ({start:.2f}-{end:.2f} s from "
                              "the log's start) ")
    assert warning.endswith(f"; its {len(lost)} messages are skipped")
    if compression == "none":
        assert "fails its CRC check" in warning
    # every other message comes through intact, in order
    kept = [m for m in whole if m not in lost]
    assert [(m.topic, m.log_time_ns) for m in got] == [(m.topic, m.log_time_ns) for m in kept]
    assert _imu_values(got) == _imu_values(kept)


def test_a_damaged_chunk_in_a_file_without_summary_is_skipped_by_the_scan(small_chunks, tmp_path):
    src = small_chunks["zstd"]
    chunks = logtools.mcap_chunks(src)
    data = bytearray(src.read_bytes()[: chunks[-1].chunk_start_offset])  # cut before the last chunk
    data[chunks[1].chunk_start_offset + chunks[1].chunk_length // 2] ^= 0xFF
    path = tmp_path / "cut_and_flipped.mcap"
    path.write_bytes(bytes(data))
    whole, held, cut = _all(src), _in_chunk(src, chunks[1]), _in_chunk(src, chunks[-1])
    lost = [m for m in whole if (m.topic, m.log_time_ns) in held]
    kept = [m for m in whole if (m.topic, m.log_time_ns) not in held | cut]
    with open_recording(path) as rec:
        assert [w.split(" (")[0] for w in rec.warnings] == [
            f"damaged: the chunk at byte {chunks[1].chunk_start_offset}",
            f"truncated: recovered {len(kept)} messages from the first {chunks[-1].chunk_start_offset} of "
            f"{len(data)} bytes; the rest is lost"]
        assert f"its {len(lost)} messages are skipped" in rec.warnings[0]
        assert _imu_values(rec.messages()) == _imu_values(kept)


def test_a_summary_that_fails_its_crc_is_not_believed(small_chunks, tmp_path):
    src = small_chunks["zstd"]
    path = logtools.edit_statistics(src, tmp_path / "edited.mcap", IMU, 1000, fix_crc=False)
    with open_recording(src) as rec:
        truth = rec.topics
    with open_recording(path) as rec:
        assert rec.warnings == ["damaged: the summary section fails its CRC check, so it is ignored; what is shown "
                                "comes from a pass over the records"]
        assert rec.topics == truth


def test_statistics_that_disagree_with_the_message_indexes_are_reported(small_chunks, tmp_path):
    src = small_chunks["zstd"]
    path = logtools.edit_statistics(src, tmp_path / "edited.mcap", IMU, 1000, fix_crc=True)
    with open_recording(src) as rec:
        truth, n = rec.topics, sum(t.count for t in rec.topics)
    imu = next(t for t in truth if t.name == IMU)
    with open_recording(path) as rec:
        [warning] = rec.warnings
        assert rec.topics == truth  # counts and times from the indexes
    assert warning == ("damaged: the summary's Statistics record disagrees with the chunks' message indexes: it says "
                       f"{imu.count + 1000} messages on {IMU} (the indexes list {imu.count}); {n + 1000} messages in "
                       f"all (the indexes list {n}); counts and times shown are the indexes'")
    assert main(["inspect", str(path)]) == 1


def test_a_message_that_does_not_decode_is_skipped_with_a_warning(tmp_path):
    path, store = tmp_path / "bad_message.mcap", typestore(2)
    msgdef, _ = store.generate_msgdef("sensor_msgs/msg/Imu", ros_version=2)
    with open(path, "wb") as f:
        writer = McapWriter(f, compression=CompressionType.NONE)
        writer.start(profile="ros2", library="test")
        channel = writer.register_channel("/imu", "cdr", writer.register_schema("sensor_msgs/msg/Imu", "ros2msg",
                                                                                msgdef.encode()))
        for i in range(10):
            t = T0 + i * 5 * MS
            msg = build(store, "sensor_msgs/msg/Imu", {"header": {"stamp": stamp(t)}, "linear_acceleration": {"z": i}})
            data = bytes(store.serialize_cdr(msg, msg.__msgtype__)) if i not in (3, 6) else b"\x00\x01"
            writer.add_message(channel, log_time=t, publish_time=t, data=data)
        writer.finish()
    with open_recording(path) as rec:
        assert rec.warnings == []
        got = list(rec.messages())
        assert [m.msg.linear_acceleration.z for m in got] == [0, 1, 2, 4, 5, 7, 8, 9]
        # the reason is the decoder's own words (rosbags' for ROS2 CDR)
        assert rec.warnings == ["damaged: 2 messages on /imu do not decode (the first at 0.01 s: Invalid or "
                                "unsupported CDR encapsulation.); skipped"]
    assert "\n" not in rec.warnings[0]


def test_one_absurd_log_time_is_left_out_of_the_span(make_recording, tmp_path):
    src = make_recording("concrete", duration=3.0)
    path = logtools.log_time_outlier(IMU, 100, 7_500_000_000 * S)(src, tmp_path / "outlier.mcap")
    with open_recording(src) as rec:
        truth = {t.name: t for t in rec.topics}
        start, end = rec.start_ns, rec.end_ns
    info = inspect_recording(path)
    assert (info["start_ns"], info["end_ns"]) == (start, end)
    assert info["duration_s"] == pytest.approx((end - start) / S)
    n = sum(t.count for t in truth.values())
    assert info["warnings"] == [f"log time outliers: 1 message (1 on {IMU}) logged up to 7.5e+09 s away from the "
                                f"other {n - 1}; start, end and duration span the others ({(end - start) / S:.3f} s)"]
    imu = next(t for t in info["topics"] if t["name"] == IMU)
    assert (imu["count"], imu["first_ns"], imu["last_ns"]) == (truth[IMU].count, truth[IMU].first_ns,
                                                                truth[IMU].last_ns)
    assert imu["rate_hz"] == pytest.approx((truth[IMU].count - 1) / info["duration_s"])  # over the recording's span
    assert imu["span_s"] == pytest.approx((truth[IMU].last_ns - truth[IMU].first_ns) / S)
    with open_recording(path) as rec:
        assert len(list(rec.messages())) == n  # the message itself is still there, last in log-time order
    assert main(["inspect", str(path)]) == 0  # readable, as recorded; the warning says what the span means


def test_the_consistent_span_keeps_slow_starts_and_pauses():
    busy = T0 + np.arange(3000) * 5 * MS  # 15 s at 200 Hz
    assert consistent_span(busy) == consistent_span(np.concatenate([busy, busy[::-1]]))
    slow_start = T0 - 120 * S + np.arange(0, 120, 2) * S  # 60 messages over the 2 minutes before
    assert consistent_span(np.concatenate([slow_start, busy])).first_ns == slow_start[0]
    paused = np.concatenate([busy, busy + 600 * S])  # a 10-minute pause between two halves
    assert consistent_span(paused).last_ns == busy[-1] + 600 * S
    clock_zero = np.concatenate([np.array([0, 5 * MS]), busy])  # two messages before the clock was set
    assert consistent_span(clock_zero).first_ns == T0
    late = np.concatenate([busy, [busy[-1] + 5 * 60 * S]])  # five minutes after a 15-s log
    assert consistent_span(late).last_ns == busy[-1]
    assert consistent_span(np.array([T0, T0 + 10**18])).last_ns == T0 + 10**18  # two messages: nothing to judge


def _bag_truth(path: Path, cut: int) -> tuple[list[tuple[str, int]], int]:
    """(topic, log time) of the messages in the chunks that end before byte `cut`, per rosbags' own index."""
    with Bag1Reader(path) as reader:
        out = [(c.topic, e.time)
               for c in reader.connections for e in reader.indexes[c.id]
               if reader.chunks[e.chunk_pos].datapos + reader.chunks[e.chunk_pos].datasize <= cut]
        complete = sum(ch.datapos + ch.datasize <= cut for ch in reader.chunks.values())
    return sorted(out, key=lambda x: x[1]), complete


@pytest.mark.parametrize("compression", ["none", "bz2", "lz4"])
def test_a_truncated_bag_recovers_its_complete_chunks(make_recording, tmp_path, compression, capsys):
    src = logtools.rebag(make_recording("concrete", duration=3.0, fmt="bag"), tmp_path / "small.bag", compression)
    data = src.read_bytes()
    path, cut = tmp_path / "cut.bag", int(len(data) * 0.6)
    path.write_bytes(data[:cut])
    truth, k = _bag_truth(src, cut)
    with Bag1Reader(src) as reader:
        listed = len(reader.chunks)
    assert 0 < k < listed
    with open_recording(path) as rec:
        [warning] = rec.warnings
        got = list(rec.messages())
        assert sum(t.count for t in rec.topics) == len(truth)
        assert (rec.start_ns, rec.end_ns) == (truth[0][1], max(t for _, t in truth))
    span = (max(t for _, t in truth) - truth[0][1]) / S
    assert warning == (f"truncated: recovered {len(truth)} messages in {k} complete chunks up to {span:.2f} s "
                       f"(the bag header lists {listed}); the rest is lost")
    assert sorted((m.topic, m.log_time_ns) for m in got) == sorted(truth)
    assert [m.log_time_ns for m in got] == sorted(m.log_time_ns for m in got)
    recovered = {(m.topic, m.log_time_ns) for m in got}
    assert _imu_values(got) == _imu_values(m for m in _all(src) if (m.topic, m.log_time_ns) in recovered)
    assert main(["inspect", str(path)]) == 1
    out = capsys.readouterr()
    assert f"messages:    {len(truth)}" in out.out and "truncated: recovered" in out.err


def test_a_bag_cut_inside_its_first_chunk_is_a_one_line_error(make_recording, tmp_path):
    data = make_recording("concrete", duration=3.0, fmt="bag").read_bytes()
    path = tmp_path / "stub.bag"
    path.write_bytes(data[:6000])  # the bag header and a little of the first chunk
    with pytest.raises(WorkbenchError) as info:
        open_recording(path)
    assert str(info.value) == f"{path}: truncated before the end of its first chunk: no message to recover"


def test_error_text_has_no_tuple_reprs():
    assert one_line(ValueError("Bag index looks damaged: ('Header could not be read from file.',)")) == (
        "Bag index looks damaged: Header could not be read from file.")
    assert one_line(ValueError("first", "second")) == "first; second"
    assert one_line(KeyError("index_pos")) == "missing key: index_pos"
    for path in Path("workbench/ros").glob("*.py"):  # no message built from an exception's args or repr
        text = path.read_text()
        assert not re.search(r"WorkbenchError\(f?\"[^\"]*\{(exc|err|e)(\.args)?(!r)?\}", text), path


def test_reading_a_ros1_mcap_leaves_nothing_in_tmpdir(make_recording, tmp_path, monkeypatch):
    src = make_recording("concrete", duration=2.0, fmt="mcap-ros1")
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    monkeypatch.setenv("TMPDIR", str(tmp))
    monkeypatch.setattr(tempfile, "tempdir", None)  # tempfile caches the folder it found first
    path_before = list(sys.path)
    with open_recording(src) as rec:
        got = list(rec.messages())
    assert list(tmp.iterdir()) == [] and sys.path == path_before
    imu = [m for m in got if m.topic == IMU]
    assert len(imu) > 100 and type(imu[0].msg).__name__ == "_sensor_msgs__Imu"
    assert stamp_ns(imu[0].msg.header) < imu[0].log_time_ns and imu[0].msg.linear_acceleration.z > 5


def test_inspect_reads_the_summary_only_unless_verify(small_chunks, tmp_path, capsys):
    """Like `mcap info`, `inspect` believes an indexed MCAP's summary (its CRC checked) without decompressing a
    chunk; --verify decompresses every chunk and checks its CRC, and so does every other reader at open."""
    src = small_chunks["none"]
    bad = logtools.mcap_chunks(src)[2]
    path = logtools.flip_byte(src, tmp_path / "flipped.mcap", bad.chunk_start_offset + bad.chunk_length // 2)
    whole, held = _all(src), _in_chunk(src, bad)
    fast = inspect_recording(path)
    assert fast["warnings"] == [] and fast["n_messages"] == len(whole)
    assert main(["inspect", str(path)]) == 0
    capsys.readouterr()
    assert main(["inspect", str(path), "--verify"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith(f"workbench inspect: warning: {path}: damaged: the chunk at byte "
                                               f"{bad.chunk_start_offset} (")
    assert err[0].endswith(f"fails its CRC check; its {len(held)} messages are skipped")
    assert inspect_recording(path, verify=True)["n_messages"] == len(whole) - len(held)


def test_a_chunk_damaged_behind_inspects_fast_path_is_still_caught_by_ingest(make_recording, tmp_path):
    src = logtools.rewrite(make_recording("concrete", duration=6.0), tmp_path / "chunks.mcap", chunk_size=256 * 1024)
    bad = logtools.mcap_chunks(src)[1]
    path = logtools.flip_byte(src, tmp_path / "flipped.mcap", bad.chunk_start_offset + bad.chunk_length // 2)
    assert main(["inspect", str(path)]) == 0
    assert main(["ingest", str(path), "--terrain", "concrete", "--out", str(tmp_path / "ds"), "--quiet"]) == 0
    [source] = json.loads((tmp_path / "ds" / "info.json").read_text())["sources"]
    assert [w for w in source["warnings"] if w.startswith("damaged:")] == [
        next(w for w in inspect_recording(path, verify=True)["warnings"] if w.startswith("damaged:"))]
    assert f"the chunk at byte {bad.chunk_start_offset} (" in source["warnings"][0]


def _garbled_index(src: Path, dst: Path) -> Path:
    """A copy of a ROS1 bag with everything from its index on (where its header says) replaced by noise."""
    data = bytearray(src.read_bytes())
    index_pos = scan_bag(src).index_pos
    assert 0 < index_pos < len(data)
    data[index_pos:] = np.random.default_rng(3).integers(0, 256, len(data) - index_pos, dtype=np.uint8).tobytes()
    dst.write_bytes(bytes(data))
    return dst


def test_a_bag_whose_index_is_garbage_is_rebuilt_and_says_nothing_is_lost(make_recording, tmp_path, capsys):
    src = logtools.rebag(make_recording("concrete", duration=3.0, fmt="bag"), tmp_path / "small.bag", "lz4")
    path = _garbled_index(src, tmp_path / "garbled.bag")
    whole = _all(src)
    with Bag1Reader(src) as reader:
        k = len(reader.chunks)
    assert k > 1
    with open_recording(path) as rec:
        [warning] = rec.warnings
        got = list(rec.messages())
    assert re.fullmatch(rf"damaged: the bag's index does not read \(.+\); it was rebuilt from the {k} chunks, which "
                        rf"hold all {len(whole)} messages: nothing is lost", warning), warning
    assert "lost" not in warning.replace("nothing is lost", "")
    assert [(m.topic, m.log_time_ns) for m in got] == [(m.topic, m.log_time_ns) for m in whole]
    assert _imu_values(got) == _imu_values(whole)
    assert main(["inspect", str(path)]) == 1  # still a damaged file: other tools cannot read it
    assert "nothing is lost" in capsys.readouterr().err
