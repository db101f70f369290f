"""`workbench evaluate` as a plain function: every (environment, method, trial) driven closed loop, scored
against the human reference, with what the results came from."""

from __future__ import annotations

import platform
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import WorkbenchError
from ..export.runtime import OnnxCosts, onnx_costs
from ..export.sessions import require_onnx
from ..models.preferences import Preferences
from ..plan.costmap import CostBackend
from .closed_loop import LoopConfig, StepRecorder, run_trial
from .metrics import trial_metrics
from .names import ABLATIONS, COST_BACKENDS, CROSS_WORLD
from .reference import ReferenceConfig
from .suite import Suite, SuiteConfig
from .tables import ENVS, METHODS, Results
from .worlds import OPERATOR_TRUTH, EvalWorld, build


@dataclass(frozen=True)
class EvaluateConfig:
    trials: int = 5  # trials per method and environment (the paper's five)
    seed: int = 0  # trial k of every method uses seed (seed, k): the same start jitter and sensor noise
    world_seed: int = 0  # the worlds' layout detail and textures
    # Also score PATERN⁺ adapted on deployments in the world of this seed (a held-out world: its own row).
    adapt_world_seed: int | None = None
    ablations: bool = False  # also score PATERN⁺ with each deviation from the paper undone (its own rows)
    route_fraction: float = 1.0  # start at most this fraction from the end of each route (1: the full route)
    # The scored trials' cost maps: "torch" (the model) or "onnx" (its `workbench export` artifact in onnxruntime,
    # written to WORK/exports/). PATERN⁻'s deployments that PATERN⁺ adapts on always drive in torch.
    cost_backend: str = "torch"
    loop: LoopConfig = field(default_factory=LoopConfig)
    suite: SuiteConfig = field(default_factory=SuiteConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)

    def validate(self) -> None:
        if self.trials < 1:
            raise WorkbenchError(f"trials must be at least 1, not {self.trials}")
        if not 0.1 <= self.route_fraction <= 1:
            raise WorkbenchError(f"route_fraction must be in [0.1, 1], not {self.route_fraction:g}")
        if self.cost_backend not in COST_BACKENDS:
            raise WorkbenchError(f"cost backend must be one of {', '.join(COST_BACKENDS)}, not {self.cost_backend!r}")
        if self.world_seed < 0 or (self.adapt_world_seed is not None and self.adapt_world_seed < 0):
            raise WorkbenchError("world_seed and adapt_world_seed must be non-negative")
        if self.adapt_world_seed == self.world_seed:
            raise WorkbenchError(f"adapt_world_seed {self.adapt_world_seed} is the world evaluated; give another")
        self.loop.validate()


def quick(cfg: EvaluateConfig) -> EvaluateConfig:
    """The reduced run for CI: one trial and shorter routes (that still meet every terrain of their world),
    shorter labeled walks. Training and adaptation are as in the full run: every method keeps its budget."""
    return replace(cfg, trials=1, route_fraction=0.6, suite=replace(cfg.suite, walk_s=10.0, heldout_s=6.0))


def cells(envs: list[str], methods: list[str], ablations: bool = False, cross_world: bool = False
          ) -> list[tuple[str, str]]:
    """(env, row) to run; PATERN⁺ rows are not run in environment 1, which has nothing novel (as in the paper)."""
    extra = ([*ABLATIONS] if ablations else []) + ([CROSS_WORLD] if cross_world else [])
    rows = methods + (extra if "patern+" in methods else [])
    return [(e, m) for e in envs for m in rows if not (m.startswith("patern+") and e == "1")]


def evaluate(envs: list[str], methods: list[str], model_path: str, known: list[str], work: Path,
             cfg: EvaluateConfig = EvaluateConfig(), truth: Preferences = OPERATOR_TRUTH,
             log: Callable[[str], None] | None = None, progress: Callable[[int, int], None] | None = None,
             recorder: StepRecorder | None = None) -> tuple[Results, dict]:
    """(results, provenance). `progress(done, total)` after each trial; `recorder` sees every step."""
    cfg.validate()
    log = log or (lambda msg: None)
    unknown = [m for m in methods if m not in METHODS] + [e for e in envs if e not in ENVS]
    if unknown:
        raise WorkbenchError(f"unknown method or environment: {', '.join(unknown)}")
    cross = cfg.adapt_world_seed is not None
    todo = cells(envs, methods, cfg.ablations, cross)
    if cfg.cost_backend == "onnx":
        require_onnx()  # before any work
    t0 = time.perf_counter()
    suite = Suite(work, model_path, known, truth, cfg.suite, cfg.loop, log)  # checks the inputs before any work
    worlds = {e: build(e, cfg.world_seed, truth, cfg.route_fraction, cfg.reference) for e in envs}
    others = {e: build(e, cfg.adapt_world_seed, truth, cfg.route_fraction, cfg.reference)
              for e in envs if cfg.adapt_world_seed is not None and e != "1"}
    if recorder is not None:
        for w in worlds.values():
            recorder.world(w.key, w.sim.world, w.reference)
    results, n_done, total = Results(), 0, len(todo) * cfg.trials
    exports: dict[str, CostBackend] = {}
    for env, row in todo:
        world: EvalWorld = worlds[env]
        method, adapt_world = ("patern+", others[env]) if row == CROSS_WORLD else (row, world)
        model = suite.model(method, world, adapt_world)
        if model is not None and suite.provenance[suite.name(method, adapt_world)]["degenerate"]:
            results.mark_degenerate(row, env)
        sim = world.sim
        name = suite.name(method, adapt_world)
        if model is not None and cfg.cost_backend == "onnx" and name not in exports:
            exports[name] = onnx_costs(suite.folders[name], work / "exports" / name)  # the exported files drive
        costs = exports.get(name) if model is not None else None
        for k in range(cfg.trials):
            trial = run_trial(world.course, model, seed=hash_seed(cfg.seed, k), cfg=cfg.loop, recorder=recorder,
                              label=(_entity(row), env, k), costs=costs)
            # Scored from the trial's own jittered start, against the reference from there.
            results.add(row, env, trial_metrics(trial.path, world.reference_from(trial.start), sim.world,
                                                world.rank, trial.reached_goal, trial.duration_s, goal=world.goal))
            n_done += 1
            if progress is not None:
                progress(n_done, total)
    provenance = {
        "workbench_version": __version__, "python": platform.python_version(),
        "model": {"path": str(model_path), "sha256": suite.inputs["model"]},
        "known": [{"path": str(k), "sha256": h} for k, h in zip(known, suite.inputs["known"])],
        "truth": truth.to_json(), "config": asdict(cfg), "envs": envs, "methods": methods,
        "worlds": {e: _world_json(w) for e, w in worlds.items()},
        "adapt_worlds": {e: _world_json(w) for e, w in others.items()},
        "models": suite.provenance,
        "exports": {n: {"folder": str(b.folder), "bev_cost_sha256": b.meta["graphs"]["bev_cost"]["sha256"]}
                    for n, b in exports.items() if isinstance(b, OnnxCosts)},
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    return results, provenance


def _entity(row: str) -> str:
    """A row key as one entity-path part for the viewer: PATERN⁺'s ablations are rows, not sub-entities."""
    return row.replace("/", "_").replace("=", "-")


def _world_json(w: EvalWorld) -> dict:
    return {"world_seed": w.world_seed, "lighting": w.lighting, "start": list(w.start), "goal": list(w.goal),
            "route_fraction": w.route_fraction}


def hash_seed(seed: int, trial: int) -> int:
    """Trial k's seed: independent streams per (seed, k), the same for every method."""
    return int(np.random.SeedSequence([seed, trial]).generate_state(1)[0])
