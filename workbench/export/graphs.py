"""The two deployment graphs as torch modules over the model's own networks: patches -> cost, and one BEV (with the
camera's per-tile valid fraction) -> the tile cost grid, computed as `plan.costmap.cost_map` does."""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from ..models.model import PaternModel
from ..plan.costmap import CostMapConfig, _fully_convolutional, trunk_of_pooled


class PatchCost(nn.Module):
    """uint8 RGB patches (N, 64, 64, 3) -> exp(-u_vis(f_vis(patch))) (N,): `PaternModel.cost`."""

    def __init__(self, model: PaternModel):
        super().__init__()
        self.f_vis, self.u_vis = model.f_vis, model.u_vis

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        return torch.exp(-self.u_vis(self.f_vis(patches.permute(0, 3, 1, 2))))


class BevCost(nn.Module):
    """uint8 RGB BEV (H, W, 3) and the tiles' valid fraction (R, C) -> the tile cost grid (R, C), unknown_cost where
    less than min_valid of a tile was seen. Only the seen tiles' rows are computed (found from the valid fraction
    inside the graph), in `cfg.max_bands` bands of as equal tile-row counts as they split into, each across its own
    rows' seen columns (`plan.costmap.seen_bands` splits them where they take the fewest pixels, which a graph of
    dynamic slices cannot search for): per band one fully convolutional pass over its pixels where the trunk allows
    it (valid convolutions, as `cost_map`), else each of its tiles cut out and embedded on its own
    (`cost_map_per_tile`). Every tile outside the bands is unseen, so unknown_cost whatever it shows."""

    def __init__(self, model: PaternModel, cfg: CostMapConfig, grid: tuple[int, int]):
        super().__init__()
        self.f_vis, self.u_vis = model.f_vis, model.u_vis
        self.cfg, self.grid = cfg, grid
        self.last_stride = _fully_convolutional(model, cfg)

    def _box(self, seen: torch.Tensor, n: int) -> tuple[torch.Tensor, torch.Tensor]:
        """First and last index where `seen` (n,) holds (as tensors, so the graph keeps them dynamic); a one-tile
        box at 0 if it holds nowhere (every tile then costs unknown_cost anyway)."""
        s = seen.to(torch.int64)
        first = torch.argmax(s)
        last = torch.max(s * torch.arange(n))
        return first, torch.maximum(last, first)

    def _band_cost(self, bev: torch.Tensor, r0: torch.Tensor, r1: torch.Tensor, c0: torch.Tensor,
                   c1: torch.Tensor) -> torch.Tensor:
        """exp(-u_vis) of the tiles of rows r0..r1 and columns c0..c1 (inclusive), row-major."""
        t, s = self.cfg.tile_px, self.cfg.stride_px
        x = bev[r0 * s: r1 * s + t, c0 * s: c1 * s + t].permute(2, 0, 1)[None]  # the band's pixels, NCHW
        if self.last_stride is not None:  # pooled as the integers they are, as `cost_map` pools them
            pool = self.f_vis.pool
            pooled = F.avg_pool2d(x.float(), pool) if pool > 1 else x.float()
            feats = trunk_of_pooled(self.f_vis, pooled, self.last_stride)[0]
            phi = self.f_vis.embed(feats.permute(1, 2, 0).reshape(-1, feats.shape[0]))
        else:  # the band's tiles gathered (ONNX's unfold needs a size known when exported; the band's is not)
            rows = (torch.arange(self.grid[0])[: r1 - r0 + 1, None] * s + torch.arange(t)[None]).reshape(-1)
            cols = (torch.arange(self.grid[1])[: c1 - c0 + 1, None] * s + torch.arange(t)[None]).reshape(-1)
            tiles = x[0].index_select(1, rows).index_select(2, cols).unflatten(2, (-1, t)).unflatten(1, (-1, t))
            phi = self.f_vis(tiles.permute(1, 3, 0, 2, 4).reshape(-1, 3, t, t))
        return torch.exp(-self.u_vis(phi))

    def forward(self, bev: torch.Tensor, valid_fraction: torch.Tensor) -> torch.Tensor:
        valid = valid_fraction >= self.cfg.min_valid
        r0, r1 = self._box(valid.any(1), self.grid[0])
        n, k = r1 - r0 + 1, self.cfg.max_bands
        starts = [r0 + (i * n) // k for i in range(k + 1)]  # band i: rows starts[i]..starts[i + 1] - 1
        costs, firsts, heights, lefts, widths = [], [], [], [], []
        for i in range(k):  # an empty band (fewer rows than bands) computes one tile that no tile reads
            a, b = starts[i], torch.maximum(starts[i + 1] - 1, starts[i])
            c0, c1 = self._box(valid[a: b + 1].any(0), self.grid[1])
            costs.append(self._band_cost(bev, a, b, c0, c1).reshape(-1))
            firsts.append(a)
            heights.append(b - a + 1)
            lefts.append(c0)
            widths.append(c1 - c0 + 1)
        # Back onto the whole grid: each row takes the last band starting at or above it (so not an empty one),
        # each tile its band tile's cost (clamped: the tiles outside the bands are not valid, and the mask below
        # gives them unknown_cost).
        grid_rows = torch.arange(self.grid[0])
        band = sum((grid_rows >= starts[i]).to(torch.int64) for i in range(1, k)) if k > 1 \
            else torch.zeros_like(grid_rows)
        size = torch.stack([h * w for h, w in zip(heights, widths)])
        offset = (torch.cumsum(size, 0) - size)[band]
        first, height, left, width = (torch.stack(v)[band] for v in (firsts, heights, lefts, widths))
        rows = torch.minimum(torch.clamp(grid_rows - first, min=0), height - 1)
        cols = torch.minimum(torch.clamp(torch.arange(self.grid[1])[None] - left[:, None], min=0), width[:, None] - 1)
        cost = torch.cat(costs)[(offset + rows * width)[:, None] + cols]
        return torch.where(valid, cost, torch.full_like(cost, self.cfg.unknown_cost))
