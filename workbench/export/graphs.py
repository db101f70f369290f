"""The two deployment graphs as torch modules over the model's own networks: patches -> cost, and one BEV (with the
camera's per-tile valid fraction) -> the tile cost grid, computed as `plan.costmap.cost_map` does."""

from __future__ import annotations

import torch
from torch import nn

from ..models.model import PaternModel
from ..plan.costmap import CostMapConfig, _fully_convolutional


class PatchCost(nn.Module):
    """uint8 RGB patches (N, 64, 64, 3) -> exp(-u_vis(f_vis(patch))) (N,): `PaternModel.cost`."""

    def __init__(self, model: PaternModel):
        super().__init__()
        self.f_vis, self.u_vis = model.f_vis, model.u_vis

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        return torch.exp(-self.u_vis(self.f_vis(patches.permute(0, 3, 1, 2))))


class BevCost(nn.Module):
    """uint8 RGB BEV (H, W, 3) and the tiles' valid fraction (R, C) -> the tile cost grid (R, C), unknown_cost where
    less than min_valid of a tile was seen. One fully convolutional pass where the trunk allows it (valid
    convolutions, as `cost_map`), else every tile cut out (unfold) and embedded on its own (`cost_map_per_tile`)."""

    def __init__(self, model: PaternModel, cfg: CostMapConfig, grid: tuple[int, int]):
        super().__init__()
        self.f_vis, self.u_vis = model.f_vis, model.u_vis
        self.cfg, self.grid = cfg, grid
        self.last_stride = _fully_convolutional(model, cfg)

    def forward(self, bev: torch.Tensor, valid_fraction: torch.Tensor) -> torch.Tensor:
        r, c = self.grid
        t, s = self.cfg.tile_px, self.cfg.stride_px
        x = bev.permute(2, 0, 1)[None]
        if self.last_stride is not None:
            feats = self.f_vis.features(x, last_stride=self.last_stride)[0, :, :r, :c]
            phi = self.f_vis.embed(feats.permute(1, 2, 0).reshape(r * c, feats.shape[0]))
        else:
            tiles = x[0].unfold(1, t, s).unfold(2, t, s)[:, :r, :c]  # (3, R, C, t, t)
            phi = self.f_vis(tiles.permute(1, 2, 0, 3, 4).reshape(r * c, 3, t, t))
        cost = torch.exp(-self.u_vis(phi)).reshape(r, c)
        unknown = torch.full_like(cost, self.cfg.unknown_cost)
        return torch.where(valid_fraction >= self.cfg.min_valid, cost, unknown)

