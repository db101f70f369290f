"""The long trail (the paper's Q3): a procedural trail of dirt, gravel and concrete stretches through bush, mulch and
rocks, with trees, made tile by tile on demand from (seed, tile index) alone, so memory stays flat in trail length."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import cv2
import numpy as np

from .textures import terrain_texture
from .world import World

TRAIL_TERRAINS = ("dirt", "gravel", "concrete", "bush", "mulch", "marble_rocks")  # label index -> name, every tile
SURFACES = ("dirt", "gravel", "concrete")  # the trail's own
FLANKS = ("bush", "mulch", "marble_rocks")  # beside it, and sometimes across it
_DS = 0.5  # centreline sample spacing, m


@dataclass(frozen=True)
class TrailConfig:
    """Fixed from the paper's description (a ~3-mile hike trail, dirt/gravel/concrete, bush/mulch/rocks beside it,
    GPS-like trail waypoints) before any evaluation ran."""

    length_m: float = 4800.0  # centreline length, m: the paper's 3 miles
    seed: int = 0  # every random choice of the trail derives from it
    width_m: float = 2.5  # mean trail width, m (a hike-and-bike trail)
    width_var_m: float = 0.4  # the width wanders this much either way, m
    max_curvature: float = 1 / 15  # sharpest bend, 1/m
    curvature_scale_m: float = 40.0  # bends change over about this distance, m
    max_heading_dev: float = 1.0  # the trail keeps within this of its general direction, rad: it never loops
    stretch_m: tuple[float, float] = (100.0, 400.0)  # length of each surface stretch, m (uniform)
    surface_weights: tuple[float, float, float] = (0.5, 0.3, 0.2)  # dirt, gravel, concrete
    flank_scale_m: float = 6.0  # patch size of the bush / mulch / rocks patchwork beside the trail, m
    crossing_gap_m: tuple[float, float] = (80.0, 250.0)  # distance between flank patches on the trail, m
    full_crossing: float = 0.25  # share of those that cross the whole width (the rest leave a way round)
    tree_gap_m: float = 12.0  # mean distance between trees along the trail, m
    tree_clearance_m: float = 1.5  # trees stand at least this far outside the trail's edge, m
    corridor_m: float = 15.0  # trees and waypoints keep within this of the centreline, m
    waypoint_spacing_m: float = 20.0  # the global route: a waypoint every this far along the trail, m
    waypoint_error_m: float = 1.0  # each waypoint off the centreline by this (s.d., GPS-like), m
    tile_m: float = 20.0  # tile side, m
    res: float = 0.01  # cell size, m (as every simulated world)
    atlas_px: int = 2048  # each terrain's look is a seamless texture of this period, cells
    cache_tiles: int = 8  # tiles kept (least recently used dropped)

    def validate(self) -> None:
        from ..errors import WorkbenchError

        if not 10.0 <= self.length_m <= 100_000.0:
            raise WorkbenchError(f"the trail length must be 0.01-100 km, not {self.length_m / 1000:g} km")
        if self.seed < 0:
            raise WorkbenchError(f"the trail seed must be non-negative, not {self.seed}")
        if not (1.0 <= self.width_m - self.width_var_m and self.tile_m > 0 and self.res > 0 and self.cache_tiles >= 4):
            raise WorkbenchError("trail width must stay over 1 m; tile_m and res positive, cache_tiles >= 4")


def _rng(cfg: TrailConfig, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([cfg.seed, *key]))


def _smooth(n: int, scale: float, rng: np.random.Generator) -> np.ndarray:
    """Unit-variance noise correlated over `scale` samples, causal: a longer trail starts as a shorter one does."""
    a = float(np.exp(-1.0 / scale))
    x = rng.standard_normal(n)
    out, y = np.empty(n), 0.0
    k = np.sqrt(1 - a * a)
    for i in range(n):  # two passes of a first-order filter: smooth, not just correlated
        y = a * y + k * x[i]
        out[i] = y
    y = 0.0
    for i in range(n):
        y = a * y + k * out[i]
        out[i] = y
    return out / np.sqrt((1 + a * a) / (1 - a * a))  # the stationary variance of the twice-filtered noise


class Trail:
    """The trail's geometry (centreline, width, surfaces, flank patches across it, trees, route) — small arrays,
    O(length) but kilobytes per km — and its tiles, made on demand."""

    def __init__(self, cfg: TrailConfig = TrailConfig()):
        cfg.validate()
        self.cfg = cfg
        n = int(np.ceil(cfg.length_m / _DS)) + 1
        self.s = np.arange(n) * _DS
        self.s[-1] = cfg.length_m
        kappa = cfg.max_curvature * np.tanh(0.8 * _smooth(n, cfg.curvature_scale_m / _DS, _rng(cfg, 1)))
        heading = np.empty(n)
        h = 0.0
        for i in range(n):  # bends, pulled back toward the general direction (+x) and never past max_heading_dev
            heading[i] = h
            k = kappa[i] - 0.02 * h
            h = float(np.clip(h + k * _DS, -cfg.max_heading_dev, cfg.max_heading_dev))
        steps = np.diff(self.s)[:, None] * np.stack([np.cos(heading[:-1]), np.sin(heading[:-1])], 1)
        self.xy = np.vstack([[0.0, 0.0], np.cumsum(steps, 0)])
        self.heading = heading
        self.width = cfg.width_m + cfg.width_var_m * np.tanh(_smooth(n, 30.0 / _DS, _rng(cfg, 2)))
        self.surface = self._stretches(n)
        self.crossings = self._crossings()
        self.trees = self._trees()
        self.route = self._route()
        self.tiles = TileCache(self)

    # -- geometry
    def _stretches(self, n: int) -> np.ndarray:
        """Surface index (into SURFACES) per centreline sample: stretches of one surface, never two alike in a row."""
        rng, cfg = _rng(self.cfg, 3), self.cfg
        out = np.empty(n, np.int8)
        s0, prev = 0.0, -1
        w = np.asarray(cfg.surface_weights, float)
        while s0 < cfg.length_m:
            p = w.copy()
            if prev >= 0:
                p[prev] = 0
            prev = int(rng.choice(len(SURFACES), p=p / p.sum()))
            s1 = s0 + rng.uniform(*cfg.stretch_m)
            out[(self.s >= s0) & (self.s < s1)] = prev
            s0 = s1
        out[-1] = out[-2] if n > 1 else out[-1]
        return out

    def at(self, s: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, y, heading) on the centreline `s` metres along it (clipped to the trail)."""
        s = np.clip(s, 0.0, self.cfg.length_m)
        return (np.interp(s, self.s, self.xy[:, 0]), np.interp(s, self.s, self.xy[:, 1]),
                np.interp(s, self.s, self.heading))

    def _crossings(self) -> list[tuple[int, np.ndarray]]:
        """(flank terrain label, polygon (N, 2)) of each flank patch on the trail."""
        rng, cfg, out = _rng(self.cfg, 4), self.cfg, []
        s = rng.uniform(*cfg.crossing_gap_m)
        while s < cfg.length_m - 10.0:
            x, y, h = (float(v) for v in self.at(s))
            w = float(np.interp(s, self.s, self.width))
            label = TRAIL_TERRAINS.index(FLANKS[int(rng.integers(len(FLANKS)))])
            normal = np.array([-np.sin(h), np.cos(h)])
            if rng.random() < cfg.full_crossing:  # a band across the whole trail, 0.6-1.2 m deep
                along = np.array([np.cos(h), np.sin(h)]) * rng.uniform(0.3, 0.6)
                across = normal * (w / 2 + 1.0)
                c = np.array([x, y])
                poly = np.array([c - along - across, c + along - across, c + along + across, c - along + across])
            else:  # a blob over one side: the other keeps at least ~1 m of trail free
                side = 1.0 if rng.random() < 0.5 else -1.0
                r = rng.uniform(0.5, 0.9)
                c = np.array([x, y]) + normal * side * (w / 2 - r * rng.uniform(0.2, 0.6))
                poly = _blob(c, r, rng)
            out.append((label, poly))
            s += rng.uniform(*cfg.crossing_gap_m)
        return out

    def _trees(self) -> np.ndarray:
        """(M, 3) trees (x, y, radius), all clear of the trail by tree_clearance_m."""
        rng, cfg = _rng(self.cfg, 5), self.cfg
        m = int(cfg.length_m / cfg.tree_gap_m)
        s = np.sort(rng.uniform(0, cfg.length_m, m))
        side = np.where(rng.random(m) < 0.5, -1.0, 1.0)
        r = rng.uniform(0.25, 0.5, m)
        w = np.interp(s, self.s, self.width)
        off = w / 2 + cfg.tree_clearance_m + r + rng.uniform(0.0, cfg.corridor_m - 6.0, m)
        x, y, h = self.at(s)
        pts = np.stack([x - side * off * np.sin(h), y + side * off * np.cos(h), r], 1)
        # A bend can bring the trail back near a tree placed beside an earlier sample: drop those.
        d, _, half = self.locate(pts[:, :2])
        return pts[np.abs(d) - half >= cfg.tree_clearance_m + pts[:, 2]]

    def _route(self) -> np.ndarray:
        """The global route: waypoints every waypoint_spacing_m, each off the centreline by a GPS-like error; the
        first and last on the trail's ends."""
        rng, cfg = _rng(self.cfg, 6), self.cfg
        s = np.append(np.arange(0.0, cfg.length_m, cfg.waypoint_spacing_m), cfg.length_m)
        x, y, _ = self.at(s)
        err = rng.normal(0.0, cfg.waypoint_error_m, (len(s), 2))
        err[0] = err[-1] = 0.0
        return np.stack([x, y], 1) + err

    def locate(self, xy: np.ndarray, s_hint: float | None = None, window_m: float = 40.0
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(signed offset from the centreline, m, left positive; s of the nearest centreline point; half-width
        there) of points (N, 2); `s_hint` restricts the search to s_hint ± window_m (the robot's neighbourhood)."""
        p = np.asarray(xy, float).reshape(-1, 2)
        lo, hi = 0, len(self.s) - 1
        if s_hint is not None:
            lo = max(0, int((s_hint - window_m) / _DS))
            hi = min(len(self.s) - 1, int((s_hint + window_m) / _DS) + 1)
        a, b = self.xy[lo:hi], self.xy[lo + 1:hi + 1]
        d = b - a
        dd = np.maximum(np.einsum("ij,ij->i", d, d), 1e-12)
        best = np.empty(len(p), int)
        best_t = np.empty(len(p))
        for k in range(0, len(p), 256):  # points x segments, in chunks: bounded memory
            q = p[k:k + 256, None, :]
            t = np.clip(np.einsum("nij,ij->ni", q - a, d) / dd, 0.0, 1.0)
            dist = np.hypot(*(a + t[..., None] * d - q).transpose(2, 0, 1))
            i = np.argmin(dist, 1)
            best[k:k + 256], best_t[k:k + 256] = i, t[np.arange(len(i)), i]
        foot = a[best] + best_t[:, None] * d[best]
        rel = p - foot
        sign = np.sign(d[best, 0] * rel[:, 1] - d[best, 1] * rel[:, 0])
        s = self.s[lo + best] + best_t * _DS
        return sign * np.hypot(rel[:, 0], rel[:, 1]), s, np.interp(s, self.s, self.width) / 2

    # -- tiles
    def tile_labels(self, i: int, j: int) -> np.ndarray:
        """(H, W) uint8 labels of tile (i, j), covering x in [i, i+1) tile_m, y in [j, j+1) tile_m; row = y."""
        cfg = self.cfg
        n = int(round(cfg.tile_m / cfg.res))
        x0, y0 = i * cfg.tile_m, j * cfg.tile_m
        # The flank patchwork is decided on a 2 cm grid (its outlines are smooth at that scale), then doubled.
        half = (n + 1) // 2
        fields = [_lattice_field(cfg.seed, 10 + k, x0, y0, half, 2 * cfg.res, cfg.flank_scale_m)
                  + 0.5 * _lattice_field(cfg.seed, 20 + k, x0, y0, half, 2 * cfg.res, cfg.flank_scale_m / 3)
                  for k in range(len(FLANKS))]
        coarse = (np.argmax(np.stack(fields), 0) + len(SURFACES)).astype(np.uint8)
        labels = np.ascontiguousarray(np.repeat(np.repeat(coarse, 2, 0), 2, 1)[:n, :n])
        del fields, coarse
        margin = cfg.width_m + cfg.width_var_m + 2.0
        sel = np.flatnonzero((self.xy[:, 0] > x0 - margin) & (self.xy[:, 0] < x0 + cfg.tile_m + margin)
                             & (self.xy[:, 1] > y0 - margin) & (self.xy[:, 1] < y0 + cfg.tile_m + margin))

        def px(pts: np.ndarray) -> np.ndarray:  # world m -> pixel coordinates with 4 fractional bits
            return np.rint(((np.asarray(pts) - [x0, y0]) / cfg.res - 0.5) * 16).astype(np.int32)

        for k in sel:  # each centreline segment in reach, as wide as the trail there, in its stretch's surface
            if k + 1 >= len(self.s):
                continue
            a, b = px(self.xy[k]), px(self.xy[k + 1])
            thick = max(1, int(round(self.width[k] / cfg.res)))
            cv2.line(labels, (int(a[0]), int(a[1])), (int(b[0]), int(b[1])), int(self.surface[k]), thick,
                     cv2.LINE_8, 4)
        for label, poly in self.crossings:
            if (poly[:, 0].max() > x0 and poly[:, 0].min() < x0 + cfg.tile_m and poly[:, 1].max() > y0
                    and poly[:, 1].min() < y0 + cfg.tile_m):
                cv2.fillPoly(labels, [px(poly)], label, cv2.LINE_8, 4)
        return labels

    def tile_texture(self, i: int, j: int, labels: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 RGB of tile (i, j): each terrain's seamless texture where it lies, at world-anchored
        offsets (no seams between tiles), under a slow world-anchored brightness drift that hides the period."""
        cfg = self.cfg
        n = labels.shape[0]
        c0, r0 = int(round(i * cfg.tile_m / cfg.res)), int(round(j * cfg.tile_m / cfg.res))
        out = np.zeros((n, n, 3), np.uint8)
        a = cfg.atlas_px
        for idx in np.flatnonzero(np.bincount(labels.ravel(), minlength=len(TRAIL_TERRAINS))):
            mask = (labels == idx).view(np.uint8)
            bc, br, bw, bh = cv2.boundingRect(mask)
            atlas = self.tiles.atlas(int(idx))
            # The atlas wraps at most once across a tile (tile <= atlas): at most 2 x 2 plain slices, no copies.
            for dr, sr, hr in _wraps(r0 + br, bh, a):
                for dc, sc, wc in _wraps(c0 + bc, bw, a):
                    rr, cc = slice(br + dr, br + dr + hr), slice(bc + dc, bc + dc + wc)
                    cv2.copyTo(atlas[sr:sr + hr, sc:sc + wc], mask[rr, cc], out[rr, cc])
        drift = 1.0 + 0.08 * _lattice_field(cfg.seed, 30, i * cfg.tile_m, j * cfg.tile_m, n, cfg.res, 4.0)
        return cv2.multiply(out, cv2.merge([drift.astype(np.float32)] * 3), dtype=cv2.CV_8U)

    def window(self, i0: int, j0: int, textured: bool) -> World:
        """The 2 x 2 tiles from (i0, j0) as one World (labels, texture if `textured`, the trees in it)."""
        cfg = self.cfg
        tiles = [[self.tiles.get(i0 + a, j0 + b, textured) for a in (0, 1)] for b in (0, 1)]
        labels = _mosaic([[t[0] for t in row] for row in tiles])
        if textured:
            texture = _mosaic([[t[1] for t in row] for row in tiles])
        else:
            texture = np.zeros((1, 1, 3), np.uint8)  # nothing renders from a label-only window
        x0, y0 = i0 * cfg.tile_m, j0 * cfg.tile_m
        side = 2 * cfg.tile_m
        t = self.trees
        keep = (t[:, 0] > x0 - 1) & (t[:, 0] < x0 + side + 1) & (t[:, 1] > y0 - 1) & (t[:, 1] < y0 + side + 1)
        return World(TRAIL_TERRAINS, labels, texture, (x0 + cfg.res / 2, y0 + cfg.res / 2), cfg.res,
                     tuple(map(tuple, t[keep])))


class TileCache:
    """Tiles made on demand and kept least-recently-used; `peak_bytes` is the most they ever held at once."""

    def __init__(self, trail: Trail):
        self.trail = trail
        self._tiles: OrderedDict[tuple[int, int], tuple[np.ndarray, np.ndarray | None]] = OrderedDict()
        self._atlases: dict[int, np.ndarray] = {}
        self.made = 0  # tiles made (a tile dropped and needed again is made again)
        self.peak_bytes = 0  # the most bytes of tiles held at once

    def atlas(self, label: int) -> np.ndarray:
        """The seamless texture of one terrain: made once per trail seed (six at most: a fixed cost)."""
        if label not in self._atlases:
            cfg = self.trail.cfg
            a, band = cfg.atlas_px, 64
            big = terrain_texture(TRAIL_TERRAINS[label], (a + band, a + band), cfg.res, _rng(cfg, 7, label))
            self._atlases[label] = _seamless(big, a, band)
        return self._atlases[label]

    def get(self, i: int, j: int, textured: bool) -> tuple[np.ndarray, np.ndarray]:
        key = (i, j)
        held = self._tiles.get(key)
        if held is None or (textured and held[1] is None):
            labels = held[0] if held is not None else self.trail.tile_labels(i, j)
            texture = self.trail.tile_texture(i, j, labels) if textured else None
            self.made += held is None
            held = (labels, texture)
            self._tiles[key] = held
            while len(self._tiles) > self.trail.cfg.cache_tiles:
                self._tiles.popitem(last=False)
            self.peak_bytes = max(self.peak_bytes, self.bytes_held())
        self._tiles.move_to_end(key)
        return held[0], held[1] if held[1] is not None else np.zeros((1, 1, 3), np.uint8)

    def bytes_held(self) -> int:
        return sum(lab.nbytes + (tex.nbytes if tex is not None else 0) for lab, tex in self._tiles.values())

    def __len__(self) -> int:
        return len(self._tiles)


def _mosaic(rows: list[list[np.ndarray]]) -> np.ndarray:
    """Equal tiles laid out row by row in one array, filled in place (stacking would copy each row twice)."""
    th, tw = rows[0][0].shape[:2]
    out = np.empty((th * len(rows), tw * len(rows[0]), *rows[0][0].shape[2:]), rows[0][0].dtype)
    for r, row in enumerate(rows):
        for c, tile in enumerate(row):
            out[r * th:(r + 1) * th, c * tw:(c + 1) * tw] = tile
    return out


def _wraps(start: int, length: int, period: int) -> list[tuple[int, int, int]]:
    """(offset in the span, offset in the period, length) of the plain pieces of [start, start + length) mod period."""
    out, done = [], 0
    while done < length:
        src = (start + done) % period
        n = min(length - done, period - src)
        out.append((done, src, n))
        done += n
    return out


def _seamless(big: np.ndarray, a: int, band: int) -> np.ndarray:
    """An (a, a) texture that wraps without a seam: the `band` cells past each edge cross-faded into its start."""
    ramp = np.linspace(0.0, 1.0, band, dtype=np.float32)[None, :, None]
    f = big.astype(np.float32)
    cols = f[:, :a].copy()
    cols[:, :band] = (1 - ramp) * f[:, a:a + band] + ramp * f[:, :band]
    rows = cols[:a].copy()
    rows[:band] = (1 - ramp.transpose(1, 0, 2)) * cols[a:a + band] + ramp.transpose(1, 0, 2) * cols[:band]
    return np.clip(np.rint(rows), 0, 255).astype(np.uint8)


def _blob(center: np.ndarray, radius: float, rng: np.random.Generator, n: int = 32) -> np.ndarray:
    ang = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = radius * (1 + sum(rng.normal(0, 0.12 / k) * np.cos(k * ang + rng.uniform(0, 6.3)) for k in range(2, 5)))
    return np.stack([center[0] + r * np.cos(ang), center[1] + r * np.sin(ang)], 1)


def _hash01(seed: int, key: int, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
    """Uniform [0, 1) per integer lattice node, a pure function of (seed, key, ix, iy): splitmix64's finaliser."""
    with np.errstate(over="ignore"):
        z = (ix.astype(np.uint64) * np.uint64(0x9E3779B97F4A7C15) + iy.astype(np.uint64) * np.uint64(0xC2B2AE3D27D4EB4F)
             + np.uint64((seed * 1_000_003 + key) & 0xFFFFFFFFFFFF) * np.uint64(0x165667B19E3779F9))
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(11)).astype(np.float64) / float(1 << 53)


def _lattice_field(seed: int, key: int, x0: float, y0: float, n: int, res: float, spacing: float) -> np.ndarray:
    """(n, n) float32 value noise in [-1, 1] at cell centres from (x0, y0): smooth-interpolated hashed lattice
    values every `spacing` m, anchored to the world, so neighbouring tiles join without a seam."""

    def axis(v0: float) -> tuple[np.ndarray, np.ndarray]:
        u = (v0 + (np.arange(n) + 0.5) * res) / spacing
        k0 = int(np.floor(u[0]))
        idx = np.arange(k0, int(np.floor(u[-1])) + 2)
        f = u - np.floor(u)
        f = f * f * (3 - 2 * f)
        w = np.zeros((n, len(idx)))
        col = np.floor(u).astype(int) - k0
        w[np.arange(n), col] = 1 - f
        w[np.arange(n), col + 1] = f
        return idx, w

    ix, wx = axis(x0)
    iy, wy = axis(y0)
    gx, gy = np.meshgrid(ix, iy)
    lattice = 2.0 * _hash01(seed, key, gx, gy) - 1.0
    return (wy @ lattice @ wx.T).astype(np.float32)
