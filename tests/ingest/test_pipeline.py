"""Ingest end to end: the patch geometry against the simulator's ground truth, format independence,
rate independence of the features, determinism and parallel shards."""

from __future__ import annotations

import hashlib
from pathlib import Path

import cv2
import numpy as np
import pytest

from workbench.cli import main
from workbench.datasets import load
from workbench.ingest.config import SamplingConfig
from workbench.ingest.sampling import patch_to_ground
from workbench.sim.camera import CameraRig
from workbench.sim.simulate import Rates, SimConfig, plan


def ingest(recs, out: Path, *extra: str) -> Path:
    assert main(["ingest", *map(str, recs), "--out", str(out), "--quiet", *extra]) == 0
    return out


def digest(folder: Path) -> dict[str, str]:
    """Every file below `folder` (a dataset's info.json and its shards' files) -> its sha256."""
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def ground_truth_ncc(ds, config: SimConfig, blur_px: float = 1.5) -> np.ndarray:
    """NCC of every valid view against the simulator's texture at the sample's footprint.

    Both are blurred by `blur_px` (1 cm): the default camera resolves about that much at 1-2.5 m, so finer
    texture is lost in any camera and would only measure the lens, not the geometry."""
    world = plan(config).world
    a2g = patch_to_ground(SamplingConfig())
    out = []
    for i, row in enumerate(ds.samples.itertuples()):
        c, s = np.cos(row.yaw), np.sin(row.yaw)
        pose = np.array([[c, -s, row.x], [s, c, row.y], [0, 0, 1]])
        gt = cv2.warpPerspective(world.texture, world.world_to_texture() @ pose @ a2g, (64, 64),
                                 flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP)
        b = cv2.GaussianBlur(cv2.cvtColor(gt, cv2.COLOR_RGB2GRAY).astype(float), (0, 0), blur_px)
        b -= b.mean()
        for j in np.flatnonzero(ds.views[i]):
            a = cv2.GaussianBlur(cv2.cvtColor(np.ascontiguousarray(ds.patches[i, j]), cv2.COLOR_RGB2GRAY).astype(float),
                                 (0, 0), blur_px)
            a -= a.mean()
            out.append((a * b).sum() / np.sqrt((a * a).sum() * (b * b).sum()))
    return np.array(out)


@pytest.mark.parametrize("scenario", ["marble_rocks", "mud"])
def test_patches_match_ground_truth_texture(make_recording, tmp_path, scenario):
    rec = make_recording(scenario, duration=8.0, seed=3)
    ds = load(ingest([rec], tmp_path / "ds", "--terrain", scenario))
    assert len(ds) > 20
    assert ds.views.sum(1).min() >= 1
    ncc = ground_truth_ncc(ds, SimConfig(scenario, duration=8.0, seed=3))
    assert np.median(ncc) >= 0.8, f"median NCC {np.median(ncc):.3f}"
    assert np.mean(ncc >= 0.8) >= 0.75, f"only {np.mean(ncc >= 0.8):.0%} of views reach NCC 0.8"


def test_other_camera_and_topic_names(tmp_path):
    """Another camera (resolution, intrinsics, mount) on other topics ingests with a topic map, geometry intact."""
    from workbench.ros.topics import TopicNames
    from workbench.sim.simulate import simulate

    rig = CameraRig(width=800, height=600, hfov_deg=75.0, mount_x=0.25, mount_height=0.62, pitch_deg=22.0)
    topics = TopicNames(camera="/front/image/compressed", camera_info="/front/camera_info", imu="/imu/data",
                        odom="/state/odom")
    config = SimConfig("marble_rocks", duration=8.0, seed=5, rig=rig, topics=topics)
    rec = simulate(config, tmp_path / "other.mcap")
    tmap = tmp_path / "topics.toml"
    tmap.write_text('[topics]\ncamera = "/front/image/compressed"\ncamera_info = "/front/camera_info"\n'
                    'imu = "/imu/data"\nodometry = "/state/odom"\n')
    ds = load(ingest([rec], tmp_path / "ds", "--terrain", "marble_rocks", "--topics", str(tmap)))
    ncc = ground_truth_ncc(ds, config)
    assert len(ds) > 20 and np.median(ncc) >= 0.8 and np.mean(ncc >= 0.8) >= 0.75


def test_same_drive_in_every_format_gives_the_same_dataset(make_recording, tmp_path):
    sets = {fmt: load(ingest([make_recording("grass", duration=8.0, seed=8, fmt=fmt)], tmp_path / fmt))
            for fmt in ("mcap", "mcap-ros1", "bag")}
    ref = sets["mcap"]
    for fmt, ds in sets.items():
        assert len(ds) == len(ref) > 15, fmt
        np.testing.assert_allclose(ds.features, ref.features, rtol=0, atol=1e-6, err_msg=fmt)
        assert np.array_equal(np.asarray(ds.patches), np.asarray(ref.patches)), fmt
        assert np.array_equal(ds.views, ref.views), fmt
        assert ds.info.features.names == ref.info.features.names


def test_features_do_not_depend_on_message_rates(tmp_path):
    """The same walk published at other rates gives nearly the same features (resampled to fixed rates)."""
    from workbench.sim.simulate import simulate

    a = simulate(SimConfig("marble_rocks", duration=8.0, seed=9), tmp_path / "a.mcap")
    b = simulate(SimConfig("marble_rocks", duration=8.0, seed=9, rates=Rates(imu=400.0, joints=50.0, feet=30.0)),
                 tmp_path / "b.mcap")
    da, db = load(ingest([a], tmp_path / "da")), load(ingest([b], tmp_path / "db"))
    n = min(len(da), len(db))
    ta, tb = da.samples.time_s.to_numpy(), db.samples.time_s.to_numpy()
    pairs = [(i, int(np.argmin(np.abs(tb - ta[i])))) for i in range(len(da))]
    pairs = [(i, j) for i, j in pairs if abs(ta[i] - tb[j]) < 0.02]
    assert len(pairs) > 0.8 * n
    fa = da.features[[i for i, _ in pairs]]
    fb = db.features[[j for _, j in pairs]]
    spread = np.concatenate([da.features, db.features]).std(0) + 1e-6
    err = np.median(np.abs(fa - fb) / spread)
    neighbours = np.median(np.abs(np.diff(da.features, axis=0)) / spread)  # samples 0.1 m apart, same rates
    assert err < 0.4 * neighbours, (err, neighbours)


def test_deterministic_and_parallel_shards_match(make_recording, tmp_path):
    recs = [make_recording("concrete", duration=5.0, seed=1), make_recording("grass", duration=5.0, seed=2)]
    labels = tmp_path / "labels.csv"
    labels.write_text("start,end,terrain\n0,2.5,concrete\n2.5,100,grass\n")
    a = ingest(recs, tmp_path / "a", "--labels", str(labels))
    b = ingest(recs, tmp_path / "b", "--labels", str(labels), "--jobs", "2")
    assert digest(a) == digest(b)
    ds = load(a)
    assert [s.path for s in ds.info.sources] == [str(r) for r in recs]
    assert set(ds.samples.source) == {0, 1}
    assert set(ds.labels) == {"concrete", "grass"}
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")], "no temporary folders left"
