"""Benchmark the cost map of one camera frame at the paper's BEV size (749 x 1476 px, stride 32), in one process on
the same 2 threads: the seen box in torch against the function as it was before (kept here as the baseline) and
the straightforward per-tile reference, and the exported bev_cost.onnx in onnxruntime (`evaluate --cost-backend
onnx`) against torch; the seen tiles' row bands (`seen_bands`, `BevCost`'s equal ones) against their one box, in
torch and in onnxruntime.

Run: python bench/costmap.py         (targets: torch <= 15 ms; onnxruntime >= 1.0x torch; equal within 1e-4)
     env $(python scripts/narrow_simd.py) python bench/costmap.py     (torch held to AVX2; onnxruntime cannot be)
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from timing import median_ms  # bench/timing.py: scripts here run with bench/ on the path

from workbench.export.artifact import ExportConfig, export
from workbench.export.runtime import OnnxCosts
from workbench.geometry import planar_pose
from workbench.models.meta import ModelMeta
from workbench.models.model import PaternModel
from workbench.models.networks import Architecture
from workbench.plan.bev import BevProjector
from workbench.plan.costmap import (
    CostMapConfig,
    _assemble,
    _box_pixels,
    _fully_convolutional,
    _phi_fully_convolutional,
    cost_map,
    cost_map_per_tile,
    rows_used,
    seen_bands,
    seen_box,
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


FASTEST: dict[int, float] = {}  # id(fn) -> its fastest call, ms: on a loaded machine, nearer what an idle one takes


def interleaved_ms(fns, repeats: int, clock=time.perf_counter) -> list[float]:
    """Median ms of each of `fns`, called in turn `repeats` times after a warm-up call each (wall time, or the
    calling thread's CPU time with clock=time.thread_time)."""
    for fn in fns:
        fn()
    times: list[list[float]] = [[] for _ in fns]
    for _ in range(repeats):
        for fn, t in zip(fns, times):
            t0 = clock()
            fn()
            t.append(clock() - t0)
    FASTEST.update({id(fn): 1e3 * min(t) for fn, t in zip(fns, times)})
    return [1e3 * float(np.median(t)) for t in times]


@torch.no_grad()
def baseline_phi(model, bev, last_stride, box, cfg):
    """The seen box's φ as `_phi_fully_convolutional` computed it before issue 31 (the baseline the new pass is
    timed and compared against): the box's pixels normalised at full size, then pooled and convolved NCHW."""
    n = (box[0].stop - box[0].start, box[1].stop - box[1].start)
    x = torch.from_numpy(np.ascontiguousarray(bev[_box_pixels(box, cfg)])).permute(2, 0, 1).contiguous()[None]
    feats = model.f_vis.features(x, last_stride=last_stride)[0, :, : n[0], : n[1]]
    return model.f_vis.embed(feats.permute(1, 2, 0).reshape(-1, feats.shape[0])).numpy().reshape(*n, -1)


def band_text(bands, box, cfg) -> str:
    """The bands' tile rows and columns, and the pixels they cover against their box's."""
    def px(b):
        r, c = _box_pixels(b, cfg)
        return (r.stop - r.start) * (c.stop - c.start)
    parts = ", ".join(f"rows {r.start}-{r.stop - 1} x cols {c.start}-{c.stop - 1}" for r, c in bands)
    return f"{parts}: {sum(map(px, bands)) / px(box):.3f} of the box's pixels"


def simd() -> str:
    """What each library may use: torch's ATen and oneDNN levels (env settings), onnxruntime's MLAS its own."""
    return (f"torch ATen {torch.backends.cpu.get_cpu_capability()}, oneDNN "
            f"{os.environ.get('ONEDNN_MAX_CPU_ISA', 'all this CPU has')}; onnxruntime MLAS: all this CPU has (it "
            "picks its kernels from CPUID, no setting narrows them)")


def main() -> None:
    torch.set_num_threads(2)
    load0 = os.getloadavg()[0]
    model, frame, bev, proj = scene()
    cfg = CostMapConfig()
    frac = tile_valid_fraction(proj.valid, cfg)
    last = _fully_convolutional(model, cfg)
    box = seen_box(frac, cfg)
    # The torch default is the seen box in one pass (max_bands 1); the graph's bands, timed in torch beside it.
    banded = dataclasses.replace(cfg, max_bands=ExportConfig().graph_bands)

    def baseline():
        return _assemble(model, baseline_phi(model, bev, last, box, cfg), frac, proj, cfg, box)

    fast, ref, before = cost_map(model, bev, proj, cfg, frac), cost_map_per_tile(model, bev, proj, cfg), baseline()
    r, c = fast.cost.shape
    print(f"SIMD: {simd()}")
    print(f"BEV {bev.shape[0]} x {bev.shape[1]} px, stride {cfg.stride_px}: {r} x {c} = {r * c} tiles "
          f"({int(fast.valid.sum())} seen, in a box of {box[0].stop - box[0].start} x {box[1].stop - box[1].start})")
    print(f"row bands (max_bands {banded.max_bands}, pass_px {cfg.pass_px}): "
          f"{band_text(seen_bands(frac, banded), box, cfg)}")
    with tempfile.TemporaryDirectory() as tmp:  # the artifact is what runs: the model saved, then exported
        model.save(Path(tmp) / "model")
        export(Path(tmp) / "model", Path(tmp) / "export")
        onnx = OnnxCosts(Path(tmp) / "export", threads=2)
        export(Path(tmp) / "model", Path(tmp) / "export1", ExportConfig(graph_bands=1))  # the graph's one box
        onnx_box = OnnxCosts(Path(tmp) / "export1", threads=2)
        every = np.ones_like(frac)  # every tile seen: the graph's box is then the whole BEV (as before issue 31)
        # Interleaved, call for call: on a shared machine the load drifts, and the ratios should not see it.
        timed = [lambda: cost_map(model, bev, proj, cfg, frac), baseline, lambda: onnx(bev, proj, cfg, frac),
                 lambda: onnx(bev, proj, cfg, every)]
        timed += [lambda: cost_map(model, bev, proj, banded, frac), lambda: onnx_box(bev, proj, cfg, frac)]
        t_new, t_old, t_onnx, t_onnx_all, t_bands, t_onnx_box = interleaved_ms(timed, 20)
        f_new, f_old, f_onnx = (FASTEST[id(fn)] for fn in timed[:3])
        f_bands, f_onnx_box = (FASTEST[id(fn)] for fn in timed[4:])
        d_onnx = float(np.abs(onnx(bev, proj, cfg, frac).cost - fast.cost).max())
        same = bool(np.array_equal(cost_map(model, bev, proj, banded, frac).cost, fast.cost))
        # The same two on one thread, in CPU time: a busy machine preempts a thread rather than slowing it, so the
        # load changes this far less than wall time (here ~22 ms at load 4, ~30 at load 13: caches are shared).
        cv_threads = cv2.getNumThreads()
        torch.set_num_threads(1)
        cv2.setNumThreads(1)
        onnx1 = OnnxCosts(Path(tmp) / "export", threads=1)
        onnx1_box = OnnxCosts(Path(tmp) / "export1", threads=1)
        c_new, c_onnx, c_bands, c_onnx_box = interleaved_ms([
            lambda: cost_map(model, bev, proj, cfg, frac), lambda: onnx1(bev, proj, cfg, frac),
            lambda: cost_map(model, bev, proj, banded, frac), lambda: onnx1_box(bev, proj, cfg, frac)], 15,
            clock=time.thread_time)
        torch.set_num_threads(2)
        cv2.setNumThreads(cv_threads)
    # The cost map alone, no onnxruntime call between: its thread pool and torch's OpenMP one may fight when
    # interleaved, on 2 cores.
    timed = [lambda: cost_map(model, bev, proj, cfg, frac), lambda: cost_map(model, bev, proj, banded, frac)]
    a_new, a_bands = interleaved_ms(timed, 20)
    fa_new, fa_bands = (FASTEST[id(fn)] for fn in timed)
    t_ref = median_ms(lambda: cost_map_per_tile(model, bev, proj, cfg), 5)
    print(f"torch, the seen box: {t_new:.1f} ms median (target <= 15 ms) vs the baseline (before issue 31) "
          f"{t_old:.1f} ms: {t_old / t_new:.2f}x; max |cost difference| {np.abs(fast.cost - before.cost).max():.2e}")
    print(f"  fastest calls: torch {f_new:.1f} ms, the baseline {f_old:.1f} ms, onnxruntime {f_onnx:.1f} ms")
    print(f"per-tile reference:  {t_ref:.1f} ms median: {t_ref / t_new:.1f}x the seen box; max |cost difference| "
          f"{np.abs(fast.cost - ref.cost).max():.2e} (target <= 1e-4)")
    print(f"onnxruntime (bev_cost.onnx, the seen box, 2 threads): {t_onnx:.1f} ms median vs torch {t_new:.1f} ms: "
          f"{t_new / t_onnx:.2f}x (target >= 1.0); max |cost difference| {d_onnx:.2e} (target <= 1e-4)")
    print(f"one thread, CPU time: onnxruntime {c_onnx:.1f} ms vs torch {c_new:.1f} ms: {c_new / c_onnx:.2f}x")
    print(f"onnxruntime with every tile seen (the whole BEV, as the graph computed before): {t_onnx_all:.1f} ms")
    print(f"row bands vs one box, interleaved with onnxruntime: torch {t_bands:.1f} vs {t_new:.1f} ms median "
          f"({t_new / t_bands:.2f}x; fastest {f_bands:.1f} vs {f_new:.1f}), same costs bit for bit: {same}; "
          f"onnxruntime {t_onnx:.1f} vs {t_onnx_box:.1f} ms ({t_onnx_box / t_onnx:.2f}x; fastest {f_onnx:.1f} vs "
          f"{f_onnx_box:.1f})")
    print(f"  torch alone (no onnxruntime call between): {a_bands:.1f} vs {a_new:.1f} ms median ({a_new / a_bands:.2f}x; "
          f"fastest {fa_bands:.1f} vs {fa_new:.1f})")
    print(f"  one thread, CPU time: torch {c_bands:.1f} vs {c_new:.1f} ms ({c_new / c_bands:.2f}x), onnxruntime "
          f"{c_onnx:.1f} vs {c_onnx_box:.1f} ms ({c_onnx_box / c_onnx:.2f}x)")
    # What the closed loop saves, bit for bit: only the box around the seen tiles, from a BEV warped only as far
    # down as they and the seen pixels reach, against the pass over every tile of the whole BEV.
    whole = (slice(0, frac.shape[0]), slice(0, frac.shape[1]))
    rows = rows_used(proj, cfg, frac)
    t_box, t_whole = interleaved_ms([lambda: cost_map(model, bev, proj, cfg, frac), lambda: _assemble(
        model, _phi_fully_convolutional(model, bev, last, whole, cfg), frac, proj, cfg)], 15)
    t_rows, t_all = interleaved_ms([lambda: proj.project(frame, rows=rows), lambda: proj.project(frame)], 15)
    print(f"seen box: {t_box:.1f} ms vs every tile {t_whole:.1f} ms: {t_whole / t_box:.2f}x; warp of {rows} rows "
          f"{t_rows:.1f} ms vs {bev.shape[0]} rows {t_all:.1f} ms: {t_all / t_rows:.2f}x")
    print(f"load average (1 min) {load0:.2f} before, {os.getloadavg()[0]:.2f} after, on {os.cpu_count()} CPUs")


if __name__ == "__main__":
    main()
