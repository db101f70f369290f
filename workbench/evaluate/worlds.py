"""The evaluation environments of the paper's tables (1, 2-D, 2-N, 3-D, 3-N) as simulated worlds, the operator's
true ranking over every terrain in them, and the human reference path through each."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import WorkbenchError
from ..models.preferences import Preferences
from ..ros.topics import DEFAULT_PROFILE, PROFILES
from ..sim.camera import lighting
from ..sim.simulate import SimConfig, Simulation, plan
from ..sim.world import World
from .closed_loop import Course
from .metrics import densify
from .reference import ReferenceConfig, ReferenceField

ENV_SCENARIOS = {"1": ("env1", "day"), "2-D": ("env2", "day"), "2-N": ("env2", "night"), "3-D": ("env3", "day"),
                 "3-N": ("env3", "night")}
# The operator's ranking over every simulated terrain (the ground truth the reference, the metrics and the
# fully supervised baseline use): pebble pavement is as good as concrete, bushes as bad as marble rocks.
OPERATOR_TRUTH = Preferences((("concrete", "pebble_pavement"), ("grass",), ("marble_rocks", "bush"), ("mud",)))


def robot_profile(robot: str) -> str:
    """The simulator profile that records the robot `robot` (a preset's name): the default for Spot."""
    if PROFILES[DEFAULT_PROFILE].robot == robot:
        return DEFAULT_PROFILE
    found = [name for name, p in PROFILES.items() if p.robot == robot]
    if not found:
        have = sorted({p.robot for p in PROFILES.values()})
        raise WorkbenchError(f"the simulated worlds have no {robot} robot to drive the model; they have "
                             f"{', '.join(have)}")
    return found[0]


def env_key(env: str, lighting: str | None = None) -> str:
    """'2', 'env2' or '2-N' (with `lighting` day|night) -> a table column key."""
    e = env.removeprefix("env").upper()
    if e in ENV_SCENARIOS:
        if lighting and ENV_SCENARIOS[e][1] != lighting:
            raise WorkbenchError(f"environment {env} is already {ENV_SCENARIOS[e][1]}; it takes no other lighting")
        return e
    key = e if e == "1" else f"{e}-{(lighting or 'day')[0].upper()}"
    if key not in ENV_SCENARIOS:
        raise WorkbenchError(f"unknown environment {env!r}{f' at {lighting}' if lighting else ''}; "
                         f"choose one of {', '.join(ENV_SCENARIOS)} (or 1, 2, 3 with --lighting day|night)")
    return key


@dataclass
class EvalWorld:
    key: str  # table column: 1, 2-D, ...
    lighting: str
    sim: Simulation  # world, rig and robot the trials run in (the scenario's recorded walk is not used)
    start: tuple[float, float, float]  # x, y, yaw: on the route, facing along it (trials jitter it)
    goal: tuple[float, float]
    reference: np.ndarray  # (N, 2) the human reference path from `start` (each trial gets its own, below)
    rank: dict[str, int]  # the operator's true rank of each terrain
    field: ReferenceField  # the reference from any start: a trial is scored from its own jittered start
    world_seed: int = 0  # layout detail and textures
    route_fraction: float = 1.0  # the share of the route the trials start before its end

    def reference_from(self, start) -> np.ndarray:
        return self.field.path_from(start[:2])

    @property
    def course(self) -> Course:
        """What a trial in this world drives: from the start to the goal, seeing as the simulated rig does."""
        return Course(self.sim.world, self.start, self.goal, self.sim.config.rig, lighting(self.lighting),
                      self.sim.config.robot.body_height)


def build(key: str, world_seed: int = 0, truth: Preferences = OPERATOR_TRUTH, route_fraction: float = 1.0,
          reference: ReferenceConfig = ReferenceConfig(), profile: str = DEFAULT_PROFILE) -> EvalWorld:
    """The world of one environment. `route_fraction` < 1 starts the robot that fraction from the end of the
    scenario's route (the quick run's shorter routes), moved back along the route in 5 % steps until what the
    trial meets (the rest of the route and the straight line to the goal) holds every terrain of the world;
    the goal stays the scenario's, so that the straight way to it still leaves the path. `profile` is the robot
    that drives and records there (its camera, body and sensors: workbench.ros.topics.PROFILES)."""
    scenario, lighting = ENV_SCENARIOS[key]
    sim = plan(SimConfig.for_profile(scenario, profile, seed=world_seed, lighting=lighting))
    sc = sim.scenario
    route = np.asarray(sc.route, float)
    assert sc.goal is not None, f"scenario {scenario} has no goal"
    goal = (float(sc.goal[0]), float(sc.goal[1]))
    fraction = route_fraction
    while fraction < 1 and terrains_met(sim.world, route, 1.0 - fraction, goal) != set(sim.world.terrains):
        fraction = min(1.0, round(fraction + 0.05, 10))
    # Set down on the path, facing along it, as an operator would start a run.
    start = (_along(route, 1.0 - fraction) if fraction < 1
             else (float(sc.start[0]), float(sc.start[1]), _heading(route, 0.0)))
    field = ReferenceField(sim.world, goal, truth.rank, reference)
    return EvalWorld(key, lighting, sim, start, goal, field.path_from(start[:2]), truth.rank, field, world_seed,
                     fraction)


def terrains_met(world: World, route: np.ndarray, from_fraction: float, goal: tuple[float, float]) -> set[str]:
    """The terrains under the rest of `route` from `from_fraction` of its length and under the straight line
    from there to `goal`: the preferred way and the short cut a trial chooses between."""
    x, y, _ = _along(route, from_fraction)
    seg = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))])
    rest = np.vstack([[x, y], route[seg > from_fraction * seg[-1]]])
    pts = np.vstack([densify(rest), densify([[x, y], goal])])
    return {world.terrains[i] for i in np.unique(world.label_at(pts[:, 0], pts[:, 1]))}


def _along(route: np.ndarray, fraction: float) -> tuple[float, float, float]:
    """(x, y, heading) of the point `fraction` of the way along a polyline."""
    seg = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))])
    s = fraction * seg[-1]
    return float(np.interp(s, seg, route[:, 0])), float(np.interp(s, seg, route[:, 1])), _heading(route, fraction)


def _heading(route: np.ndarray, fraction: float) -> float:
    seg = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))])
    i = min(int(np.searchsorted(seg, fraction * seg[-1], side="right")) - 1, len(route) - 2)
    d = route[i + 1] - route[i]
    return float(np.arctan2(d[1], d[0]))
