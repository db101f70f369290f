"""`workbench evaluate` as a plain function: every (environment, method, trial) driven closed loop, scored
against the human reference, with what the results came from."""

from __future__ import annotations

import platform
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__
from ..models.preferences import Preferences
from ..sim.camera import lighting
from .closed_loop import LoopConfig, StepRecorder, run_trial
from .metrics import trial_metrics
from .reference import ReferenceConfig
from .suite import Suite, SuiteConfig
from .tables import ENVS, METHODS, Results
from .worlds import OPERATOR_TRUTH, EvalWorld, build


@dataclass(frozen=True)
class EvaluateConfig:
    trials: int = 5  # trials per method and environment (the paper's five)
    seed: int = 0  # trial k of every method uses seed (seed, k): the same start jitter and sensor noise
    world_seed: int = 0  # the worlds' layout detail and textures
    route_fraction: float = 1.0  # start this fraction from the end of each route (1: the paper's full route)
    loop: LoopConfig = field(default_factory=LoopConfig)
    suite: SuiteConfig = field(default_factory=SuiteConfig)
    reference: ReferenceConfig = field(default_factory=ReferenceConfig)

    def validate(self) -> None:
        if self.trials < 1:
            raise ValueError(f"--trials must be at least 1, not {self.trials}")
        if not 0.1 <= self.route_fraction <= 1:
            raise ValueError(f"route_fraction must be in [0.1, 1], not {self.route_fraction:g}")
        self.loop.validate()


def quick(cfg: EvaluateConfig) -> EvaluateConfig:
    """The reduced run for CI: one trial, the last 60 % of each route, shorter recordings and training."""
    return replace(cfg, trials=1, route_fraction=0.6,
                   suite=replace(cfg.suite, experience_s=15.0, walk_s=10.0, train_epochs=15))


def cells(envs: list[str], methods: list[str]) -> list[tuple[str, str]]:
    """(env, method) to run; PATERN⁺ is not run in environment 1, which has nothing novel (as in the paper)."""
    return [(e, m) for e in envs for m in methods if not (m == "patern+" and e == "1")]


def evaluate(envs: list[str], methods: list[str], model_path: str, known: list[str], work: Path,
             cfg: EvaluateConfig = EvaluateConfig(), truth: Preferences = OPERATOR_TRUTH,
             log: Callable[[str], None] | None = None, progress: Callable[[int, int], None] | None = None,
             recorder: StepRecorder | None = None) -> tuple[Results, dict]:
    """(results, provenance). `progress(done, total)` after each trial; `recorder` sees every step."""
    cfg.validate()
    log = log or (lambda msg: None)
    unknown = [m for m in methods if m not in METHODS] + [e for e in envs if e not in ENVS]
    if unknown:
        raise ValueError(f"unknown method or environment: {', '.join(unknown)}")
    todo = cells(envs, methods)
    t0 = time.perf_counter()
    suite = Suite(work, model_path, known, truth, cfg.suite, log)  # checks the inputs before any work
    worlds = {e: build(e, cfg.world_seed, truth, cfg.route_fraction, cfg.reference) for e in envs}
    if recorder is not None:
        for w in worlds.values():
            recorder.world(w.key, w.sim.world, w.reference)
    results, n_done, total = Results(), 0, len(todo) * cfg.trials
    for env, method in todo:
        world: EvalWorld = worlds[env]
        model = suite.model(method, world)
        sim = world.sim
        for k in range(cfg.trials):
            trial = run_trial(sim.world, world.start, world.goal, model, sim.config.rig, lighting(world.lighting),
                              sim.config.robot.body_height, seed=hash_seed(cfg.seed, k), cfg=cfg.loop,
                              recorder=recorder, label=(method, env, k))
            results.add(method, env, trial_metrics(trial.path, world.reference, sim.world, world.rank,
                                                   trial.reached_goal, trial.duration_s))
            n_done += 1
            if progress is not None:
                progress(n_done, total)
    provenance = {
        "workbench_version": __version__, "python": platform.python_version(),
        "model": {"path": str(model_path), "sha256": suite.inputs["model"]},
        "known": [{"path": str(k), "sha256": h} for k, h in zip(known, suite.inputs["known"])],
        "truth": truth.to_json(), "config": asdict(cfg), "envs": envs, "methods": methods,
        "goals": {e: list(worlds[e].goal) for e in envs},
        "wall_s": round(time.perf_counter() - t0, 1),
    }
    return results, provenance


def hash_seed(seed: int, trial: int) -> int:
    """Trial k's seed: independent streams per (seed, k), the same for every method."""
    return int(np.random.SeedSequence([seed, trial]).generate_state(1)[0])
