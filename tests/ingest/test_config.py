"""Ingest settings: a bad one is a one-line error naming it by its TOML path; recordings are closed after use."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from tests.cli_helpers import one_line_error, run
from workbench.config import load_config
from workbench.errors import WorkbenchError
from workbench.ingest import pipeline
from workbench.ingest.config import IngestConfig, SamplingConfig, TopicMap
from workbench.ingest.features import FeatureConfig
from workbench.ingest.pipeline import Labels, ingest_recording

RECORDINGS = Path(__file__).resolve().parents[2] / "recordings"

BAD = [
    (SamplingConfig(spacing_m=-1.0), "sampling.spacing_m must be at least 0.01 m, not -1"),
    (SamplingConfig(n_views=0), "sampling.n_views must be 1-64, not 0"),
    (SamplingConfig(patch_px=4), "sampling.patch_px must be 8-512, not 4"),
    (SamplingConfig(max_empty_fraction=1.0), "sampling.max_empty_fraction must be in [0, 1), not 1"),
    (SamplingConfig(max_travel_back_m=0.0), "sampling.max_travel_back_m must be positive, not 0"),
    (FeatureConfig(window_s=-0.5), "features.window_s must be positive, not -0.5"),
    (FeatureConfig(slow_bands=(3.0, 1.5)), "features.slow_bands must be increasing, at least two edges, not [3, 1.5]"),
    (FeatureConfig(inertial_bands=(0.5, 150.0)),
     "features.inertial_bands must be below the Nyquist frequency of features.inertial_rate_hz (100 Hz), "
     "not [0.5, 150]"),
]


@pytest.mark.parametrize("table,message", BAD, ids=[m.split(" ")[0] for _, m in BAD])
def test_a_bad_setting_is_named_by_its_toml_path(table, message):
    name = "sampling" if isinstance(table, SamplingConfig) else "features"
    config = dataclasses.replace(IngestConfig(), **{name: table})
    with pytest.raises(WorkbenchError) as info:
        config.validate()
    assert str(info.value) == message


@pytest.mark.parametrize("text,message", [
    ('[topics]\nimage = "/cam"\n', "unknown setting 'topics.image'; known: camera, camera_info, imu, joints, feet, "
                                    "odometry, tf, tf_static"),
    ('topics = "/cam"\n', "setting 'topics' must be a table"),
    ("[topics]\ncamera = 3\n", "setting 'topics.camera' has the wrong type (int)")])
def test_a_setting_is_named_by_its_whole_toml_path_in_quotes(tmp_path, text, message):
    toml = tmp_path / "ingest.toml"
    toml.write_text(text)
    with pytest.raises(WorkbenchError) as info:
        load_config(IngestConfig, toml)
    assert str(info.value) == f"{toml}: {message}"


def test_the_defaults_are_valid():
    IngestConfig().validate()


def test_a_bad_setting_in_the_toml_file_is_a_one_line_error(tmp_path):
    toml = tmp_path / "ingest.toml"
    toml.write_text("[sampling]\nspacing_m = -1\n")
    res = run("ingest", RECORDINGS / "concrete_day.mcap", "--out", tmp_path / "ds", "--topics", toml, "--quiet")
    one_line_error(res, "sampling.spacing_m must be at least 0.01 m, not -1")
    assert not (tmp_path / "ds").exists()


def test_ingest_closes_the_recording_when_it_fails(tmp_path, monkeypatch):
    closed: list[Path] = []
    real_open = pipeline.open_recording

    def tracked(path):
        rec = real_open(path)
        close = rec.close
        rec.close = lambda: (closed.append(rec.path), close())[1]
        return rec

    monkeypatch.setattr(pipeline, "open_recording", tracked)
    bag = RECORDINGS / "grass_day.bag"
    config = IngestConfig(topics=TopicMap(camera="/nope/image/compressed"))
    with pytest.raises(WorkbenchError, match="topics.camera is /nope/image/compressed, but the log has no such"):
        ingest_recording(bag, tmp_path / "ds", config, Labels(), "0")
    assert closed == [bag]
