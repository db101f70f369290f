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
from ..executors import Executor, Inline, TaskFailed
from ..export.runtime import OnnxCosts, onnx_costs
from ..export.sessions import require_onnx
from ..models.model import PaternModel
from ..models.preferences import Preferences
from ..plan.costmap import CostBackend
from .closed_loop import LoopConfig, StepRecorder, run_trial
from .metrics import TrialMetrics, trial_metrics
from .names import ABLATIONS, COST_BACKENDS, CROSS_WORLD, MAX_ROUNDS, SUPPLEMENT, round_row
from .reference import ReferenceConfig
from .suite import Suite, SuiteConfig
from .tables import ENVS, METHODS, Results
from .worlds import OPERATOR_TRUTH, EvalWorld, build


@dataclass(frozen=True)
class EvaluateConfig:
    """The closed-loop evaluation's settings: trials, seeds, worlds, extra PATERN⁺ rows, the cost backend."""

    trials: int = 5  # trials per method and environment (the paper's five)
    seed: int = 0  # trial k of every method uses seed (seed, k): the same start jitter and sensor noise
    world_seed: int = 0  # the worlds' layout detail and textures
    # Also score PATERN⁺ adapted on deployments in the world of this seed (a held-out world: its own row).
    adapt_world_seed: int | None = None
    ablations: bool = False  # also score PATERN⁺ with each deviation from the paper undone (its own rows)
    # Adaptation rounds: round k's PATERN⁺ adapts on PATERN⁻'s deployments and those of rounds 1 … k-1 (a row each).
    rounds: int = 1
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
        if not 1 <= self.rounds <= MAX_ROUNDS:
            raise WorkbenchError(f"rounds must be 1-{MAX_ROUNDS}, not {self.rounds}")
        if self.adapt_world_seed == self.world_seed:
            raise WorkbenchError(f"adapt_world_seed {self.adapt_world_seed} is the world evaluated; give another")
        self.loop.validate()


def quick(cfg: EvaluateConfig) -> EvaluateConfig:
    """The reduced run for CI: one trial and shorter routes (that still meet every terrain of their world),
    shorter labeled walks. Training and adaptation are as in the full run: every method keeps its budget."""
    return replace(cfg, trials=1, route_fraction=0.6, suite=replace(cfg.suite, walk_s=10.0, heldout_s=6.0))


def cells(envs: list[str], methods: list[str], ablations: bool = False, cross_world: bool = False,
          supplement: bool = False, rounds: int = 1) -> list[tuple[str, str]]:
    """(env, row) to run; PATERN⁺ rows are not run in environment 1, which has nothing novel (as in the paper)."""
    extra = [round_row(k) for k in range(2, rounds + 1)] + ([*ABLATIONS] if ablations else []) + \
        ([CROSS_WORLD] if cross_world else []) + ([SUPPLEMENT] if supplement else [])
    rows = methods + (extra if "patern+" in methods else [])
    return [(e, m) for e in envs for m in rows if not (m.startswith("patern+") and e == "1")]


def evaluate(envs: list[str], methods: list[str], model_path: str, known: list[str], work: Path,
             cfg: EvaluateConfig = EvaluateConfig(), truth: Preferences = OPERATOR_TRUTH,
             log: Callable[[str], None] | None = None, progress: Callable[[int, int], None] | None = None,
             recorder: StepRecorder | None = None, executor: Executor | None = None) -> tuple[Results, dict]:
    """(results, provenance). `progress(done, total)` after each trial; `recorder` sees every step (in this
    process: with `Inline` only). `executor` runs the trials (default: one after another, here)."""
    cfg.validate()
    log = log or (lambda msg: None)
    executor = executor or Inline()
    unknown = [m for m in methods if m not in METHODS] + [e for e in envs if e not in ENVS]
    if unknown:
        raise WorkbenchError(f"unknown method or environment: {', '.join(unknown)}")
    cross = cfg.adapt_world_seed is not None
    todo = cells(envs, methods, cfg.ablations, cross, cfg.suite.supplement_s > 0, cfg.rounds)
    if cfg.cost_backend == "onnx":
        require_onnx()  # before any work
    t0 = time.perf_counter()
    suite = Suite(work, model_path, known, truth, cfg.suite, cfg.loop, log)  # checks the inputs before any work
    warm = getattr(executor, "warm", None)  # Ray's: its workers start and import while the worlds and models build
    if warm is not None:
        warm(run_one, min(len(todo) * cfg.trials, executor.workers), wait=False)
    worlds = {e: build(e, cfg.world_seed, truth, cfg.route_fraction, cfg.reference, suite.profile) for e in envs}
    others = {e: build(e, cfg.adapt_world_seed, truth, cfg.route_fraction, cfg.reference, suite.profile)
              for e in envs if cfg.adapt_world_seed is not None and e != "1"}
    if recorder is not None:
        for w in worlds.values():
            recorder.world(w.key, w.sim.world, w.reference)
    # Every model is built here first, in table order as before; then each (environment, row, trial) is a task.
    exports: dict[str, CostBackend] = {}
    models: dict[str, PaternModel] = {}
    tasks, degenerate = [], []
    for env, row in todo:
        world: EvalWorld = worlds[env]
        method, adapt_world = ("patern+", others[env]) if row == CROSS_WORLD else (row, world)
        model = suite.model(method, world, adapt_world)
        name = suite.name(method, adapt_world)
        if model is not None:
            models[name] = model
            if suite.provenance[name]["degenerate"]:
                degenerate.append((row, env))
            if cfg.cost_backend == "onnx" and name not in exports:
                exports[name] = onnx_costs(suite.folders[name], work / "exports" / name)  # the exported files drive
        tasks += [TrialTask(row, env, k, hash_seed(cfg.seed, k), name if model is not None else None)
                  for k in range(cfg.trials)]
    shared = Shared(worlds, models, {n: b.folder for n, b in exports.items() if isinstance(b, OnnxCosts)}, cfg.loop,
                    exports, recorder)
    metrics: dict[int, TrialMetrics] = {}
    t_trials = time.perf_counter()
    for i, result in executor.map(run_one, tasks, shared):
        if isinstance(result, TaskFailed):
            raise WorkbenchError(result.message)
        metrics[i] = result
        if progress is not None:
            progress(len(metrics), len(tasks))
    trials_s = time.perf_counter() - t_trials
    results = Results()
    for row, env in degenerate:
        results.mark_degenerate(row, env)
    for i, task in enumerate(tasks):  # in the sequential run's order, whatever order they finished in
        results.add(task.row, task.env, metrics[i])
    provenance = {
        "workbench_version": __version__, "python": platform.python_version(),
        "model": {"path": str(model_path), "sha256": suite.inputs["model"]},
        "profile": suite.profile,  # the simulated robot that drove (the model's)
        "known": [{"path": str(k), "sha256": h} for k, h in zip(known, suite.inputs["known"])],
        "truth": truth.to_json(), "config": asdict(cfg), "envs": envs, "methods": methods,
        "worlds": {e: _world_json(w) for e, w in worlds.items()},
        "adapt_worlds": {e: _world_json(w) for e, w in others.items()},
        "models": suite.provenance,
        "exports": {n: {"folder": str(b.folder), "bev_cost_sha256": b.meta["graphs"]["bev_cost"]["sha256"]}
                    for n, b in exports.items() if isinstance(b, OnnxCosts)},
        "executor": executor.name,
        "wall_s": round(time.perf_counter() - t0, 1),
        # The part of wall_s from handing the trials to the executor to its last result (on Ray: the worlds and
        # models put in its object store, what is left of its workers' start, the trials).
        "trials_s": round(trials_s, 1),
    }
    return results, provenance


@dataclass(frozen=True)
class TrialTask:
    """One scored trial: what an executor's worker needs beside the shared worlds and models."""
    row: str  # the table row (a method, an ablation, the other world's PATERN⁺)
    env: str
    k: int  # the trial's number in its cell
    seed: int  # hash_seed(cfg.seed, k): the same for every row
    model: str | None  # the name of the model it drives with; None: the geometric planner


@dataclass
class Shared:
    """What every trial reads, sent to each worker once. The live cost backends and the recorder stay in this
    process; a worker opens the exported graphs (`exports`, on a filesystem it sees) itself."""
    worlds: dict[str, EvalWorld]
    models: dict[str, PaternModel]
    exports: dict[str, Path]  # model name -> its `workbench export` folder (--cost-backend onnx)
    loop: LoopConfig
    costs: dict[str, CostBackend] = field(default_factory=dict)
    recorder: StepRecorder | None = None

    def __getstate__(self) -> dict:
        return {**vars(self), "costs": {}, "recorder": None}


def run_one(shared: Shared, task: TrialTask) -> TrialMetrics:
    """Drive one trial and score it from its own jittered start, against the reference from there."""
    world = shared.worlds[task.env]
    model = shared.models[task.model] if task.model is not None else None
    costs = None
    if task.model is not None and task.model in shared.exports:
        if task.model not in shared.costs:  # in a worker, on its first trial of this model: one thread
            shared.costs[task.model] = OnnxCosts(shared.exports[task.model], threads=1)
        costs = shared.costs[task.model]
    trial = run_trial(world.course, model, seed=task.seed, cfg=shared.loop, recorder=shared.recorder,
                      label=(_entity(task.row), task.env, task.k), costs=costs)
    return trial_metrics(trial.path, world.reference_from(trial.start), world.sim.world, world.rank,
                         trial.reached_goal, trial.duration_s, goal=world.goal)


def _entity(row: str) -> str:
    """A row key as one entity-path part for the viewer: PATERN⁺'s ablations are rows, not sub-entities."""
    return row.replace("/", "_").replace("=", "-")


def _world_json(w: EvalWorld) -> dict:
    return {"world_seed": w.world_seed, "lighting": w.lighting, "start": list(w.start), "goal": list(w.goal),
            "route_fraction": w.route_fraction}


def hash_seed(seed: int, trial: int) -> int:
    """Trial k's seed: independent streams per (seed, k), the same for every method."""
    return int(np.random.SeedSequence([seed, trial]).generate_state(1)[0])
