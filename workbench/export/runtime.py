"""An exported artifact in onnxruntime: its sessions, and `OnnxCosts`, the cost backend that plans from bev_cost.onnx
(`workbench evaluate --cost-backend onnx`)."""

from __future__ import annotations

import json
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import WorkbenchError
from ..hashing import sha256
from ..plan.bev import BevConfig, BevProjector
from ..plan.costmap import CostMap, CostMapConfig, cost_map_of_grid
from .artifact import BEV_FILE, FORMAT, META_FILE, VERSION, export
from .sessions import session


def read_artifact(folder: str | Path) -> dict[str, Any]:
    """export.json of an artifact folder, checked: its format, and both graphs present with the recorded hashes."""
    folder = Path(folder)
    try:
        meta = json.loads((folder / META_FILE).read_text())
    except FileNotFoundError:
        raise WorkbenchError(f"not a workbench export (no {META_FILE})", folder) from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise WorkbenchError(f"corrupt {META_FILE}: {e}", folder) from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT or meta.get("version") != VERSION:
        raise WorkbenchError(f"{META_FILE} is not a {FORMAT} description of version {VERSION}", folder)
    for name in ("patch_cost", "bev_cost"):
        g = meta["graphs"][name]
        f = folder / g["file"]
        if not f.is_file() or sha256(f) != g["sha256"]:
            raise WorkbenchError(f"{g['file']} is missing or not the graph {META_FILE} describes", folder)
    return meta


# Fields an earlier export's tables do not record, read as their defaults: the graph's row bands (an export
# without them computed the one box) and the band search's pass cost (which no graph uses).
_NEWER = {"max_bands", "pass_px"}


def _config(cls: type, table: dict[str, Any], folder: Path) -> Any:
    """The config a table of export.json records; only a field newer than the export may be missing."""
    missing = [f.name for f in fields(cls) if f.name not in table and f.name not in _NEWER]
    if missing:
        raise WorkbenchError(f"{META_FILE} lacks {', '.join(missing)}", folder)
    return cls(**{f.name: table[f.name] for f in fields(cls) if f.name in table})


class OnnxCosts:
    """`CostBackend` from an artifact folder: each BEV's tile cost grid from bev_cost.onnx in onnxruntime; the BEV
    and tile geometry the caller uses must be the artifact's."""

    def __init__(self, folder: str | Path, threads: int = 0):
        self.folder = Path(folder)
        self.meta = read_artifact(self.folder)
        self.bev_cfg: BevConfig = _config(BevConfig, self.meta["bev"], self.folder)
        self.cfg: CostMapConfig = _config(CostMapConfig, self.meta["tiles"], self.folder)
        self.session = session(self.folder / BEV_FILE, threads)

    def __call__(self, bev: np.ndarray, proj: BevProjector, cfg: CostMapConfig, frac: np.ndarray) -> CostMap:
        # The bands and their search change no cost (only which pixels are convolved): any caller's will do.
        if proj.cfg != self.bev_cfg or replace(cfg, max_bands=self.cfg.max_bands, pass_px=self.cfg.pass_px) != self.cfg:
            raise WorkbenchError(f"the export is for {self.bev_cfg} and {self.cfg}, not {proj.cfg} and {cfg}",
                                 self.folder)
        cost = self.session.run(["cost"], {"bev": np.ascontiguousarray(bev, np.uint8),
                                           "valid_fraction": np.asarray(frac, np.float32)})[0]
        return cost_map_of_grid(cost, frac, proj, cfg)


def patch_costs(folder: str | Path, patches: np.ndarray, threads: int = 0) -> np.ndarray:
    """exp(-u_vis) of uint8 RGB patches (N, 64, 64, 3) from the artifact's patch_cost.onnx."""
    sess = session(Path(folder) / read_artifact(folder)["graphs"]["patch_cost"]["file"], threads)
    return sess.run(["cost"], {"patches": np.ascontiguousarray(patches, np.uint8)})[0]


def onnx_costs(model_path: str | Path, out: str | Path) -> OnnxCosts:
    """Export the model folder to `out` (replacing an earlier export there) and drive from the files written."""
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    export(model_path, out, force=True)
    return OnnxCosts(out)

