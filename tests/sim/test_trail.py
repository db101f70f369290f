"""The tiled trail world: geometry on trail terrain, tiles reproducible however reached, memory flat in length."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from workbench.sim.terrains import PHYSICS
from workbench.sim.textures import TERRAIN_NAMES, TRAIL_TERRAIN_NAMES, terrain_texture
from workbench.sim.trail import FLANKS, SURFACES, TRAIL_TERRAINS, Trail, TrailConfig


@pytest.fixture(scope="module")
def trail() -> Trail:
    return Trail(TrailConfig(length_m=400.0))


def _tile_of(trail: Trail, x: float, y: float) -> tuple[int, int]:
    return int(np.floor(x / trail.cfg.tile_m)), int(np.floor(y / trail.cfg.tile_m))


def test_new_terrains_look_and_feel_as_documented():
    assert set(TRAIL_TERRAIN_NAMES) <= set(PHYSICS) and not set(TRAIL_TERRAIN_NAMES) & set(TERRAIN_NAMES)
    tex = {n: terrain_texture(n, (200, 200), 0.01, np.random.default_rng(0)) for n in (*TRAIL_TERRAIN_NAMES,
                                                                                        "concrete", "grass")}
    mean = {n: t.reshape(-1, 3).mean(0) for n, t in tex.items()}
    r, g, b = mean["dirt"]
    assert r > g > b  # brown
    r, g, b = mean["mulch"]
    assert r > g + 30 > b + 30  # reddish-brown chips
    assert np.ptp(mean["gravel"]) < 25  # grey-beige
    for a in TRAIL_TERRAIN_NAMES:  # each looks unlike every other terrain
        for o in mean:
            if o != a:
                assert np.linalg.norm(mean[a] - mean[o]) > 12, (a, o)
    # Feel: dirt and gravel nearest concrete, mulch nearest grass, by the physical parameters that set the signals.
    def vec(name):
        p = PHYSICS[name]
        return np.array([p.roughness, p.damping_hz / 60, p.sink_mean * 30, p.mu, p.slip * 30, p.effort_var])
    known = ("concrete", "grass", "marble_rocks")
    nearest = {n: min(known, key=lambda k: np.linalg.norm(vec(n) - vec(k))) for n in TRAIL_TERRAIN_NAMES}
    assert nearest == {"dirt": "concrete", "gravel": "concrete", "mulch": "grass"}


def test_every_waypoint_and_the_centreline_lie_on_trail_terrain(trail):
    surf = {TRAIL_TERRAINS.index(s) for s in SURFACES}
    flank = {TRAIL_TERRAINS.index(s) for s in FLANKS}
    x, y = trail.xy[::40, 0], trail.xy[::40, 1]
    on = []
    for px, py in zip(x, y):
        lab = trail.tiles.get(*_tile_of(trail, px, py), textured=False)[0]
        c = int((px - trail.cfg.tile_m * np.floor(px / trail.cfg.tile_m)) / trail.cfg.res)
        r = int((py - trail.cfg.tile_m * np.floor(py / trail.cfg.tile_m)) / trail.cfg.res)
        on.append(int(lab[min(r, lab.shape[0] - 1), min(c, lab.shape[1] - 1)]))
    on = np.array(on)
    assert np.isin(on, list(surf | flank)).all()
    assert np.isin(on, list(surf)).mean() > 0.9  # flank patches cross it only here and there
    # The route's waypoints are on the trail, off the centre by a GPS-like error, ends exact.
    d, s, half = trail.locate(trail.route)
    assert np.allclose(trail.route[0], trail.xy[0]) and np.allclose(trail.route[-1], trail.xy[-1])
    assert np.abs(d).max() < 5 * trail.cfg.waypoint_error_m and 0.3 < np.abs(d).mean() < 1.5
    assert np.all(np.diff(s) > 0)  # in order along the trail
    # Curvature and width within their bounds; trees clear of the trail.
    kappa = np.abs(np.diff(trail.heading)) / 0.5
    assert kappa.max() <= trail.cfg.max_curvature + 1e-9
    assert trail.width.min() >= trail.cfg.width_m - trail.cfg.width_var_m - 1e-9
    td, _, th = trail.locate(trail.trees[:, :2])
    assert (np.abs(td) - th - trail.trees[:, 2] >= trail.cfg.tree_clearance_m - 1e-6).all()


def test_a_longer_trail_starts_as_the_shorter_one(trail):
    longer = Trail(TrailConfig(length_m=1200.0))
    n = len(trail.s) - 1
    assert np.array_equal(longer.xy[:n], trail.xy[:n]) and np.array_equal(longer.surface[:n], trail.surface[:n])
    assert not np.array_equal(Trail(TrailConfig(length_m=400.0, seed=1)).xy, trail.xy)


def test_a_tile_is_the_same_however_it_was_reached():
    cfg = TrailConfig(length_m=300.0, tile_m=10.0, atlas_px=512)  # small tiles and looks: the same code, cheaper
    fresh = Trail(cfg)
    i, j = _tile_of(fresh, *fresh.xy[300])
    direct = fresh.tiles.get(i, j, textured=True)
    other = Trail(cfg)
    other.tiles.get(i, j, textured=False)
    for a in range(-3, 3):  # other tiles after it, enough to push it out of the cache
        for b in range(-2, 2):
            other.tiles.get(i + a, j + b, textured=(a + b) % 3 == 0)
    again = other.tiles.get(i, j, textured=True)
    assert direct[0].tobytes() == again[0].tobytes() and direct[1].tobytes() == again[1].tobytes()
    assert other.tiles.made > cfg.cache_tiles  # some were dropped and made again
    # Neighbouring tiles join without a seam in the labels (the patchwork and the trail are world-anchored).
    right = fresh.tiles.get(i + 1, j, textured=False)[0]
    assert (direct[0][:, -1] != right[:, 0]).mean() < 0.01


def test_memory_is_flat_in_trail_length():
    def walk(km: float) -> tuple[int, int, int]:
        tracemalloc.start()
        tr = Trail(TrailConfig(length_m=km * 1000.0, tile_m=10.0, cache_tiles=6))
        for s in np.arange(0.0, tr.cfg.length_m, 10.0):  # a window's worth of tiles around each point, labels only
            x, y, _ = tr.at(s)
            tr.window(int(np.floor(x / 10 - 0.5)), int(np.floor(y / 10 - 0.5)), textured=False)
            assert len(tr.tiles) <= tr.cfg.cache_tiles
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return tr.tiles.peak_bytes, tr.tiles.made, peak

    short, made_short, peak_short = walk(0.1)
    long, made_long, peak_long = walk(0.3)
    assert made_long > 2 * made_short  # three times the trail: about three times the tiles made...
    assert long == short == 6 * 1000 * 1000  # ...but never more held than the cache's six tiles of labels
    assert peak_long < 1.1 * peak_short  # and the process's peak (tracemalloc sees numpy's buffers) as flat
