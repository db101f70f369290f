"""Cost maps: the BEV tiled into 64-px patches at a stride, each through f_vis and u_vis, cost exp(-u_vis).

With valid convolutions a tile's features are a crop of the whole BEV's feature map, so the map is computed in
one fully convolutional pass; `cost_map_per_tile` is the straightforward reference it must equal. Only the seen
tiles' rows are computed, in a few bands of whole tile rows, each across its own rows' seen columns (`seen_bands`):
every tile outside them is unknown whatever it shows.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np
import torch

from ..models.model import PaternModel
from ..models.networks import VisualEncoder
from .bev import BevProjector


@dataclass(frozen=True)
class CostMapConfig:
    """How a BEV frame is cut into tiles and what an unseen tile costs."""

    tile_px: int = 64  # tile side, px: the patch size the model was trained on (the paper)
    stride_px: int = 32  # tile spacing, px (half a tile: the paper's BEV gives 22 x 45 tiles)
    min_valid: float = 0.5  # a tile with less of its pixels seen is unknown (the original planner)
    unknown_cost: float = 1.0  # cost of unknown ground: exp(-u) at u = 0, the worst a softplus utility gives
    # Row bands the seen tiles are computed in at most, each across its own columns (`seen_bands`; the exported
    # graph's are of equal row counts, `ExportConfig.graph_bands`): the seen tiles form a diamond, and on the paper's
    # BEV 2 bands cover ~10 % fewer pixels than their one box, 3 ~12 %. On the fully convolutional path any value
    # gives the same bits for a valid tile (tested); the per-tile path (padded models) embeds each band's tiles
    # apart, the same within 1e-4. 1, the one box: in torch, measured idle over five runs, 3 bands were no faster
    # (0.86-1.09x on 2 threads, 0.97-1.09x on one: each pass's thread start-up costs about what the pixels save),
    # while onnxruntime's were 1.07-1.19x in every run (bench/costmap.py).
    max_bands: int = 1
    # A pass's own cost beyond its pixels', in pixels: ~0.1 ms of one core, what ~4k BEV pixels' convolutions take
    # (bench/costmap.py, one thread in CPU time: 1-4 bands 20.8, 19.1, 18.9, 18.7 ms): a band is split off only
    # where it saves more. 0 = pixels alone.
    pass_px: int = 4096

    def validate(self) -> None:
        if not (self.tile_px > 0 and 0 < self.stride_px and 0 < self.min_valid <= 1 and self.unknown_cost >= 0
                and self.max_bands >= 1 and self.pass_px >= 0):
            raise ValueError("cost map tile_px, stride_px and max_bands must be positive, pass_px not negative, "
                             "min_valid in (0, 1]")


@dataclass
class CostMap:
    """The cost of each tile of one BEV frame, with how much of each tile was seen."""

    cost: np.ndarray  # (R, C) float32 exp(-u_vis) per tile; unknown_cost where not valid
    utility: np.ndarray  # (R, C) float32 u_vis per tile; NaN where not valid
    phi: np.ndarray  # (R, C, 8) float32 φ_vis per tile (NaN outside `seen_bands`); (R, C, 0) from an exported graph
    valid: np.ndarray  # (R, C) bool: enough of the tile was seen
    coverage: np.ndarray  # (R, C) float32 fraction of each tile's pixels that were seen
    forward: np.ndarray  # (R,) tile-centre distance ahead of the robot, m
    left: np.ndarray  # (C,) tile-centre offset to the robot's left, m
    stride_m: float  # tile spacing, m

    def lookup(self, forward: np.ndarray, left: np.ndarray, unknown: float) -> np.ndarray:
        """Cost at robot-frame points from the nearest tile centre; `unknown` off the map."""
        r = np.rint((self.forward[0] - np.asarray(forward)) / self.stride_m).astype(int)
        c = np.rint((self.left[0] - np.asarray(left)) / self.stride_m).astype(int)
        inside = (r >= 0) & (r < self.cost.shape[0]) & (c >= 0) & (c < self.cost.shape[1])
        out = np.full(np.shape(r), unknown, np.float32)
        out[inside] = self.cost[r[inside], c[inside]]
        return out


def tile_grid(shape: tuple[int, int], cfg: CostMapConfig) -> tuple[np.ndarray, np.ndarray]:
    """Top-left row and column offsets of the tiles that fit in a BEV of `shape`."""
    h, w = shape
    return np.arange(0, h - cfg.tile_px + 1, cfg.stride_px), np.arange(0, w - cfg.tile_px + 1, cfg.stride_px)


def tile_valid_fraction(valid_px: np.ndarray, cfg: CostMapConfig) -> np.ndarray:
    rows, cols = tile_grid(valid_px.shape, cfg)
    ii = cv2.integral(valid_px.astype(np.uint8))
    t = cfg.tile_px
    s = ii[rows[:, None] + t, cols[None] + t] - ii[rows[:, None], cols[None] + t] \
        - ii[rows[:, None] + t, cols[None]] + ii[rows[:, None], cols[None]]
    return s / float(t * t)


def _fully_convolutional(model: PaternModel, cfg: CostMapConfig) -> int | None:
    """The last conv layer's stride over the whole BEV that lands on the tile grid, or None if the model's
    trunk does not allow an exact fully convolutional pass (padding, or a stride off the feature grid)."""
    f = model.f_vis
    if model.arch.vis_padding != 0 or cfg.tile_px != 64:
        return None
    step = f.pool * 4  # input pixels per feature of the second conv layer
    if cfg.stride_px % step:
        return None
    side = cfg.tile_px // f.pool
    for conv in f.layers():  # valid 5x5 convolutions of stride 2: the tile must shrink to one feature
        side = (side - conv.kernel_size[0]) // conv.stride[0] + 1
    return cfg.stride_px // step if side == 1 else None


def seen_box(frac: np.ndarray, cfg: CostMapConfig) -> tuple[slice, slice]:
    """Tile rows and columns of the smallest box holding every valid tile (empty if none is)."""
    valid = frac >= cfg.min_valid
    rows, cols = np.nonzero(valid.any(1))[0], np.nonzero(valid.any(0))[0]
    if rows.size == 0:
        return slice(0, 0), slice(0, 0)
    return slice(int(rows[0]), int(rows[-1]) + 1), slice(int(cols[0]), int(cols[-1]) + 1)


def seen_bands(frac: np.ndarray, cfg: CostMapConfig) -> list[tuple[slice, slice]]:
    """At most `cfg.max_bands` boxes of consecutive tile rows of `seen_box`, each as wide as its rows' valid tiles
    reach, that hold every valid tile for the least work: the BEV pixels they cover (what a pass's convolutions
    take) plus `cfg.pass_px` per band, the exact split by dynamic programming over the rows. Rows with no valid
    tile may fall outside every band; none if no tile is valid."""
    valid = frac >= cfg.min_valid
    box = seen_box(frac, cfg)
    r0, n = box[0].start, box[0].stop - box[0].start
    if n == 0:
        return []
    if cfg.max_bands == 1:  # the one box (the search below would find it too)
        return [box]
    seen = valid[box[0]]
    any_seen = seen.any(1)  # each row's first and last valid column (a row with none: past either end)
    lo = np.where(any_seen, seen.argmax(1), frac.shape[1])
    hi = np.where(any_seen, frac.shape[1] - 1 - seen[:, ::-1].argmax(1), -1)
    s, t = cfg.stride_px, cfg.tile_px
    work = np.full((n + 1, n + 1), np.inf)  # work[a, b]: the band of rows a..b-1 (box-relative); 0 if it sees none
    for a in range(n):
        left, right, more_rows = np.minimum.accumulate(lo[a:]), np.maximum.accumulate(hi[a:]), np.arange(n - a)
        work[a, a + 1:] = np.where(right >= left, (more_rows * s + t) * ((right - left) * s + t) + cfg.pass_px, 0)
    # best[b]: the least work of rows 0..b-1 in at most k bands; starts[k - 1][b]: where their last band begins (a
    # split into one band more only replaces one that is strictly worse, so ties keep the fewer passes).
    best, starts = work[0].copy(), [np.zeros(n + 1, int)]
    for _ in range(1, cfg.max_bands):
        total = best[:, None] + work  # [a, b]: rows 0..a-1 as best split so far, then the band a..b-1
        better = total.min(0) < best
        starts.append(np.where(better, total.argmin(0), starts[-1]))
        best = np.where(better, total.min(0), best)
    bands: list[tuple[slice, slice]] = []
    b, k = n, len(starts) - 1
    while b > 0:
        a = int(starts[max(k, 0)][b])
        c0, c1 = int(lo[a:b].min()), int(hi[a:b].max())
        if c1 >= c0:
            bands.append((slice(r0 + a, r0 + b), slice(c0, c1 + 1)))
        b, k = a, k - 1
    return bands[::-1]


def rows_used(proj: BevProjector, cfg: CostMapConfig, frac: np.ndarray) -> int:
    """BEV rows (from the far edge) that the cost map and the seen pixels lie in: `BevProjector.project(rows=)`
    may leave the rest out."""
    box = seen_box(frac, cfg)
    tiles = _box_pixels(box, cfg)[0].stop if box[0].stop > box[0].start else 0
    return max(tiles, proj.seen_rows)


def cols_used(proj: BevProjector, cfg: CostMapConfig, frac: np.ndarray) -> int:
    """BEV columns (from the left edge) that the cost map's tiles lie in, rounded up to 64: `project(cols=)` may
    leave the rest out. (OpenCV warps a row's last columns past a multiple of its vector width one by one, in
    other arithmetic: the rounding keeps every tile's pixels in the vector part, as in the whole BEV's warp.)"""
    box = seen_box(frac, cfg)
    cols = _box_pixels(box, cfg)[1].stop if box[1].stop > box[1].start else 1
    return min(proj.cfg.width_px, -(-cols // 64) * 64)


def _box_pixels(box: tuple[slice, slice], cfg: CostMapConfig) -> tuple[slice, slice]:
    """The BEV pixels the tiles of `box` cover."""
    (r, c), s, t = box, cfg.stride_px, cfg.tile_px
    return slice(r.start * s, (r.stop - 1) * s + t), slice(c.start * s, (c.stop - 1) * s + t)


def pooled_mean(pixels: np.ndarray, pool: int) -> np.ndarray:
    """uint8 HWC pixels (H, W divisible by `pool`) averaged over pool x pool blocks, float32 HWC: an exact mean
    (a sum of at most 64 integers, times 1/pool², a power of 2), the same bits as `avg_pool2d` of the integers."""
    x = pixels.astype(np.float32)
    if pool == 1:
        return x
    return cv2.resize(x, (x.shape[1] // pool, x.shape[0] // pool), interpolation=cv2.INTER_AREA)


def trunk_of_pooled(f_vis: VisualEncoder, pooled: torch.Tensor, last_stride: int,
                    weights: list[torch.Tensor] | None = None) -> torch.Tensor:
    """The trunk's features (`VisualEncoder.features`) of BEV pixels already averaged pool x pool, 0-255 (NCHW):
    normalised after pooling, on 4x fewer values (the same up to rounding, ~1e-7 in cost)."""
    return f_vis.convolve(pooled / 255.0 - 0.5, last_stride=last_stride, weights=weights)


@torch.inference_mode()
def _phi_fully_convolutional(model: PaternModel, bev: np.ndarray, last_stride: int, box: tuple[slice, slice],
                             cfg: CostMapConfig, weights: list[torch.Tensor] | None = None) -> np.ndarray:
    """φ_vis (rows, cols, 8) of the tiles of `box` in one pass over its pixels (`weights`: as `convolve`'s)."""
    n = (box[0].stop - box[0].start, box[1].stop - box[1].start)
    # Pooled first, on the integers (4x fewer values to normalise), then the convolutions channels-last: the HWC
    # array is an NHWC tensor as it is, and oneDNN's channels-last kernels take half the time of NCHW's here.
    x = torch.from_numpy(pooled_mean(bev[_box_pixels(box, cfg)], model.f_vis.pool))[None].permute(0, 3, 1, 2)
    feats = trunk_of_pooled(model.f_vis, x, last_stride, weights)[0, :, : n[0], : n[1]]
    return model.f_vis.embed(feats.permute(1, 2, 0).reshape(-1, feats.shape[0])).numpy().reshape(*n, -1)


def extract_tiles(bev: np.ndarray, cfg: CostMapConfig) -> np.ndarray:
    """Every tile of the grid, (R * C, tile, tile, 3), in row-major order."""
    rows, cols = tile_grid(bev.shape[:2], cfg)
    t = cfg.tile_px
    return np.stack([bev[r:r + t, c:c + t] for r in rows for c in cols])


def _centres(proj: BevProjector, cfg: CostMapConfig) -> tuple[np.ndarray, np.ndarray]:
    """(forward of each tile row's centre, left of each tile column's centre), m."""
    rows, cols = tile_grid(proj.valid.shape, cfg)
    half = (cfg.tile_px - 1) / 2.0
    forward, _ = proj.ground(rows + half, np.zeros_like(rows))
    _, left = proj.ground(np.zeros_like(cols), cols + half)
    return forward, left


def _assemble(model: PaternModel, phi: np.ndarray, frac: np.ndarray, proj: BevProjector,
              cfg: CostMapConfig, box: tuple[slice, slice] | None = None) -> CostMap:
    """The map from the φ of the tiles in `box` (default: every tile)."""
    box = box or (slice(0, frac.shape[0]), slice(0, frac.shape[1]))
    full = np.full((*frac.shape, phi.shape[-1]), np.nan, np.float32)
    full[box] = phi
    u = np.full(frac.shape, np.nan, np.float32)
    if phi.size:
        u[box] = model.utility_vis(phi.reshape(-1, phi.shape[-1])).reshape(phi.shape[:2])
    valid = frac >= cfg.min_valid
    forward, left = _centres(proj, cfg)
    return CostMap(cost=np.where(valid, np.exp(-u), cfg.unknown_cost).astype(np.float32),
                   utility=np.where(valid, u, np.nan).astype(np.float32), phi=full, valid=valid,
                   coverage=frac.astype(np.float32), forward=forward, left=left,
                   stride_m=cfg.stride_px / proj.cfg.px_per_m)


def cost_map(model: PaternModel, bev: np.ndarray, proj: BevProjector, cfg: CostMapConfig = CostMapConfig(),
             frac: np.ndarray | None = None) -> CostMap:
    """The cost map of one RGB BEV made by `proj`; `frac` caches `tile_valid_fraction(proj.valid)`. Only the
    tiles in `seen_bands` are computed, one fully convolutional pass per band where the model's trunk allows it
    (else each tile cut out and embedded on its own), exactly as in a pass over the whole BEV."""
    frac = tile_valid_fraction(proj.valid, cfg) if frac is None else frac
    box = seen_box(frac, cfg)
    (r0, r1), (c0, c1) = (box[0].start, box[0].stop), (box[1].start, box[1].stop)
    phi = np.full((r1 - r0, c1 - c0, model.f_vis.head.out_features), np.nan, np.float32)
    last = _fully_convolutional(model, cfg)
    weights = model.f_vis.channels_last_weights() if last is not None and r1 > r0 else None  # once, for every band
    for band in seen_bands(frac, cfg):
        rows, cols = slice(band[0].start - r0, band[0].stop - r0), slice(band[1].start - c0, band[1].stop - c0)
        if last is not None:
            phi[rows, cols] = _phi_fully_convolutional(model, bev, last, band, cfg, weights)
        else:
            tiles = extract_tiles(bev[_box_pixels(band, cfg)], cfg)
            phi[rows, cols] = model.embed_patches(tiles).reshape(rows.stop - rows.start, cols.stop - cols.start, -1)
    # The box's tiles through u_vis in one batch, the tiles of no band NaN: a GEMM's bits depend on its batch size
    # (its blocking), so every valid tile's cost keeps the bits of the one-box pass.
    return _assemble(model, phi, frac, proj, cfg, box)


def cost_map_per_tile(model: PaternModel, bev: np.ndarray, proj: BevProjector,
                      cfg: CostMapConfig = CostMapConfig()) -> CostMap:
    """The reference: every tile cut out and embedded on its own, as the training patches are."""
    frac = tile_valid_fraction(proj.valid, cfg)
    phi = model.embed_patches(extract_tiles(bev, cfg)).reshape(*frac.shape, -1)
    return _assemble(model, phi, frac, proj, cfg)


def cost_map_of_grid(cost: np.ndarray, frac: np.ndarray, proj: BevProjector, cfg: CostMapConfig) -> CostMap:
    """The cost map of a tile cost grid computed elsewhere (an exported graph: already unknown_cost where not
    valid); u_vis is -log(cost), φ_vis is not known there (R, C, 0)."""
    valid = frac >= cfg.min_valid
    forward, left = _centres(proj, cfg)
    with np.errstate(divide="ignore"):  # a cost that underflowed to 0 is an infinite utility, as it was
        u = np.where(valid, -np.log(cost), np.nan).astype(np.float32)
    return CostMap(cost=np.asarray(cost, np.float32), utility=u, phi=np.zeros((*frac.shape, 0), np.float32),
                   valid=valid, coverage=frac.astype(np.float32), forward=forward, left=left,
                   stride_m=cfg.stride_px / proj.cfg.px_per_m)


class CostBackend(Protocol):
    """What computes the cost map of one BEV made by `proj` (`frac`: its cached `tile_valid_fraction`): the model in
    torch (`TorchCosts`) or its exported graph in onnxruntime (workbench.export.runtime.OnnxCosts)."""

    def __call__(self, bev: np.ndarray, proj: BevProjector, cfg: CostMapConfig, frac: np.ndarray) -> CostMap: ...


@dataclass(frozen=True)
class TorchCosts:
    """The default backend: `cost_map` on the model itself."""

    model: PaternModel

    def __call__(self, bev: np.ndarray, proj: BevProjector, cfg: CostMapConfig, frac: np.ndarray) -> CostMap:
        return cost_map(self.model, bev, proj, cfg, frac)
