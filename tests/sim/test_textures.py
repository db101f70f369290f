"""Procedural ground textures and tree-shadow masks: types, determinism, distinct looks."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.sim.textures import TERRAIN_NAMES, shadow_mask, terrain_texture

RES = 0.01
SHAPE = (400, 400)


def _tex(name: str, seed: int = 0, shape=SHAPE, res: float = RES) -> np.ndarray:
    return terrain_texture(name, shape, res, np.random.default_rng(seed))


@pytest.fixture(scope="module")
def textures() -> dict[str, np.ndarray]:
    return {name: _tex(name) for name in TERRAIN_NAMES}


def _mean(img: np.ndarray) -> np.ndarray:
    return img.reshape(-1, 3).astype(np.float64).mean(0)


def test_names():
    assert TERRAIN_NAMES == ("concrete", "grass", "marble_rocks", "pebble_pavement", "bush", "mud")


@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_shape_and_dtype(name, textures):
    img = textures[name]
    assert img.dtype == np.uint8 and img.shape == (*SHAPE, 3)
    odd = _tex(name, shape=(37, 123), res=0.005)
    assert odd.dtype == np.uint8 and odd.shape == (37, 123, 3)
    assert _tex(name, shape=(1, 1)).shape == (1, 1, 3)


@pytest.mark.parametrize("name", TERRAIN_NAMES)
def test_deterministic_per_seed(name, textures):
    again = _tex(name, seed=0)
    assert again.tobytes() == textures[name].tobytes()
    assert not np.array_equal(_tex(name, seed=1), textures[name])


def test_distinct_mean_colours(textures):
    m = {name: _mean(img) for name, img in textures.items()}
    greenness = {name: c[1] - (c[0] + c[2]) / 2 for name, c in m.items()}
    assert greenness["grass"] > greenness["concrete"] + 20
    assert greenness["bush"] > greenness["concrete"] + 10
    assert m["bush"].sum() < m["grass"].sum()  # bush is darker foliage
    r, g, b = m["mud"]
    assert r > g + 10 and g > b + 10  # brown
    assert m["mud"].sum() < m["concrete"].sum() - 100  # and darker
    c = m["concrete"]
    assert 160 <= c.mean() <= 190 and np.ptp(c) < 10  # light neutral grey
    assert m["marble_rocks"].mean() > m["mud"].mean() + 30
    # Centroids are pairwise well apart.
    names = list(m)
    for i, a in enumerate(names):
        for bname in names[i + 1:]:
            assert np.linalg.norm(m[a] - m[bname]) > 12, (a, bname)


def test_texture_statistics_differ(textures):
    def chroma_std(img):
        f = img.reshape(-1, 3).astype(np.float64)
        return (f - f.mean(1, keepdims=True)).std(0).mean()

    # Multicoloured pebbles: far more colour variation than grey concrete.
    assert chroma_std(textures["pebble_pavement"]) > 3 * chroma_std(textures["concrete"])
    assert textures["pebble_pavement"].std() > 1.5 * textures["concrete"].std()
    # Marble rocks have dark gaps between pale stones.
    grey = textures["marble_rocks"].mean(2)
    assert (grey > 160).mean() > 0.3 and (grey < 80).mean() > 0.1


def test_resolution_independent_colour():
    # Mean colour (over a few seeds) at 0.005 m/px stays nearest to the same terrain's mean at 0.01 m/px.
    def avg(name, res):
        return np.mean([_mean(_tex(name, seed=s, shape=(300, 300), res=res)) for s in range(3)], axis=0)

    coarse = np.stack([avg(name, 0.01) for name in TERRAIN_NAMES])
    for k, name in enumerate(TERRAIN_NAMES):
        assert np.argmin(np.linalg.norm(coarse - avg(name, 0.005), axis=1)) == k, name


def test_shadow_mask():
    for seed in range(3):
        m = shadow_mask((400, 400), 0.05, np.random.default_rng(seed))
        assert m.dtype == np.float32 and m.shape == (400, 400)
        assert m.min() > 0 and m.max() <= 1.0
        assert (m >= 0.99).mean() > 0.1 and (m < 0.6).mean() > 0.05
        assert m.min() >= 0.35 - 1e-6
    a = shadow_mask((300, 200), RES, np.random.default_rng(7))
    assert a.shape == (300, 200)
    assert np.array_equal(a, shadow_mask((300, 200), RES, np.random.default_rng(7)))


def test_unknown_name():
    with pytest.raises(ValueError, match="concrete"):
        terrain_texture("lava", SHAPE, RES, np.random.default_rng(0))
