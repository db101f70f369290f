import itertools
from dataclasses import replace

import cv2
import numpy as np
import pytest
import torch

from workbench.models.meta import ModelMeta
from workbench.models.model import PaternModel, load
from workbench.models.networks import Architecture
from workbench.plan.costmap import (
    CostMapConfig,
    _box_pixels,
    _fully_convolutional,
    _phi_fully_convolutional,
    cost_map,
    cost_map_per_tile,
    extract_tiles,
    pooled_mean,
    rows_used,
    seen_bands,
    seen_box,
    tile_valid_fraction,
)
from workbench.sim.camera import Renderer, lighting

from .conftest import to_world


@pytest.mark.parametrize("arch", [Architecture(), Architecture(vis_pool=1, vis_padding=2)],
                         ids=["fully-convolutional", "padded (per-tile path)"])
def test_fast_cost_map_equals_the_per_tile_reference(env1_frame, arch):
    torch.manual_seed(1)
    model = PaternModel(arch, 10, ModelMeta([], [f"f{i}" for i in range(10)]))
    ref = cost_map_per_tile(model, env1_frame.bev, env1_frame.proj)
    for cfg in (CostMapConfig(), CostMapConfig(max_bands=3)):  # torch's default one box, the graph's row bands
        fast = cost_map(model, env1_frame.bev, env1_frame.proj, cfg)
        assert fast.cost.shape == (22, 45)
        assert np.abs(fast.cost - ref.cost).max() <= 1e-4
        box = np.zeros(fast.cost.shape, bool)
        box[seen_box(fast.coverage, cfg)] = True
        assert fast.valid[box].any() and not fast.valid[~box].any()
        computed = ~np.isnan(fast.phi[..., 0])  # every valid tile, none outside the box; bands: fewer than the box
        assert computed[fast.valid].all() and not computed[~box].any()
        assert computed.sum() == box.sum() if cfg.max_bands == 1 else computed.sum() < box.sum()
        assert np.abs(fast.phi[computed] - ref.phi[computed]).max() <= 1e-4


def test_the_seen_box_and_the_rows_it_needs_change_no_bit(env1_frame, trained_model):
    """The closed loop computes only the box around the seen tiles, from a BEV warped only down to the rows they
    and the seen pixels use: every valid tile's φ and cost are the bits of the pass over the whole BEV, with one
    thread or two (a Local worker runs one)."""
    model, cfg, proj = load(trained_model), CostMapConfig(), env1_frame.proj
    frac = tile_valid_fraction(proj.valid, cfg)
    full = (slice(0, frac.shape[0]), slice(0, frac.shape[1]))
    whole = _phi_fully_convolutional(model, env1_frame.bev, _fully_convolutional(model, cfg), full, cfg)
    valid = frac >= cfg.min_valid
    frame = cv2.cvtColor(env1_frame.bev, cv2.COLOR_RGB2BGR)  # any image will do: warp the BEV itself as a frame
    frame = cv2.resize(frame, (proj.camera.width, proj.camera.height))
    rows = rows_used(proj, cfg, frac)
    assert proj.seen_rows <= rows < proj.cfg.height_px
    short, long = proj.project(frame, rows=rows), proj.project(frame)
    assert np.array_equal(short[:rows], long[:rows]) and not short[rows:].any()
    assert np.array_equal(proj.masked(short), proj.masked(long))
    threads = torch.get_num_threads()
    try:
        for n in sorted({1, 2, threads, max(1, threads // 2)}):  # --jobs 1, and a Local worker of --jobs 2
            torch.set_num_threads(n)
            cm = cost_map(model, env1_frame.bev, proj, cfg, frac)
            assert np.array_equal(cm.phi[valid], whole[valid])
            again = cost_map(model, short, proj, cfg, frac)
            assert np.array_equal(again.cost, cost_map(model, long, proj, cfg, frac).cost)
    finally:
        torch.set_num_threads(threads)


def test_tiles_are_the_models_patches_and_unseen_tiles_cost_unknown(env1_frame, trained_model):
    model, cfg = load(trained_model), CostMapConfig()
    cm = cost_map(model, env1_frame.bev, env1_frame.proj, cfg)
    tiles = extract_tiles(env1_frame.bev, cfg).reshape(22, 45, 64, 64, 3)
    r, c = np.argwhere(cm.valid)[len(np.argwhere(cm.valid)) // 2]
    assert cm.cost[r, c] == pytest.approx(float(model.cost(tiles[r, c][None])[0]), abs=1e-5)
    frac = tile_valid_fraction(env1_frame.proj.valid, cfg)
    assert np.array_equal(cm.valid, frac >= 0.5)
    assert (cm.cost[~cm.valid] == cfg.unknown_cost).all() and np.isnan(cm.utility[~cm.valid]).all()
    assert 300 < cm.valid.sum() < 500


def test_cost_map_follows_the_operators_ranking(env1_frame, trained_model):
    """Whole tiles over concrete cost less than over grass, which cost less than over marble rocks."""
    fr, model = env1_frame, load(trained_model)
    cm = cost_map(model, fr.bev, fr.proj)
    fwd, left = np.meshgrid(cm.forward, cm.left, indexing="ij")
    pure = np.ones(cm.cost.shape, bool)
    centre = None
    for df in (-0.18, 0, 0.18):
        for dl in (-0.18, 0, 0.18):
            lab = fr.sim.world.label_at(*to_world(fr.pose, fwd + df, left + dl))
            centre = lab if centre is None else centre
            pure &= lab == centre
    whole = cm.coverage > 0.98
    med = {t: np.median(cm.cost[whole & pure & (centre == i)]) for i, t in enumerate(fr.sim.world.terrains)
           if (whole & pure & (centre == i)).sum() >= 3}
    assert set(med) == {"concrete", "grass", "marble_rocks"}
    assert med["concrete"] < med["grass"] < med["marble_rocks"]


@pytest.mark.parametrize("pool", [1, 2, 4, 8])
def test_pooling_the_integers_is_avg_pool_bit_for_bit(pool):
    """The cost map pools a box's bytes in OpenCV (HWC) and the exported graph in avg_pool2d (NCHW): the same bits,
    so both feed the convolutions the same input."""
    px = np.random.default_rng(pool).integers(0, 256, (64 * 3, 64 * 5, 3), dtype=np.uint8)
    want = torch.nn.functional.avg_pool2d(torch.from_numpy(px).permute(2, 0, 1)[None].float(), pool)[0]
    got = pooled_mean(px, pool)
    assert got.shape == (px.shape[0] // pool, px.shape[1] // pool, 3) and got.dtype == np.float32
    assert np.array_equal(got, want.permute(1, 2, 0).numpy())


def _work(bands, cfg):
    """What `seen_bands` minimises: the bands' BEV pixels, and pass_px per band."""
    pixels = (_box_pixels(b, cfg) for b in bands)
    return sum((r.stop - r.start) * (c.stop - c.start) + cfg.pass_px for r, c in pixels)


def test_row_bands_hold_every_valid_tile_in_the_least_work():
    """Against every split of the rows into at most max_bands bands, on small random grids."""
    rng = np.random.default_rng(3)
    for _ in range(60):
        frac = (rng.random((9, 14)) < rng.random() * 0.4).astype(np.float32)
        valid = frac >= 0.5
        for k, pass_px in itertools.product((1, 2, 3), (0, 16384, 10**6)):
            cfg = CostMapConfig(max_bands=k, pass_px=pass_px)
            bands = seen_bands(frac, cfg)
            covered = np.zeros_like(valid)
            for band in bands:
                covered[band] = True
            assert len(bands) <= k and covered[valid].all() and (bands == []) == (not valid.any())
            if not valid.any():
                continue
            box = seen_box(frac, cfg)
            r0, n, least = box[0].start, box[0].stop - box[0].start, np.inf
            for m in range(1, k + 1):
                for cuts in itertools.combinations(range(1, n), m - 1):
                    split = []
                    for a, b in itertools.pairwise([0, *cuts, n]):
                        cols = np.nonzero(valid[r0 + a: r0 + b].any(0))[0]
                        if cols.size:
                            split.append((slice(r0 + a, r0 + b), slice(int(cols[0]), int(cols[-1]) + 1)))
                    least = min(least, _work(split, cfg))
            assert _work(bands, cfg) == least


def test_row_bands_change_no_bit_of_a_valid_tile(env1_frame, trained_model):
    """The seen tiles' row bands against their one box (max_bands=1, the pass before the bands): every valid tile's
    φ, utility and cost the same bits, with one thread or two, on frames from several poses, for the camera's
    valid fraction and for one with a corner of it unseen (other bands)."""
    model, proj, sim = load(trained_model), env1_frame.proj, env1_frame.sim
    cfg = CostMapConfig(max_bands=3)  # the exported graph's count (torch's default is the one box)
    rig, bh = sim.config.rig, sim.config.robot.body_height
    renderer = Renderer(sim.world, rig, lighting("day"), bh, np.zeros(1), np.random.default_rng(0))
    bevs = [env1_frame.bev] + [proj.project(cv2.cvtColor(renderer.render(0, *pose, 0.0), cv2.COLOR_BGR2RGB))
                               for pose in ((2.0, -1.5, -0.5), (8.0, 1.0, 0.6))]
    frac = tile_valid_fraction(proj.valid, cfg)
    corner = frac.copy()
    corner[10:, :22] = 0
    threads = torch.get_num_threads()
    try:
        for n, bev, f in itertools.product((1, 2), bevs, (frac, corner)):
            torch.set_num_threads(n)
            assert len(seen_bands(f, cfg)) > 1
            one, bands = cost_map(model, bev, proj, replace(cfg, max_bands=1), f), cost_map(model, bev, proj, cfg, f)
            v = one.valid
            assert np.array_equal(bands.phi[v], one.phi[v]) and np.array_equal(bands.utility[v], one.utility[v])
            assert np.array_equal(bands.cost, one.cost)
            assert not np.isnan(bands.phi[v]).any() and np.isnan(bands.phi).any()  # some invalid tiles skipped
    finally:
        torch.set_num_threads(threads)
