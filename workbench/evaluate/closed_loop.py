"""One closed-loop trial in a simulated world: render the camera frame at the current pose, build the cost map,
fuse it into the world cost grid, plan, execute a short step, repeat until the goal or a timeout."""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass, field, replace
from typing import Protocol

import cv2
import numpy as np

from ..geometry import planar_pose
from ..models.model import PaternModel
from ..plan.bev import BevConfig, BevProjector
from ..plan.costmap import CostBackend, CostMap, CostMapConfig, TorchCosts, cols_used, rows_used, tile_valid_fraction
from ..plan.costtogo import CostToGo
from ..plan.dwa import Plan, PlannerConfig, per_metre, plan, reach_m, rollout
from ..plan.grid import CostGrid
from ..sim.camera import CameraRig, Lighting, Renderer
from ..sim.world import World


@dataclass(frozen=True)
class LoopConfig:
    control_dt: float = 0.4  # s between planning steps; each step sees a new camera frame
    goal_tolerance_m: float = 0.6  # the goal is reached within this distance
    timeout_factor: float = 3.0  # give up after this many times the straight-line time at full speed...
    timeout_extra_s: float = 20.0  # ...plus this, s
    start_jitter_m: float = 0.15  # trials start this far (s.d.) from the scenario's start, m
    start_jitter_yaw: float = 0.1  # and this far in heading (s.d.), rad
    grid_res_m: float = 0.2  # world cost grid and cost-to-go cell, m (about the tile stride, 0.21 m)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    bev: BevConfig = field(default_factory=BevConfig)
    costmap: CostMapConfig = field(default_factory=CostMapConfig)

    def validate(self) -> None:
        if not (self.control_dt > 0 and self.goal_tolerance_m > 0 and self.grid_res_m > 0):
            raise ValueError("control_dt, goal_tolerance_m and grid_res_m must be positive")
        self.planner.validate()
        self.bev.validate()
        self.costmap.validate()


@dataclass
class Trial:
    path: np.ndarray  # (T + 1, 2) executed positions, world m, one per control step (start included)
    reached_goal: bool
    duration_s: float  # simulated time until the goal or the timeout
    start: tuple[float, float, float]  # the jittered start pose (x, y, yaw) the trial drove from
    commands: np.ndarray  # (T, 2) the (v, ω) executed at each control step: the deployment, replayable


@dataclass(frozen=True)
class Course:
    """Where a trial drives: the world, from where to where, and what the robot's camera sees there."""

    world: World
    start: tuple[float, float, float]  # x, y, yaw before the trial's jitter
    goal: tuple[float, float]
    rig: CameraRig
    light: Lighting
    body_height: float  # m: where the camera rides


@dataclass
class Step:
    """One control step of a trial, as a viewer is told it."""

    method: str  # the table row's entity name
    env: str
    trial: int
    index: int  # the control step
    t: float  # simulated seconds since the trial began
    frame_bgr: np.ndarray | None  # the camera frame (None for the geometric planner, which sees nothing)
    bev_rgb: np.ndarray | None  # the BEV, masked to what the camera saw
    cmap: CostMap | None
    plan: Plan
    pose: tuple[float, float, float]
    path: np.ndarray  # (N, 2) driven so far


class StepRecorder(Protocol):
    """What the evaluation tells a viewer: each world once, then each step (workbench.viz.trials.TrialRecorder)."""

    def world(self, env: str, world: World, reference: np.ndarray) -> None: ...

    def step(self, s: Step) -> None: ...


class Laps:
    """Where a closed-loop step's time goes (bench/closed_loop.py): `mark(part)` charges the wall time (`times`)
    and the process's CPU time (`cpu`: all its threads; what other processes on a shared machine take is not in
    it) since the previous mark (or `start`) to `part`, one entry per step and part."""

    def __init__(self) -> None:
        self.times: defaultdict[str, list[float]] = defaultdict(list)
        self.cpu: defaultdict[str, list[float]] = defaultdict(list)
        self.start()

    def start(self) -> None:
        self._t, self._c = time.perf_counter(), time.process_time()

    def mark(self, part: str) -> None:
        t, c = time.perf_counter(), time.process_time()
        self.times[part].append(t - self._t)
        self.cpu[part].append(c - self._c)
        self._t, self._c = t, c


def blocked_cells(grid: CostGrid, obstacles: np.ndarray, radius: float) -> np.ndarray:
    """Grid cells whose centre is within an obstacle's radius plus the robot's: the cost-to-go's walls."""
    gx, gy = np.meshgrid(grid.origin[0] + grid.res * np.arange(grid.cost.shape[1]),
                         grid.origin[1] + grid.res * np.arange(grid.cost.shape[0]))
    blocked = np.zeros(grid.cost.shape, bool)
    for ox, oy, r in obstacles:
        blocked |= np.hypot(gx - ox, gy - oy) <= r + radius
    return blocked


def perceive(renderer: Renderer, proj: BevProjector, costs: CostBackend, cmap_cfg: CostMapConfig, frac: np.ndarray,
             k: int, pose: tuple[float, float, float], v: float, laps: Laps | None = None,
             shown: bool = False) -> tuple[np.ndarray, np.ndarray, CostMap]:
    """Frame k at `pose` (BGR, decoded), its bird's-eye view (RGB; black below the rows that the cost map and the
    seen pixels use, and right of the cost map's columns unless it is `shown`: a viewer shows every seen pixel)
    and cost map; `laps` is told each part's time."""
    laps = laps or Laps()
    image = renderer.render(k, *pose, v)
    laps.mark("render")
    # Through JPEG as the recordings are: the model was trained on decoded frames.
    jpeg = renderer.encode(image)
    frame = np.asarray(cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR))
    laps.mark("jpeg")
    bev = proj.project(cv2.cvtColor(frame, cv2.COLOR_BGR2RGB), rows=rows_used(proj, cmap_cfg, frac),
                       cols=None if shown else cols_used(proj, cmap_cfg, frac))
    laps.mark("bev_warp")
    cmap = costs(bev, proj, cmap_cfg, frac)
    laps.mark("cost_map")
    return frame, bev, cmap


def turn_toward(goal: tuple[float, float] | np.ndarray, pose: tuple[float, float, float], w_max: float) -> float:
    """Boxed in: the turn rate on the spot toward the goal."""
    x, y, yaw = pose
    return float(np.sign(np.angle(np.exp(1j * (np.arctan2(goal[1] - y, goal[0] - x) - yaw)))) or 1.0) * w_max


def run_trial(course: Course, model: PaternModel | None, *, seed: int, cfg: LoopConfig | None = None,
              recorder: StepRecorder | None = None, label: tuple[str, str, int] = ("", "", 0),
              costs: CostBackend | None = None, laps: Laps | None = None) -> Trial:
    """Drive from the course's start (jittered by `seed`) to its goal; `model` None is the geometric planner
    (J_P = 0). `recorder` is told every step, under `label` (method, environment, trial). `costs` computes each
    frame's cost map (default: `model` in torch; an exported artifact's in onnxruntime). `laps` is told where each
    step's time went."""
    cfg = cfg or LoopConfig()
    laps = laps or Laps()
    world, start, goal, rig = course.world, course.start, course.goal, course.rig
    rng = np.random.default_rng(seed)
    x = start[0] + rng.normal(0, cfg.start_jitter_m)
    y = start[1] + rng.normal(0, cfg.start_jitter_m)
    yaw = start[2] + rng.normal(0, cfg.start_jitter_yaw)
    straight = float(np.hypot(goal[0] - x, goal[1] - y))
    t_max = cfg.timeout_factor * straight / cfg.planner.v_max + cfg.timeout_extra_s
    n_max = int(np.ceil(t_max / cfg.control_dt))
    xmin, ymin, xmax, ymax = world.extent()
    margin = cfg.planner.robot_radius

    def inside(xy: np.ndarray) -> np.ndarray:
        return ((xy[..., 0] > xmin + margin) & (xy[..., 0] < xmax - margin)
                & (xy[..., 1] > ymin + margin) & (xy[..., 1] < ymax - margin))

    obstacles = np.asarray(world.obstacles, float).reshape(-1, 3)
    grid = CostGrid.empty((xmin, ymin, xmax, ymax), cfg.grid_res_m, cfg.costmap.unknown_cost)
    ctg = CostToGo(grid.cost.shape, grid.origin, grid.res)
    blocked = blocked_cells(grid, obstacles, cfg.planner.robot_radius)
    renderer = proj = frac = None
    if model is None:  # nothing is learned or seen: the geometric cost-to-go never changes
        ctg.solve(np.full(grid.cost.shape, per_metre(0.0, cfg.planner)), blocked, goal)
    else:
        h = course.body_height
        renderer = Renderer(world, rig, course.light, h, np.arange(n_max + 1) * cfg.control_dt, rng)
        proj = BevProjector(rig.camera(), planar_pose(0, 0, 0, h) @ rig.t_body_optical(h), cfg.bev)
        frac = tile_valid_fraction(proj.valid, cfg.costmap)
        costs = costs or TorchCosts(model)
        unknown = cfg.costmap.unknown_cost
    one_step = replace(cfg.planner, horizon_s=cfg.control_dt, n_points=2)  # executing a command is an arc too
    v = w = 0.0
    start_pose = (x, y, yaw)
    path, commands = [(x, y)], []
    reached = False
    k = 0
    for k in range(n_max):
        laps.start()
        frame = bev = cmap = None
        if model is not None:
            assert renderer is not None and proj is not None and frac is not None and costs is not None  # made above
            frame, bev, cmap = perceive(renderer, proj, costs, cfg.costmap, frac, k, (x, y, yaw), v, laps,
                                        shown=recorder is not None)
            grid.update(cmap, x, y, yaw)
            laps.mark("fusion")
            ctg.solve(np.asarray(per_metre(grid.cost, cfg.planner)), blocked, goal,
                      near=(x, y, reach_m(cfg.planner)))
            laps.mark("cost_to_go")
        cost_at = None if model is None else (lambda xy: grid.lookup(xy, unknown))
        p = plan((x, y, yaw), (v, w), cfg.control_dt, ctg.lookup, cost_at, cfg.planner, obstacles, inside)
        laps.mark("dwa")
        if recorder is not None:
            shown = None if bev is None or proj is None else proj.masked(bev)
            recorder.step(Step(label[0], label[1], label[2], k, k * cfg.control_dt, frame, shown, cmap, p,
                               (x, y, yaw), np.asarray(path)))
        v, w = p.command
        if p.best < 0:  # boxed in: turn on the spot toward the goal
            v, w = 0.0, turn_toward(goal, (x, y, yaw), cfg.planner.w_max)
        step = rollout((x, y, yaw), np.array([[v, w]]), one_step)[0, -1]
        x, y, yaw = (float(s) for s in step)
        path.append((x, y))
        commands.append((v, w))
        reached = bool(np.hypot(goal[0] - x, goal[1] - y) <= cfg.goal_tolerance_m)
        laps.mark("bookkeeping")
        if reached:
            break
    return Trial(np.asarray(path), reached, (k + 1) * cfg.control_dt, start_pose, np.asarray(commands, float))
