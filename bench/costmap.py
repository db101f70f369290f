"""Benchmark the cost map of one camera frame at the paper's BEV size (749 x 1476 px, stride 32): the fully
convolutional pass against the straightforward per-tile reference, and the exported bev_cost.onnx in onnxruntime
(`evaluate --cost-backend onnx`) against torch, in the same run on the same 2 threads.

Run: python bench/costmap.py        (targets: equal within 1e-4; median <= 50 ms on this 2-core machine)
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from timing import median_ms  # bench/timing.py: scripts here run with bench/ on the path

from workbench.export.artifact import export
from workbench.export.runtime import OnnxCosts
from workbench.geometry import planar_pose
from workbench.models.meta import ModelMeta
from workbench.models.model import PaternModel
from workbench.models.networks import Architecture
from workbench.plan.bev import BevProjector
from workbench.plan.costmap import (
    CostMapConfig,
    _assemble,
    _fully_convolutional,
    _phi_fully_convolutional,
    cost_map,
    cost_map_per_tile,
    rows_used,
    tile_valid_fraction,
)
from workbench.sim.camera import Renderer, lighting
from workbench.sim.simulate import SimConfig, plan


def scene():
    """A PATERN model, one camera frame of env1 and its BEV: what the cost map of a frame is timed on."""
    torch.manual_seed(0)
    # Timing and equality hold for any weights; a one-terrain ranking so that the saved model loads for export.
    model = PaternModel(Architecture(), 210, ModelMeta([["any"]], [f"f{i}" for i in range(210)]))
    sim = plan(SimConfig("env1", seed=0))
    rig, bh = sim.config.rig, sim.config.robot.body_height
    renderer = Renderer(sim.world, rig, lighting("day"), bh, np.zeros(1), np.random.default_rng(0))
    proj = BevProjector(rig.camera(), planar_pose(0, 0, 0, bh) @ rig.t_body_optical(bh))
    frame = renderer.render(0, 2.0, -1.5, -0.5, 0.8)
    bev = proj.project(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB))
    return model, frame, bev, proj


def interleaved_ms(fns, repeats: int) -> list[float]:
    """Median ms of each of `fns`, called in turn `repeats` times after a warm-up call each."""
    for fn in fns:
        fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for fn, t in zip(fns, times):
            t0 = time.perf_counter()
            fn()
            t.append(time.perf_counter() - t0)
    return [1e3 * float(np.median(t)) for t in times]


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
    print(f"fully convolutional (the seen box): {t_fast:.1f} ms median (target <= 50 ms, >= 20 Hz)")
    print(f"per-tile reference:  {t_ref:.1f} ms median")
    print(f"speed-up: {t_ref / t_fast:.1f}x; max |cost difference| {diff:.2e} (target <= 1e-4)")
    print(f"BEV warp of the frame: {t_bev:.1f} ms median")
    # What the closed loop saves, bit for bit: only the box around the seen tiles, from a BEV warped only as far
    # down as they and the seen pixels reach, against the pass over every tile of the whole BEV.
    whole = (slice(0, frac.shape[0]), slice(0, frac.shape[1]))
    last = _fully_convolutional(model, cfg)
    rows = rows_used(proj, cfg, frac)
    t_box, t_whole = interleaved_ms([lambda: cost_map(model, bev, proj, cfg, frac), lambda: _assemble(
        model, _phi_fully_convolutional(model, bev, last, whole, cfg), frac, proj, cfg)], 15)
    t_rows, t_all = interleaved_ms([lambda: proj.project(frame, rows=rows), lambda: proj.project(frame)], 15)
    print(f"seen box ({int(fast.valid.sum())} valid tiles): {t_box:.1f} ms vs every tile {t_whole:.1f} ms: "
          f"{t_whole / t_box:.2f}x; warp of {rows} rows {t_rows:.1f} ms vs {bev.shape[0]} rows {t_all:.1f} ms: "
          f"{t_all / t_rows:.2f}x")
    with tempfile.TemporaryDirectory() as tmp:  # the artifact is what runs: the model saved, then exported
        model.save(Path(tmp) / "model")
        export(Path(tmp) / "model", Path(tmp) / "export")
        onnx = OnnxCosts(Path(tmp) / "export", threads=2)
        # Interleaved, call for call: on a shared machine the load drifts, and the ratio should not see it.
        t_onnx, t_torch = interleaved_ms([lambda: onnx(bev, proj, cfg, frac),
                                          lambda: cost_map(model, bev, proj, cfg, frac)], 15)
        d_onnx = float(np.abs(onnx(bev, proj, cfg, frac).cost - fast.cost).max())
    print(f"onnxruntime (bev_cost.onnx: every tile, 2 threads): {t_onnx:.1f} ms median vs torch (the seen box) "
          f"{t_torch:.1f} ms: "
          f"{t_torch / t_onnx:.2f}x; max |cost difference| {d_onnx:.2e} (target <= 1e-4)")


if __name__ == "__main__":
    main()
