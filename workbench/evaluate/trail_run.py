"""`workbench evaluate --trail` as a plain function: PATERN⁺ (adapted on ~5 minutes of unlabeled dirt, bush and
mulch walks), PATERN⁻ and Geometric-Only each walk the same long trail closed loop; interventions, alignment, time."""

from __future__ import annotations

import json
import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np

from .. import __version__, heap
from ..adapt.pipeline import AdaptConfig, adapt
from ..errors import WorkbenchError
from ..executors import Local, TaskFailed
from ..export.runtime import OnnxCosts, onnx_costs
from ..export.sessions import require_onnx
from ..files import write_text
from ..hashing import sha256
from ..models.model import PaternModel, load
from ..records import to_json
from ..sim.simulate import SimConfig, simulate
from ..sim.trail import Trail, TrailConfig
from .closed_loop import LoopConfig
from .names import COST_BACKENDS, METHOD_NAMES
from .suite import Suite, SuiteConfig
from .trail import TRAIL_TRUTH_FILE, DriveConfig, TrailDrive, drive, trail_truth
from .worlds import OPERATOR_TRUTH

TRAIL_METHODS = ("patern+", "patern-", "geometric")  # in table order


@dataclass(frozen=True)
class TrailEvalConfig:
    """The long trail's evaluation settings (`evaluate --trail`)."""

    trail: TrailConfig = field(default_factory=TrailConfig)
    drive: DriveConfig = field(default_factory=DriveConfig)
    seed: int = 0  # the drives' sensor noise, the recordings and adaptation derive from it (the trail has its own)
    adapt_terrains: tuple[str, ...] = ("dirt", "bush", "mulch")  # what PATERN⁺ gets recordings of (the paper)
    adapt_s: float = 100.0  # unlabeled walk per terrain, s: about five minutes in all (the paper)
    cost_backend: str = "torch"  # the learned methods' cost maps: torch (the model) or onnx (its export)

    def validate(self) -> None:
        self.trail.validate()
        if self.cost_backend not in COST_BACKENDS:
            raise WorkbenchError(f"cost backend must be one of {', '.join(COST_BACKENDS)}, not {self.cost_backend!r}")
        if not 5.0 <= self.adapt_s <= 3600.0:
            raise WorkbenchError(f"adapt_s must be 5-3600 s, not {self.adapt_s:g}")
        if self.seed < 0:
            raise WorkbenchError(f"seed must be non-negative, not {self.seed}")


QUICK_KM = 0.3  # --quick: the trail's first 300 m (at most 0.5 km) ...
QUICK_ADAPT_S = 20.0  # ... and 20 s of recordings per terrain for PATERN⁺ (one minute in all)


def quick(cfg: TrailEvalConfig, length_km: float | None = None) -> TrailEvalConfig:
    """The CI run: a shorter trail (the same trail's start) and shorter adaptation recordings."""
    km = QUICK_KM if length_km is None else length_km
    if km > 0.5:
        raise WorkbenchError(f"--quick runs at most 0.5 km of trail, not {km:g} km; drop --quick for longer")
    return replace(cfg, trail=replace(cfg.trail, length_m=km * 1000.0), adapt_s=QUICK_ADAPT_S)


def _simulate_walk(job: tuple[SimConfig, str]) -> None:
    simulate(job[0], Path(job[1]))


def _plus(suite: Suite, work: Path, cfg: TrailEvalConfig, jobs: int,
          log: Callable[[str], None]) -> tuple[PaternModel, dict]:
    """PATERN⁺ for the trail: PATERN⁻ adapted on unlabeled walks over each adaptation terrain, cached in `work`
    (the walks simulated `jobs` at a time)."""
    walks = []
    for i, terrain in enumerate(cfg.adapt_terrains):
        rec = work / "trail" / f"{terrain}-unlabeled-{cfg.seed}-{cfg.adapt_s:g}s.mcap"
        seed = cfg.seed + 9000 + i
        walks.append((rec, {"trail_walk": terrain, "s": cfg.adapt_s, "seed": seed},
                      SimConfig(terrain, duration=cfg.adapt_s, seed=seed)))
    todo = [(sim, str(rec)) for rec, extra, sim in walks if not suite.is_current(rec, extra)]
    if todo:
        log(f"simulating {len(todo)} unlabeled walk(s) for adaptation, {cfg.adapt_s:g} s each")
        (work / "trail").mkdir(parents=True, exist_ok=True)
    for _, result in Local(jobs).map(_simulate_walk, todo):
        if isinstance(result, TaskFailed):
            raise WorkbenchError(result.message)
    made = {rec for _, rec in todo}
    for rec, extra, _ in walks:
        if str(rec) in made and rec.is_file():
            suite.mark(rec, extra)
    recs = [rec for rec, _, _ in walks]
    acfg = AdaptConfig(seed=cfg.seed)
    name = f"trail-patern+-{cfg.seed}-{cfg.adapt_s:g}s"
    report_path = work / "models" / f"{name}.report.json"

    def build() -> PaternModel:
        log(f"adapting PATERN⁻ on {len(recs)} unlabeled walks ({', '.join(cfg.adapt_terrains)}, "
            f"{cfg.adapt_s:g} s each)")
        plus, report = adapt(suite.model_path, suite.known, [str(r) for r in recs], acfg)
        for c in report.clusters:
            log(f"  {c.name}: {c.n_samples} samples, decision {c.decision} ({c.decided_by})")
        write_text(report_path, json.dumps(to_json(report), indent=1, allow_nan=False) + "\n")
        if plus is None:
            log("nothing could be extrapolated: PATERN⁺ is PATERN⁻ on the trail")
            return load(suite.model_path)
        return plus

    model = suite.cached(name, {"sources": [sha256(r) for r in recs], "adapt": asdict(acfg)}, build)
    report = json.loads(report_path.read_text())
    prov = {"name": name, "recordings": [str(r) for r in recs], "recording_s": cfg.adapt_s,
            "retrained": bool(report.get("retrained")),
            "clusters": [{k: c.get(k) for k in ("name", "n_samples", "decision", "decided_by", "assigned_terrain")}
                         for c in report.get("clusters", [])]}
    suite.folders[name] = work / "models" / name
    return model, prov


FRAME_SCALE = 0.5  # kept camera frames (for --rrd) at half size


@dataclass(frozen=True)
class TrailFrame:
    """What a drive keeps of one step for a viewer (made in the drive's worker: small and picklable)."""

    k: int  # control step
    t: float  # simulated s
    pose: tuple[float, float, float]
    camera_jpeg: bytes | None  # the frame at FRAME_SCALE as JPEG; None for the geometric planner
    cost: np.ndarray | None  # (R, C) float32 the cost map's tiles
    valid: np.ndarray | None  # (R, C) bool


class FrameKeeper:
    """A drive's `on_step` that keeps every `every`-th step as a TrailFrame."""

    def __init__(self, every: int, quality: int = 75):
        self.every, self.quality, self.frames = every, quality, list[TrailFrame]()

    def __call__(self, step: dict) -> None:
        if step["k"] % self.every:
            return
        frame, cmap, data = step["frame"], step["cmap"], None
        if frame is not None:
            small = cv2.resize(frame, None, fx=FRAME_SCALE, fy=FRAME_SCALE, interpolation=cv2.INTER_AREA)
            ok, buf = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
            data = buf.tobytes() if ok else None
        x, y, yaw = (float(v) for v in step["pose"])
        self.frames.append(TrailFrame(int(step["k"]), float(step["t"]), (x, y, yaw), data,
                                      None if cmap is None else cmap.cost.copy(),
                                      None if cmap is None else cmap.valid.copy()))


@dataclass
class _Shared:
    trail_cfg: TrailConfig
    drive_cfg: DriveConfig
    models: dict[str, PaternModel]
    exports: dict[str, Path]
    seed: int
    frames_every: int  # keep every n-th step for a viewer (0: none)


def _drive_one(shared: _Shared, method: str) -> dict:
    """One method's walk of the trail (its own tiles: a worker process makes what it sees)."""
    trail = Trail(shared.trail_cfg)
    model = shared.models.get(method)
    costs = OnnxCosts(shared.exports[method], threads=1) if method in shared.exports else None
    keeper = FrameKeeper(shared.frames_every) if shared.frames_every > 0 else None
    d = drive(trail, model, seed=shared.seed, cfg=shared.drive_cfg, costs=costs, on_step=keeper)
    out = row(method, d, shared.trail_cfg.length_m)
    if keeper is not None:
        out["_path"], out["_frames"] = d.path, keeper.frames
    return out


def row(method: str, d: TrailDrive, length_m: float) -> dict:
    """What the table and the JSON say about one method's walk."""
    km = d.distance_m / 1000.0
    return {"method": method, "name": METHOD_NAMES[method], "interventions": len(d.interventions),
            "interventions_per_km": round(len(d.interventions) / km, 3) if km > 0 else None,
            "aligned_pct": round(d.aligned_pct, 2), "distance_m": round(d.distance_m, 1),
            "km_driven": round(km, 3), "trail_m": length_m, "progress_m": round(d.progress_m, 1),
            "completed": d.completed, "sim_s": round(d.sim_s, 1), "wall_s": round(d.wall_s, 1), "steps": d.steps,
            "tiles_made": d.tiles_made, "peak_tile_mb": round(d.peak_tile_bytes / 2**20, 1),
            "intervention_list": [asdict(i) for i in d.interventions]}


def evaluate_trail(methods: list[str], model_path: str, known: list[str], work: Path,
                   cfg: TrailEvalConfig = TrailEvalConfig(), jobs: int = 1,
                   log: Callable[[str], None] | None = None, frames_every: int = 0) -> dict:
    """Every method on the same trail; the JSON-ready result with its provenance. `frames_every` > 0 keeps each
    method's driven path and every n-th step's frame and cost map, under the rows' keys `_path` and `_frames`
    (for a viewer; not JSON)."""
    cfg.validate()
    log = log or (lambda msg: None)
    bad = [m for m in methods if m not in TRAIL_METHODS]
    if bad or not methods:
        raise WorkbenchError(f"unknown trail method(s) {', '.join(bad) or '(none)'}; of {', '.join(TRAIL_METHODS)}")
    if cfg.cost_backend == "onnx":
        require_onnx()
    t0 = time.perf_counter()
    # The Suite checks the model and known data (and caches in `work`); its truth is the worlds', only for that check.
    suite = Suite(work, model_path, known, OPERATOR_TRUTH, SuiteConfig(seed=cfg.seed), LoopConfig(), log)
    models: dict[str, PaternModel] = {}
    prov_models: dict[str, dict] = {}
    if "patern-" in methods:
        models["patern-"] = suite.base
    if "patern+" in methods:
        models["patern+"], prov_models["patern+"] = _plus(suite, work, cfg, jobs, log)
        # What the adaptation freed (≈ 0.2 GB its training and data left in glibc's heap) goes back to the system:
        # this process only waits through the walks.
        heap.trim()
    exports: dict[str, Path] = {}
    if cfg.cost_backend == "onnx":
        for m in models:
            folder = Path(model_path) if m == "patern-" else suite.folders[prov_models[m]["name"]]
            exports[m] = onnx_costs(folder, work / "exports" / f"trail-{m}").folder
    todo = [m for m in TRAIL_METHODS if m in methods]
    log(f"walking {cfg.trail.length_m / 1000:g} km of trail (seed {cfg.trail.seed}): {', '.join(todo)}")
    shared = _Shared(cfg.trail, cfg.drive, models, exports, cfg.seed, frames_every)
    rows: dict[int, dict] = {}
    for i, result in Local(jobs).map(_drive_one, todo, shared):
        if isinstance(result, TaskFailed):
            raise WorkbenchError(result.message)
        rows[i] = result
        log(f"{result['name']}: {result['interventions']} intervention(s), {result['aligned_pct']:.1f}% aligned, "
            f"{result['km_driven']:.2f} km in {result['wall_s']:.0f} s")
    trail = Trail(cfg.trail)
    return {
        "trail": {"length_m": cfg.trail.length_m, "seed": cfg.trail.seed, "config": asdict(cfg.trail),
                  "crossings": len(trail.crossings), "trees": len(trail.trees), "waypoints": len(trail.route)},
        "methods": [rows[i] for i in sorted(rows)],
        "provenance": {
            "workbench_version": __version__, "python": platform.python_version(),
            "model": {"path": str(model_path), "sha256": suite.inputs["model"]},
            "known": [{"path": str(k), "sha256": h} for k, h in zip(known, suite.inputs["known"])],
            "truth": trail_truth().to_json(), "truth_file": str(TRAIL_TRUTH_FILE.name),
            "config": asdict(cfg), "seed": cfg.seed, "jobs": jobs, "models": prov_models,
            "exports": {m: str(p) for m, p in exports.items()},
            "wall_s": round(time.perf_counter() - t0, 1),
        },
    }


def format_trail(result: dict, quick: bool = False) -> str:
    """The trail's table: method, interventions, per km, aligned %, km driven, wall s."""
    km = result["trail"]["length_m"] / 1000
    head = ["Approach", "Interventions", "Per km", "Aligned", "km driven", "Completed", "Wall s"]
    rows = [head] + [[r["name"], str(r["interventions"]),
                      "-" if r["interventions_per_km"] is None else f"{r['interventions_per_km']:.2f}",
                      f"{r['aligned_pct']:.1f}%", f"{r['km_driven']:.2f}", "yes" if r["completed"] else "no",
                      f"{r['wall_s']:.0f}"] for r in result["methods"]]
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]

    def line(r: list[str]) -> str:
        return " | ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()
    title = f"The trail (the paper's Q3): {km:g} km, trail seed {result['trail']['seed']}{' [quick]' if quick else ''}"
    return "\n".join([title, line(head), "-+-".join("-" * w for w in widths), *map(line, rows[1:])]) + "\n"
