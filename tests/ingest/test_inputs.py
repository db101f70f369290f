"""Ingest against the recordings met in the wild: ROS2 bag folders, raw and quirky images, spot_ros2 names,
feet without terrain, topic maps, damaged logs and bad inputs (one-line errors, nothing half-written).

Every input derives from a short simulated recording through `logtools` (mcap + rosbags, no hand-made CDR).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from tests.cli_helpers import error_with_topics, invoke, one_line_error, run
from workbench.cli import main
from workbench.datasets import load
from workbench.ros.reader import MCAP_MAGIC, open_recording
from workbench.sim.camera import CameraRig

from . import logtools as lt

DURATION = 8.0  # s: 2 s of feature window, then ~28 samples on grass


def ingest(recs, out: Path, *extra: str) -> Path:
    recs = recs if isinstance(recs, (list, tuple)) else [recs]
    assert main(["ingest", *map(str, recs), "--out", str(out), "--quiet", *map(str, extra)]) == 0
    return out


def assert_same_dataset(a, b) -> None:
    assert len(a) == len(b)
    assert a.feature_names == b.feature_names
    np.testing.assert_allclose(a.features, b.features, atol=1e-6, rtol=0)
    np.testing.assert_array_equal(a.views, b.views)
    np.testing.assert_array_equal(np.asarray(a.patches), np.asarray(b.patches))
    np.testing.assert_allclose(a.samples["time_s"], b.samples["time_s"], atol=1e-9)


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("inputs")


@pytest.fixture(scope="module")
def src(make_recording) -> Path:
    return make_recording("grass", duration=DURATION)


@pytest.fixture(scope="module")
def src_ds(src, work):
    return load(ingest(src, work / "src_ds"))


_counter = [0]


def derived(work: Path, src: Path, variant: lt.Variant, suffix: str = ".mcap") -> Path:
    _counter[0] += 1
    return variant(src, work / f"variant-{_counter[0]}{suffix}")


# ------------------------------------------------------------------------------------------ container formats


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_ros2_bag_folder_gives_the_same_dataset(src, src_ds, work, storage):
    bag = lt.to_rosbag2(src, work / f"bag-{storage}", storage)
    assert (bag / "metadata.yaml").is_file()
    ds = load(ingest(bag, work / f"ds-bag-{storage}"))
    assert ds.info.sources[0].format == "ros2-bag"
    assert_same_dataset(ds, src_ds)


# ------------------------------------------------------------------------------------------ image encodings


@pytest.mark.parametrize("encoding,pad", [("rgb8", 0), ("bgr8", 0), ("rgb8", 16)], ids=["rgb8", "bgr8", "rgb8-padded"])
def test_raw_image_gives_the_compressed_sources_patches(src, src_ds, work, encoding, pad):
    rec = derived(work, src, lt.compressed_to_raw(encoding, pad=pad))
    with open_recording(rec) as r:
        topics = {t.name: t.msgtype for t in r.topics}
    assert topics["/camera/rgb/image_raw"] == "sensor_msgs/msg/Image" and lt.CAMERA not in topics
    ds = load(ingest(rec, work / f"ds-{encoding}-{pad}"))
    # the same decoded pixels, whatever the transport: the same patches
    assert_same_dataset(ds, src_ds)


def test_mono8_image_ingests_grey(src, src_ds, work):
    ds = load(ingest(derived(work, src, lt.compressed_to_raw("mono8")), work / "ds-mono8"))
    assert len(ds) == len(src_ds)
    np.testing.assert_array_equal(ds.views, src_ds.views)
    np.testing.assert_allclose(ds.features, src_ds.features, atol=1e-6)
    p = np.asarray(ds.patches)[ds.views].astype(int)
    assert (p[..., 0] == p[..., 1]).all() and (p[..., 1] == p[..., 2]).all(), "grey patches"
    # and the grey of the colour patches, to rounding (grey is taken before the warp, not after)
    ref = np.asarray(src_ds.patches)[src_ds.views].astype(float) @ [0.299, 0.587, 0.114]
    assert np.abs(p[..., 0] - ref).mean() < 2.0


def test_jpeg_bytes_in_rgb8_image_quirk(src, src_ds, work):
    rec = derived(work, src, lt.jpeg_in_rgb8())
    ds = load(ingest(rec, work / "ds-quirk"))
    assert_same_dataset(ds, src_ds)


# ------------------------------------------------------------------------------------------ driver naming


def test_spot_ros2_topic_and_joint_names_need_no_topic_map(src, src_ds, work):
    rec = derived(work, src, lt.spot_ros2_names("spot"))
    with open_recording(rec) as r:
        names = {t.name for t in r.topics}
        joint_names = next(m.msg for m in r.messages(["/spot/joint_states"])).name
    assert set(lt.SPOT_ROS2_TOPICS.values()) <= names and not set(lt.SPOT_ROS2_TOPICS) & names
    assert "spot/front_left_hip_x" in joint_names
    ds = load(ingest(rec, work / "ds-spot-ros2"))
    assert_same_dataset(ds, src_ds)


@pytest.mark.parametrize("package", ["spot_msgs", "spot_ros2_msgs"])
def test_feet_without_terrain_ingest_without_feet_features(src, src_ds, work, package):
    rec = derived(work, src, lt.feet_without_terrain(package))
    with open_recording(rec) as r:
        feet = {t.name: t.msgtype for t in r.topics}[lt.FEET]
    assert feet == f"{package}/msg/FootStateArray"
    ds = load(ingest(rec, work / f"ds-noterrain-{package}"))
    assert ds.info.features.groups["feet"] is False
    assert ds.info.features.groups["inertial"] and ds.info.features.groups["joints"]
    assert ds.features.shape[1] < src_ds.features.shape[1]
    assert not any(n.startswith("feet.") for n in ds.feature_names)
    assert len(ds) == len(src_ds)
    keep = [src_ds.feature_names.index(n) for n in ds.feature_names]
    np.testing.assert_allclose(ds.features, src_ds.features[:, keep], atol=1e-6)
    assert any("feet" in w for w in ds.info.sources[0].warnings), ds.info.sources[0].warnings


def test_log_without_imu_ingests_without_inertial_features(src, src_ds, work):
    ds = load(ingest(derived(work, src, lt.drop_topic(lt.IMU)), work / "ds-noimu"))
    assert ds.info.features.groups == {"inertial": False, "joints": True, "feet": True}
    assert not any(n.startswith("inertial.") for n in ds.feature_names)
    assert len(ds) == len(src_ds)
    keep = [src_ds.feature_names.index(n) for n in ds.feature_names]
    np.testing.assert_allclose(ds.features, src_ds.features[:, keep], atol=1e-6)
    np.testing.assert_array_equal(np.asarray(ds.patches), np.asarray(src_ds.patches))
    assert any(w == "inertial features absent: no sensor_msgs/Imu topic" for w in ds.info.sources[0].warnings)


def test_log_without_feet_topic_ingests_without_feet_features(src, src_ds, work):
    ds = load(ingest(derived(work, src, lt.drop_topic(lt.FEET)), work / "ds-nofeet"))
    assert ds.info.features.groups["feet"] is False
    assert ds.features.shape[1] < src_ds.features.shape[1]
    assert len(ds) == len(src_ds)
    assert any("feet" in w for w in ds.info.sources[0].warnings), ds.info.sources[0].warnings


# ------------------------------------------------------------------------------------------ topic maps


@pytest.fixture(scope="module")
def ambiguous(src, work) -> Path:
    """Non-default names, and a second camera (with its camera_info) and a second IMU."""
    renamed = lt.rename_topics({lt.CAMERA: "/front/image/compressed", lt.CAMERA_INFO: "/front/camera_info",
                                lt.IMU: "/imu_a/data", lt.JOINTS: "/legs/state"})
    dup = lt.duplicate_topics({"/front/image/compressed": "/rear/image/compressed",
                               "/front/camera_info": "/rear/camera_info", "/imu_a/data": "/imu_b/data"})
    return lt.chain(renamed, dup)(src, work / "ambiguous.mcap")


def test_topic_map_resolves_renamed_and_duplicate_topics(ambiguous, src_ds, work):
    toml = work / "map.toml"
    toml.write_text('[topics]\ncamera = "/front/image/compressed"\nimu = "/imu_a/data"\n')
    ds = load(ingest(ambiguous, work / "ds-mapped", "--topics", toml))
    assert_same_dataset(ds, src_ds)


def test_several_cameras_without_a_topic_map_is_a_one_line_error(ambiguous, tmp_path):
    res = run("ingest", ambiguous, "--out", tmp_path / "ds", "--quiet")
    one_line_error(res, "ambiguous.mcap", "several camera topics", "/front/image/compressed",
                   "/rear/image/compressed", "topics.camera", "[topics] camera")
    assert os.listdir(tmp_path) == []


def test_topic_map_naming_a_missing_topic_is_a_one_line_error(src, tmp_path):
    toml = tmp_path / "map.toml"
    toml.write_text('[topics]\ncamera = "/nope/image/compressed"\n')
    out_parent = tmp_path / "out"
    out_parent.mkdir()
    res = run("ingest", src, "--out", out_parent / "ds", "--topics", toml, "--quiet")
    error_with_topics(res, [src.name, "topics.camera", "/nope/image/compressed", "no such topic"], [lt.CAMERA])
    assert os.listdir(out_parent) == []


# ------------------------------------------------------------------------------------------ bad inputs


def _labels(tmp: Path, text: str) -> Path:
    p = tmp / "labels.csv"
    p.write_text(text)
    return p


def _bad_case(name: str, tmp: Path, src: Path, work: Path, make_recording):
    """-> (argv after `ingest`, fragments the one error line must hold)."""
    if name == "empty":
        p = tmp / "empty.mcap"
        p.write_bytes(b"")
        return [p], ["empty.mcap", "empty"]
    if name == "random":
        p = tmp / "random.mcap"
        p.write_bytes(np.random.default_rng(0).integers(0, 256, 10_000, dtype=np.uint8).tobytes())
        return [p], ["random.mcap", "not an MCAP"]
    if name == "mcap-magic-then-garbage":
        p = tmp / "magic.mcap"
        p.write_bytes(MCAP_MAGIC + np.random.default_rng(1).integers(0, 256, 10_000, dtype=np.uint8).tobytes())
        return [p], ["magic.mcap", "not a readable MCAP"]
    if name == "no-camera-info":
        p = lt.drop_topic(lt.CAMERA_INFO)(src, tmp / "no_info.mcap")
        return [p], ["no_info.mcap", "no camera_info (CameraInfo) topic"]
    if name == "no-imu-no-joints":  # no proprioception at all: joints stay required, the absent IMU is said too
        p = lt.drop_topic(lt.IMU, lt.JOINTS)(src, tmp / "no_imu_joints.mcap")
        return [p], ["no_imu_joints.mcap", "no joints (", "optional imu ("]
    if name == "no-imu-unusable-joints":  # a joints topic without the 12 leg joints is no proprioception either
        p = lt.chain(lt.drop_topic(lt.IMU), lt.prefix_joint_names("arm_"))(src, tmp / "no_imu_arm.mcap")
        return [p], ["no_imu_arm.mcap", "/joint_states has none of the 12 joints of spot",
                     "it names arm_front_left_hip_x", "--robot"]
    if name == "no-imu-no-odometry":  # every missing role in the one line, not one per run
        p = lt.drop_topic(lt.IMU, lt.ODOM)(src, tmp / "no_imu_odom.mcap")
        return [p], ["no_imu_odom.mcap", "optional imu (", "odometry ("]
    if name == "no-role-but-feet":  # every required role missing: the error's line still fits 300 characters
        p = lt.drop_topic(lt.CAMERA, lt.CAMERA_INFO, lt.IMU, lt.JOINTS, lt.ODOM)(src, tmp / "only_feet.mcap")
        return [p], ["only_feet.mcap", "no camera (", "camera_info (", "joints (", "odometry (",
                     "topics (nor the optional imu ("]
    if name == "nan-orientation":
        p = lt.odometry_with_nan_orientation(50)(src, tmp / "nan_orientation.mcap")
        return [p], ["nan_orientation.mcap", "odom", "orientations"]
    if name == "nan-tf-rotation":
        p = lt.tf_with_nan_rotation()(src, tmp / "nan_tf.mcap")
        return [p], ["nan_tf.mcap", lt.TF_STATIC, "rotation"]
    if name == "camera-sees-sky":
        p = make_recording("grass", duration=6.0, rig=CameraRig(pitch_deg=-40.0))
        return [p], [p.name, "no samples"]
    if name == "nan-imu":
        p = lt.imu_with_nan(400)(src, tmp / "nan_imu.mcap")
        return [p], ["nan_imu.mcap", "NaN", lt.IMU]
    if name == "terrain-and-labels":
        lab = _labels(tmp, "start,end,terrain\n0,2,grass\n")
        return [src, "--terrain", "grass", "--labels", lab], ["--terrain", "--labels"]
    if name == "labels-overlap":
        lab = _labels(tmp, "start,end,terrain\n0,4,grass\n3,6,mud\n")
        return [src, "--labels", lab], ["labels.csv", "overlap"]
    if name == "labels-after-end":
        lab = _labels(tmp, "start,end,terrain\n0,2,grass\n20,30,mud\n")
        return [src, "--labels", lab], ["labels.csv", "after the end", src.name, "20"]
    if name == "labels-bad-header":
        lab = _labels(tmp, "begin,finish,terrain\n0,2,grass\n")
        return [src, "--labels", lab], ["labels.csv", "start,end,terrain"]
    raise KeyError(name)


BAD = ["empty", "random", "mcap-magic-then-garbage", "no-camera-info", "no-imu-no-joints", "no-imu-unusable-joints",
       "no-imu-no-odometry", "no-role-but-feet",
       "nan-orientation", "nan-tf-rotation", "camera-sees-sky", "nan-imu",
       "terrain-and-labels", "labels-overlap", "labels-after-end", "labels-bad-header"]


# The missing-topic errors: the topics present (and what was lost, for a damaged log) on the line after the error.
TOPICS_LISTED = {"no-camera-info": [lt.CAMERA, lt.IMU, lt.ODOM], "no-imu-no-joints": [lt.CAMERA, lt.ODOM],
                 "no-imu-no-odometry": [lt.CAMERA, lt.JOINTS], "no-role-but-feet": [lt.FEET, lt.TF, lt.TF_STATIC]}


@pytest.mark.parametrize("case", BAD)
def test_bad_input_is_a_one_line_error_and_leaves_nothing(case, src, work, tmp_path, make_recording):
    inputs = tmp_path / "in"
    inputs.mkdir()
    argv, fragments = _bad_case(case, inputs, src, work, make_recording)
    out_parent = tmp_path / "out"
    out_parent.mkdir()
    (out_parent / "unrelated.txt").write_text("was here")
    res = invoke("ingest", *argv, "--out", out_parent / "ds", "--quiet")  # in this process: the module's real
    # processes are the other error tests' (`run`)
    if case in TOPICS_LISTED:  # the topics present follow on a line of their own
        error_with_topics(res, fragments, TOPICS_LISTED[case])
    else:
        one_line_error(res, *fragments)
    assert sorted(os.listdir(out_parent)) == ["unrelated.txt"], "no partial dataset, no temporary folders"


def test_existing_out_without_force_is_kept(src, tmp_path):
    out = tmp_path / "ds"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    res = run("ingest", src, "--out", out, "--quiet")
    one_line_error(res, "ds", "already exists", "--force")
    assert sorted(os.listdir(tmp_path)) == ["ds"]
    assert os.listdir(out) == ["precious.txt"] and (out / "precious.txt").read_text() == "keep me"


# ------------------------------------------------------------------------------------------ damaged logs


def test_empty_camera_frames_are_undecodable_frames_not_a_crash(src, src_ds, work):
    rec = derived(work, src, lt.empty_frames(every=3))
    res = run("ingest", rec, "--out", work / "ds-empty-frames")
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    ds = load(work / "ds-empty-frames")
    # A third of the frames are gone: fewer valid views than the complete log, none of them from an empty frame.
    assert 0 < ds.views.sum() < src_ds.views.sum()


def test_messages_that_do_not_decode_are_skipped_and_recorded_in_the_dataset(src, src_ds, work):
    rec = lt.garble(src, work / "garbled.mcap", lt.IMU, lambda k: k in (400, 401))
    res = run("ingest", rec, "--out", work / "ds-garbled")
    assert res.returncode == 0 and "Traceback" not in res.stderr, res.stderr
    [source] = json.loads((work / "ds-garbled" / "info.json").read_text())["sources"]
    assert any(w.startswith(f"damaged: 2 messages on {lt.IMU} do not decode") for w in source["warnings"]), source
    ds = load(work / "ds-garbled")
    assert 0 < len(ds) <= len(src_ds)  # two IMU messages lost: at most the windows that span them are dropped


def test_truncated_mcap_ingests_its_complete_chunks_with_a_warning(src, src_ds, tmp_path):
    small = lt.rechunk(src, tmp_path / "small_chunks.mcap", chunk_size=64 * 1024)
    cut = lt.truncate(small, tmp_path / "cut.mcap", 0.7)
    out = tmp_path / "ds"
    res = run("ingest", cut, "--out", out)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    said = res.stdout + res.stderr
    assert "warning" in said and "truncated" in said, said
    ds = load(out)
    warnings = ds.info.sources[0].warnings
    assert any(w.startswith("truncated") for w in warnings), warnings
    assert 0 < len(ds) < len(src_ds)
    # what was kept is what the complete log gives at those times (features need their whole window)
    ref = src_ds.samples["time_s"].to_numpy()
    assert np.isin(np.round(ds.samples["time_s"].to_numpy(), 6), np.round(ref, 6)).all()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.mcap", "ds", "small_chunks.mcap"]


def _warnings_of_variant(src, src_ds, work: Path, variant: lt.Variant, name: str) -> list[str]:
    """The warnings of ingesting a variant of the source that keeps (to one) its samples."""
    ds = load(ingest(derived(work, src, variant), work / name))
    assert abs(len(ds) - len(src_ds)) <= 1
    return ds.info.sources[0].warnings


# Not the feet: FootStateArray has no header, so its log time is its stamp and a reordering cannot be seen.
@pytest.mark.parametrize("topic", [lt.IMU, lt.JOINTS, lt.ODOM, lt.CAMERA])
def test_out_of_order_and_duplicate_messages_are_noted(src, src_ds, work, topic):
    warnings = _warnings_of_variant(src, src_ds, work, lt.shuffle_and_duplicate(topic),
                                    f"ds-shuffled-{topic.strip('/').replace('/', '_')}")
    assert any(topic in w and "out of order" in w for w in warnings), warnings
    assert any(topic in w and "duplicate" in w for w in warnings), warnings


@pytest.mark.parametrize("topic", [lt.IMU, lt.JOINTS, lt.ODOM, lt.CAMERA])
def test_zero_header_stamps_fall_back_to_log_times_with_a_note(src, src_ds, work, topic):
    warnings = _warnings_of_variant(src, src_ds, work, lt.zero_header_stamps(topic),
                                    f"ds-nostamp-{topic.strip('/').replace('/', '_')}")
    assert any(topic in w and "without header stamps" in w for w in warnings), warnings


# ------------------------------------------------------------------------------------------ labels


def test_label_ranges_label_the_samples_inside_only(src, work):
    labels = work / "ranges.csv"
    labels.write_text("# two stretches of one walk\nstart,end,terrain\n3.0,4.5,grass\n6.0,7.0,mud\n")
    ds = load(ingest(src, work / "ds-ranges", "--labels", labels))
    t = ds.samples["time_s"].to_numpy()
    got = list(ds.labels)
    want = ["grass" if 3.0 <= s < 4.5 else "mud" if 6.0 <= s < 7.0 else None for s in t]
    assert got == want
    assert {"grass", "mud", None} <= set(got), (t, got)
    assert ds.terrains == ["grass", "mud"]


# ------------------------------------------------------------------------------------------ calibration, gaps


def test_missing_tf_static_falls_back_to_the_configured_mount_with_a_warning(src, src_ds, work):
    rec = derived(work, src, lt.drop_topic(lt.TF_STATIC))
    ds = load(ingest(rec, work / "ds-no-tf-static"))
    warnings = ds.info.sources[0].warnings
    assert any("configured camera mount" in w for w in warnings), warnings
    # The configured default is the simulator's mount, so the geometry (and the patches) barely change.
    assert abs(len(ds) - len(src_ds)) <= 1
    n = min(len(ds), len(src_ds))
    diff = np.abs(np.asarray(ds.patches[:n], np.int16) - np.asarray(src_ds.patches[:n], np.int16))
    assert np.median(diff) <= 2


def test_a_gap_in_the_imu_drops_the_windows_it_touches_and_counts_them(src, src_ds, work):
    rec_t0 = min(t for topic, _, t, _ in lt.iter_messages(src) if topic == lt.IMU)
    lo, hi = rec_t0 + int(4.0e9), rec_t0 + int(4.6e9)  # 0.6 s without IMU, 4 s in
    variant = lt.Variant(lambda topic, mt, t, msg: [] if topic == lt.IMU and lo <= t < hi else [(topic, mt, t, msg)])
    ds = load(ingest(derived(work, src, variant, suffix="-imu-gap.mcap"), work / "ds-imu-gap"))
    dropped = ds.info.sources[0].dropped
    assert dropped.get("gap in imu", 0) >= 5, dropped
    assert len(ds) == len(src_ds) - dropped["gap in imu"]
    t = ds.samples["time_s"].to_numpy()
    assert not ((t > 4.0) & (t < 4.6 + 2.0)).any(), "no window overlaps the gap"
