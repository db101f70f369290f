"""Fail fast: recordings whose feature groups differ (a spot_ros2 log without IMU or foot terrain among paper-profile
logs) are refused before any is ingested, naming them and their groups; appending such a recording to a dataset
is refused the same way, the dataset left as it was."""

from __future__ import annotations

import os
from pathlib import Path

from tests.cli_helpers import invoke, one_line_error, run
from workbench.datasets import load
from workbench.ingest.config import IngestConfig
from workbench.ingest.groups import expected_groups
from workbench.ingest.topics import resolve
from workbench.ros.reader import open_recording

ROOT = Path(__file__).resolve().parents[2] / "recordings"
PAPER = "feet=on, inertial=on, joints=on"
SPOT_ROS2 = "feet=off, inertial=off, joints=on"


def test_recordings_with_other_feature_groups_are_refused_before_any_work(tmp_path):
    day, ros2 = ROOT / "concrete_day.mcap", ROOT / "concrete_spot_ros2.mcap"
    res = run("ingest", day, ros2, day, "--out", tmp_path / "ds")
    line = one_line_error(res)
    assert line == (f"workbench ingest: error: the recordings' feature groups differ, so they cannot form one dataset: "
                    f"{day}, {day} ({PAPER}) vs {ros2} ({SPOT_ROS2}); ingest each kind into a dataset of its own")
    assert os.listdir(tmp_path) == []  # not even the folder the shards would have been built in


def test_appending_a_recording_of_other_groups_is_refused_and_the_dataset_kept(make_recording, tmp_path):
    paper = make_recording("concrete", duration=6.0, seed=5)
    ros2 = make_recording("concrete", duration=6.0, seed=5, profile="spot_ros2")
    out = tmp_path / "ds"
    assert invoke("ingest", paper, "--out", out, "--quiet").returncode == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    with open_recording(paper) as rec:  # what the check foresees is what ingest recorded
        assert expected_groups(rec, resolve(rec, IngestConfig().topics)) == load(out).info.features.groups
    line = one_line_error(invoke("ingest", ros2, "--out", out, "--append"))
    assert line == (f"workbench ingest: error: the recordings' feature groups differ, so they cannot form one dataset: "
                    f"{out} ({PAPER}) vs {ros2} ({SPOT_ROS2}); ingest each kind into a dataset of its own")
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert sorted(os.listdir(tmp_path)) == ["ds"]
