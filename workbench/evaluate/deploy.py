"""PATERN⁻'s own closed-loop deployments in an evaluation world, written as recordings (the topics, rates and
format of `simulate`, proprioception from the terrain actually walked): what PATERN⁺ adapts on, as in the paper."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..models.model import PaternModel
from ..sim import robot
from ..sim.simulate import Simulation, simulate
from ..sim.world import World
from .closed_loop import LoopConfig, Trial, run_trial
from .metrics import densify
from .worlds import EvalWorld


@dataclass
class Deployment:
    recording: Path
    seed: int  # the closed-loop trial's seed (start jitter, sensor noise) and the recording's
    reached_goal: bool
    duration_s: float
    walked_m: dict[str, float]  # distance walked on each terrain, m

    def to_json(self) -> dict:
        return {"recording": str(self.recording), "seed": self.seed, "reached_goal": self.reached_goal,
                "duration_s": self.duration_s, "walked_m": self.walked_m}


def walked(world: World, path: np.ndarray) -> dict[str, float]:
    """Metres of `path` (N, 2) on each terrain of `world`, judged at each ≤ 5 cm segment's midpoint."""
    p = densify(path)
    if len(p) < 2:
        return {}
    mid = (p[1:] + p[:-1]) / 2
    length = np.hypot(*np.diff(p, axis=0).T)
    labels = world.label_at(mid[:, 0], mid[:, 1])
    return {world.terrains[i]: round(float(length[labels == i].sum()), 3) for i in np.unique(labels)}


def record(world: EvalWorld, trial: Trial, seed: int, loop: LoopConfig, out: Path) -> Path:
    """Write the walk `trial` drove in `world` as a recording at the world's lighting (atomically)."""
    sim = world.sim
    traj = robot.from_commands(trial.start, trial.commands, loop.control_dt, sim.config.robot)
    config = replace(sim.config, duration=float(traj.t[-1]), seed=seed)
    return simulate(config, out, sim=Simulation(config, sim.scenario, sim.world, traj, float(traj.t[-1])))


def deploy(world: EvalWorld, model: PaternModel, seed: int, loop: LoopConfig, out: Path) -> Deployment:
    """One closed-loop run of `model` from the world's start (jittered by `seed`), recorded to `out`."""
    sim = world.sim
    trial = run_trial(world.course, model, seed=seed, cfg=loop)
    record(world, trial, seed, loop, out)
    return Deployment(out, seed, trial.reached_goal, trial.duration_s, walked(sim.world, trial.path))
