"""Damaged recordings give one-line errors (or what could be recovered, with a warning); a bug in the reading
code is not mistaken for damage: it propagates with its traceback."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest
from ruamel.yaml import YAML

from workbench.errors import WorkbenchError
from workbench.ros import mcap_reader
from workbench.ros.reader import TopicStats, open_recording
from workbench.ros.writer import sidecar_path

from .test_reader import (
    expected_topics,
    recordings,  # noqa: F401  (the fixture)
    write_chunky_mcap,
)


def test_topic_stats_merge_adds_counts_and_widens_the_span():
    a = TopicStats("sensor_msgs/msg/Imu", 2, 10, 20)
    assert a.merge(TopicStats("", 3, 5, 15)) == TopicStats("sensor_msgs/msg/Imu", 5, 5, 20)
    assert a.merge(TopicStats("other/msg/Type", 0, None, None)) == a  # the type first met stays
    assert TopicStats("", 0, None, None).merge(TopicStats("", 1, 7, 7)) == TopicStats("", 1, 7, 7)


@pytest.fixture
def cut_mcap(tmp_path) -> Path:
    """An MCAP cut short, so that opening it scans its records."""
    path = tmp_path / "cut.mcap"
    write_chunky_mcap(path, 300)
    path.write_bytes(path.read_bytes()[:20_000])
    with open_recording(path) as rec:
        assert rec.warnings[0].startswith("truncated:") and rec.topics[0].count > 0
    return path


def _raise(exc: type[Exception]):
    def fail(*args, **kwargs):
        raise exc("a bug in the reading code")

    return fail


@pytest.mark.parametrize("exc", [TypeError, AttributeError, NameError])
def test_a_bug_while_scanning_an_mcap_is_not_reported_as_truncation(cut_mcap, monkeypatch, exc):
    monkeypatch.setattr(mcap_reader, "breakup_chunk", _raise(exc))
    with pytest.raises(exc, match="a bug in the reading code"):
        open_recording(cut_mcap)


@pytest.mark.parametrize("exc", [TypeError, AttributeError])
def test_a_bug_while_reading_the_summary_does_not_fall_back_to_a_scan(recordings, monkeypatch, exc):  # noqa: F811
    monkeypatch.setattr(mcap_reader, "read_index", _raise(exc))
    with pytest.raises(exc, match="a bug in the reading code"):
        open_recording(recordings["mcap"])


@pytest.mark.parametrize("fmt", ["mcap", "mcap-ros1", "cut"])
def test_a_bug_in_a_decoder_propagates_from_messages(recordings, cut_mcap, monkeypatch, fmt):  # noqa: F811
    monkeypatch.setattr(mcap_reader._McapSource, "_decoder", lambda self, schema, channel: _raise(TypeError))
    with open_recording(cut_mcap if fmt == "cut" else recordings[fmt]) as rec:
        with pytest.raises(TypeError, match="a bug in the reading code"):
            list(rec.messages())


@pytest.mark.parametrize("fmt", ["bag", "ros2-sqlite3", "ros2-mcap"])
def test_a_bug_in_bag_deserialization_propagates_from_messages(recordings, monkeypatch, fmt):  # noqa: F811
    from rosbags.highlevel import AnyReader

    monkeypatch.setattr(AnyReader, "deserialize", _raise(TypeError))
    with open_recording(recordings[fmt]) as rec:
        with pytest.raises(TypeError, match="a bug in the reading code"):
            list(rec.messages())


def _edit_metadata(folder: Path, change) -> None:
    yaml = YAML(typ="safe")
    info = yaml.load((folder / "metadata.yaml").read_text())
    change(info["rosbag2_bagfile_information"])
    with open(folder / "metadata.yaml", "w") as f:
        yaml.dump(info, f)


MISTYPED = {
    "files": (lambda b: b.update(files="x"), "files is not a list"),
    "custom_data": (lambda b: b.update(custom_data=[1]), "custom_data is not a mapping"),
    "duration": (lambda b: b["duration"].update(nanoseconds="long"), "duration.nanoseconds is not an integer"),
    "count": (lambda b: b["topics_with_message_count"][1].update(message_count="ten"),
              "topics_with_message_count[1].message_count is not an integer"),
    "name": (lambda b: b["topics_with_message_count"][0]["topic_metadata"].update(name=5),
             "topics_with_message_count[0].topic_metadata.name is not a string"),
    "type": (lambda b: b["topics_with_message_count"][2]["topic_metadata"].update(type=["x"]),
             "topics_with_message_count[2].topic_metadata.type is not a string"),
}


@pytest.mark.parametrize("case", sorted(MISTYPED))
def test_metadata_yaml_values_of_the_wrong_type_are_one_line_errors(recordings, tmp_path, case):  # noqa: F811
    folder = tmp_path / "bag"
    shutil.copytree(recordings["ros2-sqlite3"], folder)
    change, message = MISTYPED[case]
    _edit_metadata(folder, change)
    with pytest.raises(WorkbenchError) as info:
        open_recording(folder)
    assert str(info.value) == f"{folder}: metadata.yaml: {message}"


def test_metadata_yaml_with_a_missing_key_is_reported_by_rosbags(recordings, tmp_path):  # noqa: F811
    folder = tmp_path / "bag"
    shutil.copytree(recordings["ros2-mcap"], folder)
    _edit_metadata(folder, lambda b: b.pop("duration"))
    with pytest.raises(WorkbenchError, match="cannot read recording: .*duration"):
        open_recording(folder)


SIDECARS = {"list": [], "metadata-list": {"metadata": []}, "record-number": {"metadata": {"robot": 5}},
            "attachments-dict": {"attachments": {"a": 1}}, "attachment-string": {"attachments": ["calib.yaml"]},
            "no-base64": {"attachments": [{"name": "a"}]},
            "base64-number": {"attachments": [{"name": "a", "base64": 5}]},
            "bad-base64": {"attachments": [{"name": "a", "base64": "Zg"}]}}  # padding missing


@pytest.mark.parametrize("case", sorted(SIDECARS))
def test_a_sidecar_of_the_wrong_shape_is_ignored_with_a_warning(recordings, tmp_path, case):  # noqa: F811
    bag = tmp_path / "s.bag"
    shutil.copy(recordings["bag"], bag)
    sidecar_path(bag).write_text(json.dumps(SIDECARS[case]))
    with open_recording(bag) as rec:
        assert rec.metadata == {} and rec.attachments == {} and rec.topics == expected_topics()
        [warning] = rec.warnings
    assert warning.startswith(f"ignored unreadable {sidecar_path(bag).name}: ")

