"""`workbench export`: the ONNX graphs equal the torch model on the sample logs' patches and BEVs, export.json says
how to call them, the bytes are the same run to run, and mistakes are one-line errors."""

from __future__ import annotations

import json
import shutil
from itertools import islice
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from tests.cli_helpers import one_line_error, run
from workbench.cli import main
from workbench.datasets.reader import load as load_dataset
from workbench.errors import WorkbenchError
from workbench.export.artifact import BEV_FILE, META_FILE, PATCH_FILE, ExportConfig, describe, export
from workbench.export.runtime import OnnxCosts, patch_costs, read_artifact
from workbench.geometry import planar_pose
from workbench.hashing import sha256
from workbench.ingest.patches import decode_image
from workbench.models.data import ingest_config_of
from workbench.models.meta import Adaptation, CalibrationRecord, ClusterReport, ModelMeta, TimeRange
from workbench.models.model import PaternModel, load
from workbench.models.networks import Architecture
from workbench.plan.bev import BevConfig, BevProjector
from workbench.plan.costmap import CostMapConfig, cost_map, tile_valid_fraction
from workbench.sim.camera import Renderer, lighting
from workbench.sim.simulate import SimConfig, plan
from workbench.viz.frames import geometry
from workbench.viz.source import open_source

ROOT = Path(__file__).resolve().parents[2]
TOLERANCE = 1e-4  # absolute, on cost exp(-u_vis): what the issue asks; measured ~2e-7
# The known terrains' logs (the model's training data) and two it never saw, one of them the Spot ROS 2 layout.
RECORDINGS = ("concrete_day.mcap", "grass_day.bag", "marble_rocks_day.mcap", "mud_day.mcap", "concrete_spot_ros2.mcap")


@pytest.fixture(scope="module")
def exported(trained_model, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("export") / "artifact"
    assert main(["export", str(trained_model), "--out", str(out), "--quiet"]) == 0
    return out


def test_patch_graph_equals_the_model_on_the_sample_logs_patches(exported, trained_model, known_datasets):
    ds = load_dataset([str(p) for p in known_datasets])
    patches = np.asarray(ds.patches)[np.asarray(ds.views)]  # every real view of every sample
    assert len(patches) > 500
    want = load(trained_model).cost(patches)
    got = patch_costs(exported, patches)
    assert got.shape == want.shape and got.dtype == np.float32
    assert np.abs(got - want).max() <= TOLERANCE
    assert want.std() > 0.01  # a model that tells terrains apart: equality is not of a constant


def _frames(src, n: int):
    """`n` decoded RGB camera frames spread over the recording."""
    every = max(len(src.streams.camera_t) // n, 1)
    for m in islice(src.rec.messages([src.roles.camera]), 0, None, every):
        bgr = decode_image(m.msg, src.roles.camera_type)
        if bgr is not None:
            yield cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB)


def test_bev_graph_equals_cost_map_on_the_sample_recordings(exported, trained_model):
    model = load(trained_model)
    onnx = OnnxCosts(exported)
    cfg = CostMapConfig()
    worst, n = 0.0, 0
    for rec in RECORDINGS:
        src = open_source(ROOT / "recordings" / rec, ingest_config_of(model))
        try:
            g = geometry(src, 0.5)  # the BEV as `review` projects it
            for rgb in islice(_frames(src, 3), 3):
                bev = g.proj.project(rgb)
                want, got = cost_map(model, bev, g.proj, cfg, g.frac), onnx(bev, g.proj, cfg, g.frac)
                assert np.array_equal(got.valid, want.valid) and 0 < want.valid.sum() < want.valid.size
                assert np.array_equal(got.coverage, want.coverage)
                assert np.all(got.cost[~got.valid] == cfg.unknown_cost)
                worst, n = max(worst, float(np.abs(got.cost - want.cost).max())), n + 1
                np.testing.assert_allclose(got.utility, want.utility, atol=1e-3, equal_nan=True)
        finally:
            src.rec.close()
    assert n == 3 * len(RECORDINGS)
    assert worst <= TOLERANCE


@pytest.fixture(scope="module")
def env1_bev() -> tuple[np.ndarray, BevProjector]:
    """A rendered camera frame of evaluation world 1 (concrete, grass and rocks in view), its BEV and projector."""
    sim = plan(SimConfig("env1", seed=0))
    rig, bh = sim.config.rig, sim.config.robot.body_height
    renderer = Renderer(sim.world, rig, lighting("day"), bh, np.zeros(1), np.random.default_rng(0))
    proj = BevProjector(rig.camera(), planar_pose(0, 0, 0, bh) @ rig.t_body_optical(bh))
    return proj.project(cv2.cvtColor(renderer.render(0, 5.0, -2.0, -0.35, 0.0), cv2.COLOR_BGR2RGB)), proj


def test_bev_graph_finds_the_seen_box_in_the_valid_fraction(exported, trained_model, env1_bev):
    """The graph computes only the row bands of tiles the valid fraction says were seen, wherever they lie: none (every
    tile unknown), one tile in a corner of the grid (the box's pixels end at the BEV's edge), a thin strip, and
    tiles scattered over the grid with unseen ones inside their box."""
    model, onnx, cfg = load(trained_model), OnnxCosts(exported), CostMapConfig()
    bev, proj = env1_bev
    rng = np.random.default_rng(5)
    corners = np.zeros((22, 45), np.float32)
    corners[0, 0] = corners[21, 44] = 1.0
    strip = np.zeros((22, 45), np.float32)
    strip[3:17, 30] = 0.6
    last = np.pad(np.ones((1, 1), np.float32), ((21, 0), (44, 0)))
    cases = {"none": np.zeros((22, 45), np.float32), "last tile": last, "corners": corners, "strip": strip,
             "scattered": rng.random((22, 45)).astype(np.float32)}
    for name, frac in cases.items():
        want, got = cost_map(model, bev, proj, cfg, frac), onnx(bev, proj, cfg, frac)
        assert np.array_equal(got.valid, frac >= 0.5), name
        assert np.all(got.cost[~got.valid] == cfg.unknown_cost), name
        assert np.abs(got.cost - want.cost).max() <= TOLERANCE, name
        if got.valid.sum() > 10:  # real costs, not a constant
            assert got.cost[got.valid].std() > 0.005, name


def test_a_tiles_table_may_lack_only_the_newer_fields(exported, trained_model, env1_bev, tmp_path):
    """export.json's tiles: an earlier export without the graph's bands loads (as the one box it computed) and gives
    the same costs to a caller whose bands or band search differ; one that lacks a geometry field is refused."""
    bev, proj = env1_bev
    frac = tile_valid_fraction(proj.valid, CostMapConfig())
    want = OnnxCosts(exported)(bev, proj, CostMapConfig(), frac).cost
    older = tmp_path / "older"
    shutil.copytree(exported, older)
    meta = json.loads((older / META_FILE).read_text())
    del meta["tiles"]["max_bands"]
    (older / META_FILE).write_text(json.dumps(meta))
    onnx = OnnxCosts(older)
    assert onnx.cfg.max_bands == 1
    got = onnx(bev, proj, CostMapConfig(max_bands=3, pass_px=0), frac).cost
    assert np.array_equal(got, want)
    del meta["tiles"]["stride_px"]
    (older / META_FILE).write_text(json.dumps(meta))
    with pytest.raises(WorkbenchError, match="lacks stride_px"):
        OnnxCosts(older)


def test_export_json_says_how_to_call_both_graphs(exported, trained_model):
    meta = read_artifact(exported)
    assert meta["source_model"]["sha256"] == sha256(trained_model)
    assert meta["preferences"] == [["concrete"], ["grass"], ["marble_rocks"]]
    assert meta["terrains"] == ["concrete", "grass", "marble_rocks"] and meta["adaptation"] is None
    assert meta["bev"]["height_px"] == 749 and meta["bev"]["width_px"] == 1476 and meta["bev"]["px_per_m"] == 150
    t = meta["tiles"]
    assert (t["tile_px"], t["stride_px"], t["rows"], t["cols"], t["min_valid"], t["unknown_cost"]) == \
        (64, 32, 22, 45, 0.5, 1.0)
    assert meta["exporter"]["opset"] == 17 and "TorchScript" in meta["exporter"]["path"]
    bev_io = meta["graphs"]["bev_cost"]
    assert [i["name"] for i in bev_io["inputs"]] == ["bev", "valid_fraction"]
    assert bev_io["inputs"][0]["shape"] == [749, 1476, 3] and bev_io["outputs"][0]["shape"] == [22, 45]
    assert meta["graphs"]["patch_cost"]["inputs"][0] == {"name": "patches", "shape": ["N", 64, 64, 3],
                                                          "dtype": "uint8"}
    # The example runs as written, from the artifact folder, and gives the model's costs.
    rng = np.random.default_rng(3)
    scope = {"patches": rng.integers(0, 256, (5, 64, 64, 3), dtype=np.uint8),
             "bev_rgb": rng.integers(0, 256, (749, 1476, 3), dtype=np.uint8),
             "frac": np.full((22, 45), 0.75, np.float32)}
    code = "\n".join(meta["example"]).replace('"patch_cost.onnx"', repr(str(exported / PATCH_FILE))) \
        .replace('"bev_cost.onnx"', repr(str(exported / BEV_FILE)))
    exec(code, scope)
    assert scope["cost"].shape == (5,) and scope["grid"].shape == (22, 45)
    assert np.abs(scope["cost"] - load(trained_model).cost(scope["patches"])).max() <= TOLERANCE


def test_export_json_records_a_patern_plus_decisions():
    def cluster(name, decision, terrain, rank):
        return ClusterReport(name=name, sources=["novel.mcap"], time_ranges=[TimeRange("novel.mcap", 1.0, 2.0)],
                             n_samples=10, novelty_mean=1.0, vis_distance_mean=3.0, nearest_known="concrete",
                             distance=0.3, threshold=1.0, distances={"concrete": 0.3}, feature_distance=0.5,
                             feature_guard=1.0, decision=decision, assigned_terrain=terrain, assigned_rank=rank)

    ad = Adaptation(base_model="base", calibration=CalibrationRecord(0.2, {}),
                    clusters=[cluster("novel-1≈concrete", "extrapolated", "concrete", 1),
                              cluster("novel-2", "no_match", None, None)])
    meta = ModelMeta([["concrete", "novel-1≈concrete"], ["grass"]], ["f0"], stage="patern+", adaptation=ad)
    got = describe(PaternModel(Architecture(), 1, meta), "ab" * 32, ExportConfig(), (22, 45),
                   {PATCH_FILE: "p", BEV_FILE: "b"})
    assert got["source_model"] == {"sha256": "ab" * 32, "stage": "patern+", "method": "patern"}
    assert got["terrains"] == ["concrete", "novel-1≈concrete", "grass"]
    assert got["adaptation"] == [
        {"cluster": "novel-1≈concrete", "decision": "extrapolated", "assigned_terrain": "concrete", "assigned_rank": 1},
        {"cluster": "novel-2", "decision": "no_match", "assigned_terrain": None, "assigned_rank": None}]
    json.dumps(got, allow_nan=False)  # what export writes


def test_the_same_model_exports_the_same_bytes(exported, trained_model, tmp_path):
    again = tmp_path / "again"
    export(trained_model, again)
    for f in (PATCH_FILE, BEV_FILE, META_FILE):
        assert (again / f).read_bytes() == (exported / f).read_bytes(), f


def test_a_padded_trunk_exports_tile_by_tile(tmp_path):
    """Models with padded convolutions (format version 1) have no exact fully convolutional pass: the graph cuts
    every tile out, as `cost_map` does for them."""
    torch.manual_seed(1)
    model = PaternModel(Architecture(vis_padding=2), 4, ModelMeta([["a"], ["b"]], ["f0", "f1", "f2", "f3"]))
    model.save(tmp_path / "padded")
    small = BevConfig(height_px=300, width_px=640)  # a BEV size of the caller's, recorded in the artifact
    meta = export(tmp_path / "padded", tmp_path / "out", ExportConfig(bev=small))
    assert (meta["tiles"]["rows"], meta["tiles"]["cols"]) == (8, 19)
    sim = SimConfig("env1")  # the simulated robot's camera: any seen-and-unseen BEV will do
    bh = sim.robot.body_height
    proj = BevProjector(sim.rig.camera(), planar_pose(0, 0, 0, bh) @ sim.rig.t_body_optical(bh), small)
    frac = tile_valid_fraction(proj.valid, CostMapConfig())
    bev = proj.project(np.random.default_rng(0).integers(0, 256, (480, 640, 3), dtype=np.uint8))
    want = cost_map(model, bev, proj, CostMapConfig(), frac)
    got = OnnxCosts(tmp_path / "out")(bev, proj, CostMapConfig(), frac)
    assert 0 < want.valid.sum() < want.valid.size
    assert np.abs(got.cost - want.cost).max() <= TOLERANCE


def _error(capsys, *argv) -> str:
    """In-process `workbench ARGV`: exit 1 and exactly one line on stderr (the subprocess check is done once)."""
    capsys.readouterr()
    assert main([str(a) for a in argv]) == 1
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("workbench export: error: "), lines
    return lines[0]


def test_bad_inputs_are_one_line_errors(trained_model, exported, tmp_path, capsys):
    one_line_error(run("export", tmp_path / "nope", "--out", tmp_path / "a"), "nope", "no such model")
    assert "not a workbench model" in _error(capsys, "export", tmp_path, "--out", tmp_path / "a")
    assert "already exists (use --force" in _error(capsys, "export", trained_model, "--out", exported)
    other = tmp_path / "someones"
    other.mkdir()
    (other / "notes.txt").write_text("keep")
    assert "not a workbench export" in _error(capsys, "export", trained_model, "--out", other, "--force")
    assert (other / "notes.txt").read_text() == "keep"
    assert "does not exist" in _error(capsys, "export", trained_model, "--out", tmp_path / "no" / "such" / "dir")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["someones"]  # nothing half-written anywhere
    damaged = tmp_path / "damaged"
    shutil.copytree(exported, damaged)
    (damaged / PATCH_FILE).write_bytes(b"damaged")
    with pytest.raises(WorkbenchError, match="patch_cost.onnx is missing or not the graph"):
        read_artifact(damaged)
