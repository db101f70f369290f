"""Plain spot_ros2 logs (no IMU, a raw mono8 camera, feet without terrain): the committed sample log ingests with
the inertial and feet groups absent, a spot_ros2 walk gives the paper profile's joint features, PATERN⁻ trains
and PATERN⁺ adapts on spot_ros2 data end to end, and a model trained with an IMU refuses spot_ros2 data."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tests.cli_helpers import one_line_error
from workbench.cli import main
from workbench.datasets import load
from workbench.ros.reader import open_recording
from workbench.ros.topics import SPOT_ROS2
from workbench.sim.camera import CameraRig
from workbench.sim.simulate import Rates

SAMPLE = Path(__file__).resolve().parents[2] / "recordings" / "concrete_spot_ros2.mcap"
# The sample log's camera (examples/spot_ros2_small.toml): raw frames hardly compress.
SMALL = {"rig": CameraRig(width=256, height=192), "rates": Rates(camera=10.0)}


def ingest(rec: Path, out: Path, *extra: str) -> Path:
    assert main(["ingest", str(rec), "--out", str(out), "--quiet", *extra]) == 0
    return out


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("spot_ros2")


@pytest.fixture(scope="module")
def sample_ds(work) -> Path:
    return ingest(SAMPLE, work / "concrete", "--terrain", "concrete")


@pytest.fixture(scope="module")
def grass_ds(make_recording, work) -> Path:
    return ingest(make_recording("grass", duration=8.0, seed=21, profile="spot_ros2", **SMALL), work / "grass",
                  "--terrain", "grass")


def test_sample_log_is_spot_ros2_and_ingests_without_inertial_and_feet(sample_ds):
    with open_recording(SAMPLE) as rec:
        topics = {t.name: t.msgtype for t in rec.topics}
        frame = next(m.msg for m in rec.messages([SPOT_ROS2.camera]))
    assert topics[SPOT_ROS2.camera] == "sensor_msgs/msg/Image" and frame.encoding == "mono8"
    assert "sensor_msgs/msg/Imu" not in topics.values()
    ds = load(sample_ds)
    assert ds.info.features.groups == {"inertial": False, "joints": True, "feet": False}
    assert ds.features.shape[1] == len(ds.feature_names) == 144  # 24 joint channels x (2 stats + 4 bands)
    assert all(n.startswith("joints.") for n in ds.feature_names)
    warnings = ds.info.sources[0].warnings
    assert any(w.startswith("inertial features absent") and "Imu" in w for w in warnings), warnings
    assert any(w.startswith("feet features absent") for w in warnings), warnings
    assert len(ds) >= 20 and ds.views.any(1).all()
    p = np.asarray(ds.patches)[ds.views].astype(int)
    assert (p[..., 0] == p[..., 1]).all() and (p[..., 1] == p[..., 2]).all(), "grey patches from mono8 frames"
    assert 40 < p.mean() < 220 and p.std() > 5, "lit ground, with texture"


def test_spot_ros2_walk_gives_the_paper_profiles_joint_features(make_recording, grass_ds, work):
    paper = load(ingest(make_recording("grass", duration=8.0, seed=21, **SMALL), work / "grass-paper"))
    ros2 = load(grass_ds)
    assert paper.info.features.groups == {"inertial": True, "joints": True, "feet": True}
    assert len(ros2) == len(paper)
    np.testing.assert_allclose(ros2.samples["time_s"], paper.samples["time_s"], atol=1e-9)
    keep = [paper.feature_names.index(n) for n in ros2.feature_names]
    np.testing.assert_allclose(ros2.features, paper.features[:, keep], rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(ros2.views, paper.views)
    # The patches are the grey of the colour ones, to JPEG's loss and rounding (grey is taken before the warp).
    grey = np.asarray(paper.patches)[paper.views].astype(float) @ [0.299, 0.587, 0.114]
    assert np.abs(np.asarray(ros2.patches)[ros2.views][..., 0] - grey).mean() < 3.0


@pytest.fixture(scope="module")
def ros2_model(sample_ds, grass_ds, work) -> Path:
    prefs = work / "prefs.toml"
    prefs.write_text('order = ["concrete", "grass"]\n')
    out = work / "patern-"
    assert main(["train", str(sample_ds), str(grass_ds), "--preferences", str(prefs), "--out", str(out),
                 "--epochs", "4", "--quiet"]) == 0  # adapt retrains with the same cap
    return out


def test_spot_ros2_data_trains_and_adapts_end_to_end(ros2_model, sample_ds, grass_ds, make_recording, work):
    meta = json.loads((ros2_model / "model.json").read_text())
    assert meta["feature_groups"] == {"inertial": False, "joints": True, "feet": False}
    assert len(meta["feature_names"]) == 144
    novel = make_recording("pebble_pavement", duration=7.0, seed=22, profile="spot_ros2", **SMALL)
    out, report = work / "patern+", work / "report.json"
    assert main(["adapt", str(ros2_model), "--known", str(sample_ds), str(grass_ds), "--novel", str(novel),
                 "--out", str(out), "--report", str(report), "--force", "--quiet"]) == 0  # the recording ingested
    plus = json.loads((out / "model.json").read_text())
    assert plus["stage"] == "patern+" and plus["feature_names"] == meta["feature_names"]
    rep = json.loads(report.read_text())
    assert rep["retrained"] and rep["clusters"], "the novel pavement was found and decided on"
    assert all(c["decision"] in ("extrapolated", "no_match") for c in rep["clusters"])


def test_a_model_trained_with_an_imu_refuses_spot_ros2_data(trained_model, known_datasets, sample_ds, capsys):
    code = main(["adapt", str(trained_model), "--known", *map(str, known_datasets), "--novel", str(sample_ds),
                 "--dry-run", "--quiet"])
    out, err = capsys.readouterr()
    one_line_error(subprocess.CompletedProcess([], code, out, err), str(sample_ds), "feature schemas",
                   "210 vs 144 features", "the data lacks the inertial, feet feature groups the model was trained with")
