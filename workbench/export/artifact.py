"""`workbench export`: a model folder -> the deployment artifact (patch_cost.onnx, bev_cost.onnx, export.json), written
atomically and checked against the torch model with onnxruntime before it is installed."""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .. import __version__
from ..errors import WorkbenchError
from ..files import atomic_output, check_out
from ..hashing import sha256
from ..models.model import PaternModel, load
from ..plan.bev import BevConfig
from ..plan.costmap import CostMapConfig, tile_grid
from .graphs import BevCost, PatchCost
from .sessions import require_onnx, session

FORMAT, VERSION = "workbench-export", 1
META_FILE, PATCH_FILE, BEV_FILE = "export.json", "patch_cost.onnx", "bev_cost.onnx"
# How a caller computes the bev graph's second input: fixed by the camera's calibration, so computed once.
VALID_FRACTION_RULE = ("valid_fraction[r, c] = the fraction of BEV pixels rows {s}r..{s}r+{t1}, columns "
                       "{s}c..{s}c+{t1} (stride_px, tile_px) that the camera sees: inside the image, in front of "
                       "the camera and within max_range_m (BevProjector.valid; plan.costmap.tile_valid_fraction). "
                       "It depends on the camera geometry only, never on the image: compute it once per calibration.")
EXAMPLE = """\
import numpy as np, onnxruntime as ort
patch = ort.InferenceSession("patch_cost.onnx")  # any N
cost = patch.run(["cost"], {"patches": patches})[0]  # patches: uint8 (N, 64, 64, 3) RGB -> float32 (N,)
bev = ort.InferenceSession("bev_cost.onnx")  # the BEV size of export.json's "bev"
grid = bev.run(["cost"], {"bev": bev_rgb, "valid_fraction": frac})[0]
# bev_rgb: uint8 (H, W, 3) RGB BEV; frac: float32 (R, C) (tiles.valid_fraction_rule)
# grid: float32 (R, C) exp(-u_vis), unknown_cost where frac < min_valid; tile (r, c) covers BEV rows
# r*stride_px .. r*stride_px+tile_px-1 and columns likewise; row 0 is the far edge, column 0 the robot's left"""


@dataclass(frozen=True)
class ExportConfig:
    """The export's opset, parity tolerance and the BEV geometry its graph takes."""

    opset: int = 17  # ONNX opset: the graphs' ops (Conv, AveragePool, Gemm, Softplus, Where...) all exist in it
    tolerance: float = 1e-4  # the export is refused if onnxruntime's cost differs more than this from torch's
    check_patches: int = 16  # random patches the export is checked on: not the traced 2, so dynamic N is exercised
    bev: BevConfig = field(default_factory=BevConfig)  # the BEV the graph takes: its size is fixed in the graph
    costmap: CostMapConfig = field(default_factory=CostMapConfig)  # tiles, stride, min_valid, unknown cost
    # bev_cost.onnx's row bands of equal tile-row counts (its `max_bands`; torch's cost map keeps its own): measured
    # idle over five runs, onnxruntime ran 3 bands 1.07-1.19x as fast as the one box (bench/costmap.py)
    graph_bands: int = 3

    def graph_costmap(self) -> CostMapConfig:
        """The cost map's config as the exported graph computes it (its row bands)."""
        return replace(self.costmap, max_bands=self.graph_bands)


def _write_onnx(path: Path, module: torch.nn.Module, args: tuple[torch.Tensor, ...], inputs: list[str],
                outputs: list[str], dynamic: dict[str, dict[int, str]] | None, opset: int) -> None:
    """The TorchScript-based exporter (dynamo=False): deterministic bytes, dynamic N through dynamic_axes, ~0.2 s a
    graph and only the `onnx` package; the dynamo exporter also works here but takes ~10-20 s a graph on 2 cores and
    needs onnxscript and onnx-ir besides (both give the same bytes run to run)."""
    with warnings.catch_warnings():  # the legacy exporter's deprecation notice: the choice is deliberate (above)
        warnings.simplefilter("ignore")
        torch.onnx.export(module.eval(), args, path, input_names=inputs, output_names=outputs, dynamic_axes=dynamic,
                          opset_version=opset, dynamo=False, do_constant_folding=True)


def _io(name: str, shape: list[Any], dtype: str) -> dict[str, Any]:
    return {"name": name, "shape": shape, "dtype": dtype}


def describe(model: PaternModel, model_sha256: str, cfg: ExportConfig, grid: tuple[int, int],
             files: dict[str, str]) -> dict[str, Any]:
    """export.json: what a deployment needs to feed both graphs and read their output."""
    b, c = cfg.bev, cfg.graph_costmap()
    meta = model.meta
    prefs = meta.preferences
    ad = meta.adaptation
    return {
        "format": FORMAT, "version": VERSION,
        "source_model": {"sha256": model_sha256, "stage": meta.stage, "method": meta.method or "patern"},
        "exporter": {"path": "torch.onnx.export, TorchScript-based (dynamo=False)", "opset": cfg.opset,
                     "torch": torch.__version__, "workbench": __version__},
        "bev": {**asdict(b), "channels": "RGB", "dtype": "uint8",
                "layout": "row 0 is the far edge, column 0 the robot's left; the robot at the bottom centre"},
        "tiles": {"tile_px": c.tile_px, "stride_px": c.stride_px, "rows": grid[0], "cols": grid[1],
                  "min_valid": c.min_valid, "unknown_cost": c.unknown_cost, "max_bands": c.max_bands,
                  "valid_fraction_rule": VALID_FRACTION_RULE.format(s=c.stride_px, t1=c.tile_px - 1)},
        "cost": "exp(-u_vis(f_vis(patch))) in (0, 1]: 1 (u_vis = 0) is the least preferred, lower is better",
        "preferences": prefs,
        "terrains": [t for g in prefs for t in g],
        "adaptation": None if ad is None else [
            {"cluster": k.name, "decision": k.decision, "assigned_terrain": k.assigned_terrain,
             "assigned_rank": k.assigned_rank} for k in ad.clusters],
        "graphs": {
            "patch_cost": {"file": PATCH_FILE, "sha256": files[PATCH_FILE],
                           "inputs": [_io("patches", ["N", 64, 64, 3], "uint8")],
                           "outputs": [_io("cost", ["N"], "float32")]},
            "bev_cost": {"file": BEV_FILE, "sha256": files[BEV_FILE],
                         "inputs": [_io("bev", [b.height_px, b.width_px, 3], "uint8"),
                                    _io("valid_fraction", list(grid), "float32")],
                         "outputs": [_io("cost", list(grid), "float32")]},
        },
        "example": EXAMPLE.splitlines(),
    }


def _check(model: PaternModel, patch_onnx: Path, bev_onnx: Path, cfg: ExportConfig, grid: tuple[int, int]) -> None:
    """Run both graphs in onnxruntime on seeded random input and compare with the torch model."""
    rng = np.random.default_rng(0)
    patches = rng.integers(0, 256, (cfg.check_patches, 64, 64, 3), dtype=np.uint8)
    got = session(patch_onnx).run(["cost"], {"patches": patches})[0]
    want = model.cost(patches)
    b = cfg.bev
    bev = rng.integers(0, 256, (b.height_px, b.width_px, 3), dtype=np.uint8)
    # Every tile seen, and a few of a box inside the grid: the graph computes only the box the fraction gives.
    part = np.zeros(grid, np.float32)
    inside = part[grid[0] // 3: grid[0] // 2 + 1, grid[1] // 4: grid[1] // 2 + 1]
    inside[:] = rng.random(inside.shape)
    worst = float(np.abs(got - want).max())
    bev_session, bev_cost = session(bev_onnx), BevCost(model, cfg.graph_costmap(), grid)
    for frac in (np.ones(grid, np.float32), part):
        grid_got = bev_session.run(["cost"], {"bev": bev, "valid_fraction": frac})[0]
        with torch.no_grad():
            grid_want = bev_cost(torch.from_numpy(bev), torch.from_numpy(frac)).numpy()
        worst = max(worst, float(np.abs(grid_got - grid_want).max()))
    if not worst <= cfg.tolerance:
        raise WorkbenchError(f"the exported graphs differ from the model by {worst:.2e} in cost (more than "
                             f"{cfg.tolerance:g}); nothing was written")


def export(model_path: str | Path, out: str | Path, cfg: ExportConfig = ExportConfig(), force: bool = False) -> dict:
    """Export a model's cost as ONNX graphs, as `workbench export` does.

    Args:
        model_path: the model folder.
        out: the artifact folder to write (`patch_cost.onnx`, `bev_cost.onnx`, `export.json`).
        cfg: the graphs' opset and BEV geometry, and the parity check against torch.
        force: replace an existing artifact at `out`.

    Returns:
        export.json's content.

    Raises:
        WorkbenchError: for a model that cannot be read or an output that cannot be written.
    """
    model_path, out = Path(model_path), Path(out)
    if not model_path.exists():
        raise WorkbenchError("no such model", model_path)
    check_out(out, force, replaceable=lambda p: (p / META_FILE).is_file(), what="export")
    require_onnx()
    cfg.bev.validate()
    cfg.graph_costmap().validate()
    model = load(model_path)
    rows, cols = tile_grid((cfg.bev.height_px, cfg.bev.width_px), cfg.costmap)
    grid = (len(rows), len(cols))
    bev_args = (torch.zeros(cfg.bev.height_px, cfg.bev.width_px, 3, dtype=torch.uint8), torch.ones(grid))
    with atomic_output(out, folder=True) as tmp:  # a failed export or check leaves nothing behind
        _write_onnx(tmp / PATCH_FILE, PatchCost(model), (torch.zeros(2, 64, 64, 3, dtype=torch.uint8),),
                    ["patches"], ["cost"], {"patches": {0: "N"}, "cost": {0: "N"}}, cfg.opset)
        _write_onnx(tmp / BEV_FILE, BevCost(model, cfg.graph_costmap(), grid), bev_args, ["bev", "valid_fraction"],
                    ["cost"], None, cfg.opset)
        _check(model, tmp / PATCH_FILE, tmp / BEV_FILE, cfg, grid)
        meta = describe(model, sha256(model_path), cfg, grid, {f: sha256(tmp / f) for f in (PATCH_FILE, BEV_FILE)})
        (tmp / META_FILE).write_text(json.dumps(meta, indent=1, allow_nan=False) + "\n")
    return meta
