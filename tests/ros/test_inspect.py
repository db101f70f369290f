"""inspect_recording gives the same summary for every format; format_inspect prints it as a table."""

from __future__ import annotations

import json

import pytest

from workbench.errors import WorkbenchError
from workbench.ros.inspect import format_inspect, inspect_recording, iso_utc
from workbench.ros.writer import RecordingWriter

from .test_reader import (
    ALL_FORMATS,
    ATTACHMENTS,
    METADATA,
    MS,
    T0,
    expected_topics,
    recordings,  # noqa: F401  (the fixture)
    sample,
    write_chunky_mcap,
)

KEYS = {"path", "format", "profile", "storage", "size_bytes", "duration_s", "start_ns", "end_ns", "start_iso",
        "end_iso", "n_messages", "topics", "metadata", "attachments", "warnings"}


def test_inspect_mcap(recordings):  # noqa: F811
    info = inspect_recording(recordings["mcap"])
    assert set(info) == KEYS
    assert (info["format"], info["profile"], info["storage"]) == ("mcap", "ros2", None)
    assert info["size_bytes"] == recordings["mcap"].stat().st_size
    assert info["n_messages"] == len(sample())
    assert info["start_ns"] == T0 and info["end_ns"] == T0 + 166 * MS
    assert info["duration_s"] == pytest.approx(0.166)
    assert info["start_iso"] == "2023-11-14T22:13:20.000000000Z"
    assert info["end_iso"] == "2023-11-14T22:13:20.166000000Z"
    topics = {t["name"]: t for t in info["topics"]}
    # rates over the recording's span (0.166 s), each topic's own span beside: the IMU's 20 messages span 0.095 s
    assert topics["/imu"]["rate_hz"] == pytest.approx(19 / 0.166)
    assert topics["/imu"]["span_s"] == pytest.approx(0.095)
    assert topics["/camera/camera_info"]["rate_hz"] == pytest.approx(1 / 0.166)
    assert topics["/camera/camera_info"]["span_s"] == pytest.approx(0.1)
    assert topics["/tf_static"]["rate_hz"] is None  # a single message has no rate
    assert topics["/feet"]["msgtype"] == "spot_msgs/msg/FootStateArray"
    assert info["metadata"] == METADATA
    assert info["attachments"] == [{"name": n, "size": len(d)} for n, d in ATTACHMENTS.items()]
    assert info["warnings"] == []
    json.dumps(info)  # plain JSON all through


@pytest.mark.parametrize("fmt", ALL_FORMATS)
def test_inspect_agrees_across_formats(recordings, fmt):  # noqa: F811
    info = inspect_recording(recordings[fmt])
    assert [(t["name"], t["msgtype"], t["count"], t["first_ns"], t["last_ns"]) for t in info["topics"]] == [
        (t.name, t.msgtype, t.count, t.first_ns, t.last_ns) for t in expected_topics()]
    assert info["n_messages"] == len(sample()) and info["duration_s"] == pytest.approx(0.166)
    if recordings[fmt].is_dir():
        assert info["size_bytes"] == sum(p.stat().st_size for p in recordings[fmt].iterdir())


def test_format_inspect_table(recordings):  # noqa: F811
    text = format_inspect(inspect_recording(recordings["mcap-ros1"]))
    assert "profile ros1" in text and "messages:    52" in text
    imu_line = next(line for line in text.splitlines() if line.strip().startswith("/imu "))
    assert imu_line.split() == ["/imu", "sensor_msgs/msg/Imu", "20", "114.46", "Hz", "0.095", "s"]
    tf_static = next(line for line in text.splitlines() if line.strip().startswith("/tf_static"))
    assert tf_static.split()[-3:] == ["-", "0.000", "s"]  # one message: no rate, a span of 0
    assert "robot:" in text and "site: ahg" in text and "calib.yaml" in text and "256 B" in text


def test_long_metadata_clipped_in_table_but_whole_in_json(tmp_path):
    long_value = "grass, then gravel; " * 20
    with RecordingWriter(tmp_path / "meta.mcap") as writer:
        writer.add_metadata("notes", {"long": long_value, "multi": "line one\nline two"})
    info = inspect_recording(tmp_path / "meta.mcap")
    assert info["metadata"]["notes"]["long"] == long_value
    assert long_value in json.dumps(info)
    text = format_inspect(info)
    line = next(line for line in text.splitlines() if "long:" in line)
    assert line.endswith("...") and len(line.split("long: ", 1)[1]) == 100
    assert "multi: line one line two" in text
    assert info["n_messages"] == 0 and info["duration_s"] is None and info["start_iso"] is None
    assert "warning:" in text and "no messages" in text


def test_truncated_recording_warning_shows(tmp_path):
    path = tmp_path / "cut.mcap"
    write_chunky_mcap(path, 300)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    info = inspect_recording(path)
    assert 0 < info["n_messages"] < 300 and info["size_bytes"] == len(data) // 2
    assert info["warnings"][0].startswith("truncated:")
    assert "warning:     truncated: recovered" in format_inspect(info)


def test_inspect_bad_input_raises_workbench_error(tmp_path):
    (tmp_path / "junk.mcap").write_bytes(b"definitely not a recording")
    with pytest.raises(WorkbenchError, match="junk.mcap: not an MCAP file or ROS bag"):
        inspect_recording(tmp_path / "junk.mcap")


def test_iso_utc_keeps_nanoseconds():
    assert iso_utc(T0 + 123_456_789) == "2023-11-14T22:13:20.123456789Z"
    assert iso_utc(None) is None
