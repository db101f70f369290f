"""Real recordings from other projects' recorders (recordings/THIRD_PARTY.md): what `inspect` says of each — per
topic counts, first and last log times, rates over the recording's span — is what rosbags reads from the same
files; rosbag2's service event channels are listed as skipped, with the reason, and everything else is read; a
real Husky's bag (IMU, odometry, GPS: no camera, no joints) is refused by `ingest` naming what it lacks."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import Reader as Rosbag2Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from tests.cli_helpers import error_with_topics, invoke, run
from workbench.ros.reader import open_recording

ROOT = Path(__file__).resolve().parents[2] / "recordings" / "third_party"
SERVICES = {storage: ROOT / "rosbag2" / storage / "bag_with_topics_and_service_events" for storage in ("mcap",
                                                                                                         "sqlite3")}
MCAP_ALONE = SERVICES["mcap"] / "bag_with_topics_and_service_events.mcap"
HUSKY = ROOT / "robot_localization" / "test1.bag"
SERVICE_TOPICS = {"/test_service1/_service_event", "/test_service2/_service_event"}
# what each file is read as by rosbags: its own folder (rosbags reads an MCAP inside a bag folder only)
FIXTURES = {"mcap-folder": (SERVICES["mcap"], SERVICES["mcap"]), "sqlite3-folder": (SERVICES["sqlite3"],
                                                                                    SERVICES["sqlite3"]),
            "mcap-alone": (MCAP_ALONE, SERVICES["mcap"]), "husky-bag": (HUSKY, HUSKY)}


def rosbags_topics(path: Path) -> dict[str, tuple[str, int, int | None, int | None]]:
    """topic -> (type, count, first, last log time) as rosbags reads `path`: with AnyReader where it opens it, else
    (rosbag2's MCAP bag, whose service channels' `.srv` definitions it cannot parse) with the rosbag2 reader that
    AnyReader wraps, which parses no definition."""
    try:
        reader: AnyReader | Rosbag2Reader = AnyReader([path])
        reader.open()
    except AnyReaderError:
        reader = Rosbag2Reader(path)
        reader.open()
    try:
        times: dict[str, list[int]] = {c.topic: [] for c in reader.connections}
        for conn, t, _ in reader.messages():
            times[conn.topic].append(t)
        out = {}
        for conn in reader.connections:
            t = times[conn.topic]
            assert len(t) == conn.msgcount  # the storage's own count agrees with the messages rosbags reads
            out[conn.topic] = (conn.msgtype, len(t), min(t, default=None), max(t, default=None))
        return out
    finally:
        reader.close()


def expected_summary(path: Path) -> dict:
    topics = rosbags_topics(path)
    start = min(f for _, _, f, _ in topics.values() if f is not None)
    end = max(last for _, _, _, last in topics.values() if last is not None)
    duration = (end - start) / 1e9
    rows = [{"name": name, "msgtype": msgtype, "count": n, "first_ns": first, "last_ns": last,
             "rate_hz": pytest.approx((n - 1) / duration, rel=1e-12) if n > 1 else None,
             "span_s": pytest.approx((last - first) / 1e9, rel=1e-12) if n else None,
             "skipped": "service event schema" if name in SERVICE_TOPICS else None}
            for name, (msgtype, n, first, last) in sorted(topics.items())]
    return {"start_ns": start, "end_ns": end, "duration_s": pytest.approx(duration, rel=1e-12),
            "n_messages": sum(r["count"] for r in rows), "topics": rows}


def test_rosbags_anyreader_refuses_the_mcap_bag_the_workbench_reads():
    """Why the workbench opens connections one at a time (workbench/ros/anyreader.py): one service fails them all."""
    with pytest.raises(AnyReaderError, match="Could not parse"):
        AnyReader([SERVICES["mcap"]]).open()


def test_inspect_several_files_each_summarised_as_rosbags_reads_them():
    """All four at once, through the command as a user runs it: one summary each, in the order given."""
    res = run("inspect", "--json", *(path for path, _ in FIXTURES.values()))
    assert res.returncode == 0, res.stderr
    summaries = json.loads(res.stdout)
    assert [s["path"] for s in summaries] == [str(path) for path, _ in FIXTURES.values()]
    assert [(s["format"], s["storage"], s["profile"]) for s in summaries] == [
        ("ros2-bag", "mcap", "ros2"), ("ros2-bag", "sqlite3", "ros2"), ("mcap", None, "ros2"), ("bag", None, "ros1")]
    for s, (_, as_read) in zip(summaries, FIXTURES.values()):
        want = expected_summary(as_read)
        assert {k: s[k] for k in want if k != "topics"} == {k: v for k, v in want.items() if k != "topics"}
        assert [{k: t[k] for k in want["topics"][0]} for t in s["topics"]] == want["topics"], s["path"]
        skipped = [f"skipped {t['name']} ({t['msgtype']}): service event schema; its messages are not read"
                   for t in want["topics"] if t["skipped"]]
        assert s["warnings"] == skipped, s["path"]
    # the Husky's rates, as its recorders ran: IMU 30 Hz, odometry 10 Hz, GPS 2.5 Hz
    husky = {t["name"]: round(t["rate_hz"], 1) for t in summaries[-1]["topics"]}
    assert husky == {"/imu/data": 30.0, "/husky_velocity_controller/odom": 10.0, "/fix": 2.5}


@pytest.mark.parametrize("storage", SERVICES)
def test_inspect_lists_the_service_channels_as_skipped(storage):
    res = invoke("inspect", SERVICES[storage])
    assert res.returncode == 0, res.stderr
    lines = res.stdout.splitlines()
    for topic in sorted(SERVICE_TOPICS):
        row = next(line for line in lines if line.startswith(f"  {topic} "))
        assert row.split()[1:3] == ["test_msgs/srv/BasicTypes_Event", "4"] and \
            row.endswith("  skipped: service event schema"), row
        assert f"warning:     skipped {topic} (test_msgs/srv/BasicTypes_Event): service event schema; its messages " \
               "are not read" in lines
    assert not [line for line in lines if line.startswith("  /test_topic") and "skipped" in line]


def _decoded_by_rosbags(path: Path) -> list[tuple[str, int, dict]]:
    """Every message of the topics that are not services, decoded by rosbags from each connection's own definition."""
    out = []
    with Rosbag2Reader(path) as reader:
        for conn, t, raw in reader.messages():
            if conn.topic in SERVICE_TOPICS:
                continue
            store = get_typestore(Stores.EMPTY)
            store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
            msg = store.deserialize_cdr(raw, conn.msgtype)
            out.append((conn.topic, t, {k: getattr(msg, k) for k in msg.__dataclass_fields__}))
    return sorted(out, key=lambda m: (m[1], m[0]))


@pytest.mark.parametrize("fixture", ["mcap-folder", "sqlite3-folder", "mcap-alone"])
def test_every_channel_but_the_services_is_read(fixture):
    path, as_read = FIXTURES[fixture]
    with open_recording(path) as rec:
        assert {t.name for t in rec.topics if t.skipped} == SERVICE_TOPICS
        got = [(m.topic, m.log_time_ns, {k: getattr(m.msg, k) for k in m.msg.__dataclass_fields__})
               for m in rec.messages()]
        assert list(rec.messages(sorted(SERVICE_TOPICS))) == []
    want = _decoded_by_rosbags(as_read)
    assert [topic for topic, _, _ in want] == ["/test_topic1", "/test_topic2"]
    assert got == want
    assert want[0][2]["string_value_default1"] == "Hello world!"  # the message's own values, not defaults of ours


def test_ingest_of_the_husky_bag_names_the_roles_it_lacks(tmp_path):
    """A wheeled robot with an IMU and odometry but no camera and no joint states: the Jackal's description finds
    its IMU and odometry and refuses it for the rest, naming the file; nothing is written."""
    out = tmp_path / "husky"
    line = error_with_topics(invoke("ingest", HUSKY, "--robot", "jackal", "--terrain", "concrete", "--out", out),
                             [str(HUSKY), "no camera", "camera_info (CameraInfo)", "joints (JointState)"],
                             ["/imu/data", "/husky_velocity_controller/odom", "/fix"])
    missing = line.split(f"{HUSKY}: ", 1)[1]
    assert "imu" not in missing.lower() and "odometry" not in missing.lower(), line
    assert list(tmp_path.iterdir()) == []
