"""PATERN⁻'s own closed-loop deployments in an evaluation world, written as recordings (the topics, rates and
format of `simulate`, proprioception from the terrain actually walked): what PATERN⁺ adapts on, as in the paper."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..models.model import PaternModel
from ..ros.topics import DEFAULT_PROFILE
from ..sim import robot
from ..sim.simulate import SimConfig, Simulation, plan, simulate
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


def record(world: EvalWorld, trial: Trial, seed: int, loop: LoopConfig, out: Path, standstill_s: float = 0.0) -> Path:
    """Write the walk `trial` drove in `world` as a recording at the world's lighting (atomically), after
    `standstill_s` of the robot standing at its start (a real log starts before the robot moves)."""
    sim = world.sim
    traj = robot.from_commands(trial.start, trial.commands, loop.control_dt, sim.config.robot)
    traj = robot.stand_first(traj, standstill_s, sim.config.robot)
    config = replace(sim.config, duration=float(traj.t[-1]), seed=seed)
    return simulate(config, out, sim=Simulation(config, sim.scenario, sim.world, traj, float(traj.t[-1])))


def off_route_walk(terrain: str, lighting: str, seed: int, out: Path, *, seconds: float | None = None,
                   metres: float | None = None, standstill_s: float = 0.0, profile: str = DEFAULT_PROFILE) -> dict:
    """An unlabelled walk on `terrain` (in its own scenario: never an evaluation world's scored route), of
    `seconds` or `metres` of walking after `standstill_s` of standing, recorded to `out` (atomically); with what
    it walked on each terrain; `profile`'s robot walks it."""
    if (seconds is None) == (metres is None):
        raise ValueError("give the walk's length as exactly one of seconds or metres")
    cfg = SimConfig.for_profile(terrain, profile, seed=seed, lighting=lighting)
    slowest = cfg.robot.speed_min
    # Long enough at the slowest walking speed, with the speed profile's 1 s start from rest.
    need = seconds if seconds is not None else 1.5 + (metres or 0.0) / slowest
    planned = plan(replace(cfg, duration=float(need) + 2.0))
    traj = robot.stand_first(robot.until(planned.trajectory, seconds=seconds, metres=metres), standstill_s,
                             planned.config.robot)
    config = replace(planned.config, duration=float(traj.t[-1]))
    simulate(config, out, sim=Simulation(config, planned.scenario, planned.world, traj, float(traj.t[-1])))
    return {"recording": str(out), "terrain": terrain, "lighting": lighting, "seed": seed,
            "duration_s": round(float(traj.t[-1]), 3), "standstill_s": standstill_s,
            "walked_m": walked(planned.world, np.stack([traj.x, traj.y], 1))}


def deploy(world: EvalWorld, model: PaternModel, seed: int, loop: LoopConfig, out: Path,
           standstill_s: float = 0.0) -> Deployment:
    """One closed-loop run of `model` from the world's start (jittered by `seed`), recorded to `out` with
    `standstill_s` of standing before it (the walk itself, and what the trial scored, are unchanged)."""
    sim = world.sim
    trial = run_trial(world.course, model, seed=seed, cfg=loop)
    record(world, trial, seed, loop, out, standstill_s)
    return Deployment(out, seed, trial.reached_goal, trial.duration_s, walked(sim.world, trial.path))
