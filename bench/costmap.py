"""Benchmark the cost map of one camera frame at the paper's BEV size (749 x 1476 px, stride 32): the fully
convolutional pass against the straightforward per-tile reference, in the same run.

Run: python bench/costmap.py        (targets: equal within 1e-4; median <= 50 ms on this 2-core machine)
"""

from __future__ import annotations

import cv2
import numpy as np
import torch
from timing import median_ms  # bench/timing.py: scripts here run with bench/ on the path

from workbench.geometry import planar_pose
from workbench.models.meta import ModelMeta
from workbench.models.model import PaternModel
from workbench.models.networks import Architecture
from workbench.plan.bev import BevProjector
from workbench.plan.costmap import CostMapConfig, cost_map, cost_map_per_tile, tile_valid_fraction
from workbench.sim.camera import Renderer, lighting
from workbench.sim.simulate import SimConfig, plan


def scene():
    """A PATERN model, one camera frame of env1 and its BEV: what the cost map of a frame is timed on."""
    torch.manual_seed(0)
    model = PaternModel(Architecture(), 210, ModelMeta([], [f"f{i}" for i in range(210)]))  # timing and equality hold for any weights
    sim = plan(SimConfig("env1", seed=0))
    rig, bh = sim.config.rig, sim.config.robot.body_height
    renderer = Renderer(sim.world, rig, lighting("day"), bh, np.zeros(1), np.random.default_rng(0))
    proj = BevProjector(rig.camera(), planar_pose(0, 0, 0, bh) @ rig.t_body_optical(bh))
    frame = renderer.render(0, 2.0, -1.5, -0.5, 0.8)
    bev = proj.project(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    return model, frame, bev, proj


def main() -> None:
    torch.set_num_threads(2)
    model, frame, bev, proj = scene()
    cfg = CostMapConfig()
    frac = tile_valid_fraction(proj.valid, cfg)
    fast, ref = cost_map(model, bev, proj, cfg, frac), cost_map_per_tile(model, bev, proj, cfg)
    diff = float(np.abs(fast.cost - ref.cost).max())
    t_fast = median_ms(lambda: cost_map(model, bev, proj, cfg, frac), 15)
    t_ref = median_ms(lambda: cost_map_per_tile(model, bev, proj, cfg), 5)
    t_bev = median_ms(lambda: proj.project(frame), 15)
    r, c = fast.cost.shape
    print(f"BEV {bev.shape[0]} x {bev.shape[1]} px, stride {cfg.stride_px}: {r} x {c} = {r * c} tiles "
          f"({int(fast.valid.sum())} seen)")
    print(f"fully convolutional: {t_fast:.1f} ms median (target <= 50 ms, >= 20 Hz)")
    print(f"per-tile reference:  {t_ref:.1f} ms median")
    print(f"speed-up: {t_ref / t_fast:.1f}x; max |cost difference| {diff:.2e} (target <= 1e-4)")
    print(f"BEV warp of the frame: {t_bev:.1f} ms median")


if __name__ == "__main__":
    main()
