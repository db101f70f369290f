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
    less than min_valid of a tile was seen. Only the box around the seen tiles (`plan.costmap.seen_box`, found from
    the valid fraction inside the graph) is computed: one fully convolutional pass over its pixels where the trunk
    allows it (valid convolutions, as `cost_map`), else each of its tiles cut out and embedded on its own
    (`cost_map_per_tile`). Every tile outside the box is unseen, so unknown_cost whatever it shows."""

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

    def forward(self, bev: torch.Tensor, valid_fraction: torch.Tensor) -> torch.Tensor:
        t, s = self.cfg.tile_px, self.cfg.stride_px
        valid = valid_fraction >= self.cfg.min_valid
        r0, r1 = self._box(valid.any(1), self.grid[0])
        c0, c1 = self._box(valid.any(0), self.grid[1])
        x = bev[r0 * s: r1 * s + t, c0 * s: c1 * s + t].permute(2, 0, 1)[None]  # the box's pixels, NCHW
        if self.last_stride is not None:  # pooled as the integers they are, as `cost_map` pools them
            pool = self.f_vis.pool
            pooled = F.avg_pool2d(x.float(), pool) if pool > 1 else x.float()
            feats = trunk_of_pooled(self.f_vis, pooled, self.last_stride)[0]
            phi = self.f_vis.embed(feats.permute(1, 2, 0).reshape(-1, feats.shape[0]))
        else:  # the box's tiles gathered (ONNX's unfold needs a size known when exported; the box's is not)
            rows = (torch.arange(self.grid[0])[: r1 - r0 + 1, None] * s + torch.arange(t)[None]).reshape(-1)
            cols = (torch.arange(self.grid[1])[: c1 - c0 + 1, None] * s + torch.arange(t)[None]).reshape(-1)
            tiles = x[0].index_select(1, rows).index_select(2, cols).unflatten(2, (-1, t)).unflatten(1, (-1, t))
            phi = self.f_vis(tiles.permute(1, 3, 0, 2, 4).reshape(-1, 3, t, t))
        box_cost = torch.exp(-self.u_vis(phi))  # the box's tiles, row-major
        # Back onto the whole grid: each tile takes its box tile's cost (clamped: the tiles outside the box are
        # not valid, and the mask below gives them unknown_cost).
        rows = torch.minimum(torch.clamp(torch.arange(self.grid[0]) - r0, min=0), r1 - r0)
        cols = torch.minimum(torch.clamp(torch.arange(self.grid[1]) - c0, min=0), c1 - c0)
        cost = box_cost[rows[:, None] * (c1 - c0 + 1) + cols[None]]
        return torch.where(valid, cost, torch.full_like(cost, self.cfg.unknown_cost))
