"""The long trail closed loop (the paper's Q3): the local planner drives the global route's waypoints through windows
of the tiled trail world; leaving the trail or stalling is an intervention, after which the robot is put back."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from functools import partial
from pathlib import Path

import cv2
import numpy as np

from .. import heap
from ..geometry import planar_pose
from ..models.model import PaternModel
from ..models.preferences import Preferences, read_preferences
from ..plan.bev import BevProjector
from ..plan.costmap import CostBackend, TorchCosts, tile_valid_fraction
from ..plan.costtogo import CostToGo
from ..plan.dwa import per_metre, plan, reach_m, rollout
from ..plan.grid import CostGrid
from ..sim.camera import CameraRig, Renderer, lighting
from ..sim.robot import RobotConfig
from ..sim.trail import TRAIL_TERRAINS, Trail
from ..sim.world import World
from .closed_loop import LoopConfig, blocked_cells, perceive, turn_toward
from .metrics import densify

# The operator's ranking on the trail, from the paper's Q3 text: "preferring dirt, gravel and concrete over bush,
# mulch, and rocks" (trail_truth.toml beside this module).
TRAIL_TRUTH_FILE = Path(__file__).with_name("trail_truth.toml")


def trail_truth() -> Preferences:
    return read_preferences(TRAIL_TRUTH_FILE)


@dataclass(frozen=True)
class DriveConfig:
    off_trail_m: float = 1.0  # an intervention: the robot more than this outside the trail's edge, m (the issue)
    stall_s: float = 20.0  # or no progress along the trail for this long, s (the issue)
    progress_m: float = 0.5  # what counts as progress along the trail, m
    reset_ahead_m: float = 2.0  # after an intervention the robot is set on the centre this far past where it left, m
    lookahead_m: float = 7.0  # the local goal: this far ahead along the global route, m (past the BEV's 5 m)
    plan_m: float = 24.0  # side of the local cost grid the planner searches, m; it follows the robot
    recentre_m: float = 4.0  # the grid is re-centred once the robot is this far from its centre, m
    window_margin_m: float = 8.0  # a new world window once the robot is this close to its edge (camera: 7 m)
    v_max: float = 1.3  # m/s: the paper's robot walked the 3-mile trail in about an hour
    time_factor: float = 3.0  # budget: this many times the trail at v_max...
    time_extra_s: float = 60.0  # ...plus this, s; the same for every method
    end_m: float = 1.0  # the trail is done within this of its end, m
    loop: LoopConfig = field(default_factory=LoopConfig)  # control step, BEV, cost maps, planner weights


@dataclass
class Intervention:
    t: float  # simulated s
    s: float  # where along the trail the robot was, m
    x: float
    y: float
    reason: str  # "off_trail" | "no_progress"
    reset_s: float  # where it was put back, m along the trail


@dataclass
class TrailDrive:
    interventions: list[Intervention]
    distance_m: float  # driven (resets are not driven)
    aligned_m: float  # of it, preference-aligned
    sim_s: float  # simulated time
    wall_s: float
    completed: bool  # reached the trail's end within the budget
    progress_m: float  # the furthest along the trail reached, m
    steps: int
    path: np.ndarray  # (N, 2) positions after each step; NaN rows where the robot was put back
    tiles_made: int
    peak_tile_bytes: int

    @property
    def aligned_pct(self) -> float:
        return 100.0 * self.aligned_m / self.distance_m if self.distance_m > 0 else 0.0


def _route_progress(route: np.ndarray, cum: np.ndarray, xy: np.ndarray, i_hint: int) -> tuple[float, int]:
    """(distance along the route of the point nearest `xy`, its segment), searched near segment `i_hint`."""
    lo, hi = max(0, i_hint - 2), min(len(route) - 1, i_hint + 4)
    a, b = route[lo:hi], route[lo + 1:hi + 1]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", xy - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-12), 0, 1)
    dist = np.hypot(*(a + t[:, None] * d - xy).T)
    k = int(np.argmin(dist))
    return float(cum[lo + k] + t[k] * (cum[lo + k + 1] - cum[lo + k])), lo + k


_NO_TEXTURE = np.zeros((1, 1, 3), np.uint8)


def _retarget(renderer: Renderer, world: World) -> None:
    """Point a renderer at another window of the trail: its per-pixel light maps depend on the rig alone, so only
    the texture pyramid changes (making a Renderer anew costs its noise bank every window)."""
    renderer.world = world
    bgr = cv2.cvtColor(world.texture, cv2.COLOR_RGB2BGR)
    renderer.tex = [bgr, cv2.pyrDown(bgr)]


def _regrid(old: CostGrid | None, x: float, y: float, cfg: DriveConfig, unknown: float) -> CostGrid:
    """A planning grid centred near (x, y), its origin on the grid's lattice, with what `old` saw copied in."""
    res, half = cfg.loop.grid_res_m, cfg.plan_m / 2
    ox, oy = round((x - half) / res) * res, round((y - half) / res) * res
    grid = CostGrid.empty((ox, oy, ox + cfg.plan_m, oy + cfg.plan_m), res, unknown)
    if old is not None:
        dc, dr = int(round((ox - old.origin[0]) / res)), int(round((oy - old.origin[1]) / res))
        h, w = grid.cost.shape
        r0, r1 = max(0, dr), min(old.cost.shape[0], dr + h)
        c0, c1 = max(0, dc), min(old.cost.shape[1], dc + w)
        if r1 > r0 and c1 > c0:
            for name in ("cost", "seen", "rank"):
                getattr(grid, name)[r0 - dr:r1 - dr, c0 - dc:c1 - dc] = getattr(old, name)[r0:r1, c0:c1]
    return grid


def drive(trail: Trail, model: PaternModel | None, *, seed: int, cfg: DriveConfig = DriveConfig(),
          costs: CostBackend | None = None, rank: dict[str, int] | None = None,
          disturb: dict[int, tuple[float, float]] | None = None,
          on_step: Callable[[dict], None] | None = None) -> TrailDrive:
    """Walk the whole trail closed loop; `model` None is the geometric planner. `disturb` pushes the robot by
    (dx, dy) m after the given steps (a test's shove off the trail). `on_step` gets each step's state (a viewer)."""
    t0 = time.perf_counter()
    lc = cfg.loop
    pc = replace(lc.planner, v_max=cfg.v_max)
    one_step = replace(pc, horizon_s=lc.control_dt, n_points=2)
    rank = rank if rank is not None else trail_truth().rank
    worst = max(rank.values(), default=0) + 1
    label_rank = np.array([rank.get(t, worst) for t in TRAIL_TERRAINS])
    length, T = trail.cfg.length_m, trail.cfg.tile_m
    route = trail.route
    cum = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))])
    n_max = int(np.ceil((cfg.time_factor * length / cfg.v_max + cfg.time_extra_s) / lc.control_dt))
    rng = np.random.default_rng(seed)
    rig, robot = CameraRig(), RobotConfig()
    h = robot.body_height
    textured = model is not None
    proj = frac = None
    if model is not None:
        proj = BevProjector(rig.camera(), planar_pose(0, 0, 0, h) @ rig.t_body_optical(h), lc.bev)
        frac = tile_valid_fraction(proj.valid, lc.costmap)
        costs = costs or TorchCosts(model)
    unknown = lc.costmap.unknown_cost
    x, y, yaw = (float(v) for v in trail.at(0.0))
    v = w = 0.0
    s_best, t_best, ri = 0.0, 0.0, 0
    win: tuple[int, int] | None = None
    world: World | None = None
    renderer: Renderer | None = None
    grid: CostGrid | None = None
    ctg = blocked = obstacles = None
    path, interventions = [(x, y)], []
    distance = aligned = 0.0
    completed = False
    k = 0
    for k in range(n_max):
        t = k * lc.control_dt
        if world is None or win is None or min(x - win[0] * T, (win[0] + 2) * T - x, y - win[1] * T,
                                               (win[1] + 2) * T - y) < cfg.window_margin_m:
            win = (int(np.floor(x / T - 0.5)), int(np.floor(y / T - 0.5)))
            world = None  # the old window goes before the next is made: both at once would double what is held
            if renderer is not None:
                renderer.tex = []
            world = trail.window(*win, textured)
            if textured:
                if renderer is None:
                    renderer = Renderer(world, rig, lighting("day"), h, np.arange(4096) * lc.control_dt, rng)
                else:
                    _retarget(renderer, world)
                # The renderer keeps its own (BGR) copy of the texture; the walk needs only the labels.
                world = replace(world, texture=_NO_TEXTURE)
                renderer.world = world
            heap.trim()  # the old window's arrays, freed: glibc kept ~0.5 GB of them per walk (README: the trail)
        if grid is None or np.hypot(x - (grid.origin[0] + cfg.plan_m / 2), y - (grid.origin[1] + cfg.plan_m / 2)) \
                > cfg.recentre_m:
            grid = _regrid(grid, x, y, cfg, unknown)
            ctg = CostToGo(grid.cost.shape, grid.origin, grid.res)
            trees = trail.trees
            obstacles = trees[np.hypot(trees[:, 0] - x, trees[:, 1] - y) < cfg.plan_m]
            blocked = blocked_cells(grid, obstacles, pc.robot_radius)
        assert ctg is not None and blocked is not None and obstacles is not None
        r_now, ri = _route_progress(route, cum, np.array([x, y]), ri)
        r_goal = min(cum[-1], r_now + cfg.lookahead_m)
        goal = np.array([np.interp(r_goal, cum, route[:, 0]), np.interp(r_goal, cum, route[:, 1])])
        xmin, ymin = grid.origin
        goal = np.clip(goal, [xmin + 0.5, ymin + 0.5], [xmin + cfg.plan_m - 0.5, ymin + cfg.plan_m - 0.5])
        frame = cmap = None
        cost_at: Callable[[np.ndarray], np.ndarray] | None
        if textured:
            assert renderer is not None and proj is not None and frac is not None and costs is not None
            frame, _, cmap = perceive(renderer, proj, costs, lc.costmap, frac, k % 4096, (x, y, yaw), v)
            grid.update(cmap, x, y, yaw)
            ctg.solve(np.asarray(per_metre(grid.cost, pc)), blocked, (float(goal[0]), float(goal[1])),
                      near=(x, y, reach_m(pc)))
            cost_at = partial(grid.lookup, unknown=unknown)
        else:
            ctg.solve(np.full(grid.cost.shape, per_metre(0.0, pc)), blocked, (float(goal[0]), float(goal[1])),
                      near=(x, y, reach_m(pc)))
            cost_at = None
        lo = (grid.origin[0] + pc.robot_radius, grid.origin[1] + pc.robot_radius)
        hi = (grid.origin[0] + cfg.plan_m - pc.robot_radius, grid.origin[1] + cfg.plan_m - pc.robot_radius)
        p = plan((x, y, yaw), (v, w), lc.control_dt, ctg.lookup, cost_at, pc, obstacles, partial(_inside, lo, hi))
        v, w = p.command
        if p.best < 0:  # boxed in: turn on the spot toward the goal
            v, w = 0.0, turn_toward(goal, (x, y, yaw), pc.w_max)
        nx, ny, nyaw = (float(q) for q in rollout((x, y, yaw), np.array([[v, w]]), one_step)[0, -1])
        seg_len, seg_aligned = _judge(trail, world, label_rank, (x, y), (nx, ny), s_best)
        distance += seg_len
        aligned += seg_aligned
        x, y, yaw = nx, ny, nyaw
        if disturb and k in disturb:
            x, y = x + disturb[k][0], y + disturb[k][1]
        path.append((x, y))
        d, s_arr, half = trail.locate(np.array([[x, y]]), s_hint=s_best)
        s_now, off = float(s_arr[0]), float(abs(d[0]) - half[0])
        now = t + lc.control_dt
        if s_now > s_best + cfg.progress_m:
            s_best, t_best = s_now, now
        if on_step is not None:
            on_step({"k": k, "t": now, "pose": (x, y, yaw), "frame": frame, "cmap": cmap, "s": s_now})
        if s_now >= length - cfg.end_m:
            completed = True
            break
        reason = "off_trail" if off > cfg.off_trail_m else "no_progress" if now - t_best >= cfg.stall_s else ""
        if reason:
            s_reset = min(length - cfg.end_m, max(s_best, s_now) + cfg.reset_ahead_m)
            interventions.append(Intervention(round(now, 2), round(s_now, 2), round(x, 3), round(y, 3), reason,
                                              round(s_reset, 2)))
            x, y, yaw = (float(q) for q in trail.at(s_reset))
            v = w = 0.0
            s_best, t_best = s_reset, now
            ri = max(0, int(np.searchsorted(cum, s_reset * cum[-1] / length)) - 3)
            path += [(np.nan, np.nan), (x, y)]
    return TrailDrive(interventions, distance, aligned, (k + 1) * lc.control_dt, time.perf_counter() - t0,
                      completed, s_best if not completed else length, k + 1, np.asarray(path, float),
                      trail.tiles.made, trail.tiles.peak_bytes)


def _inside(lo: tuple[float, float], hi: tuple[float, float], xy: np.ndarray) -> np.ndarray:
    """Where the robot may be: inside the planning grid (the cost-to-go is not known beyond it)."""
    return (xy[..., 0] > lo[0]) & (xy[..., 0] < hi[0]) & (xy[..., 1] > lo[1]) & (xy[..., 1] < hi[1])


def _judge(trail: Trail, world: World, label_rank: np.ndarray, a: tuple[float, float], b: tuple[float, float],
           s_hint: float) -> tuple[float, float]:
    """(length, aligned length) of one step from a to b, in ≤ 5 cm pieces judged at their midpoints: aligned on a
    terrain no worse than the best the trail offers across its width there (so a patch across the whole trail does
    not count against the robot; one it could have stepped round does)."""
    p = densify([a, b])
    if len(p) < 2:
        return 0.0, 0.0
    mid = (p[1:] + p[:-1]) / 2
    seg = np.hypot(*np.diff(p, axis=0).T)
    here = label_rank[world.label_at(mid[:, 0], mid[:, 1])]
    _, s, half = trail.locate(mid, s_hint=s_hint)
    cx, cy, hd = trail.at(s)
    u = np.linspace(-1.0, 1.0, 21)[None, :] * (half[:, None] - 0.05)
    sx, sy = cx[:, None] - u * np.sin(hd)[:, None], cy[:, None] + u * np.cos(hd)[:, None]
    best = label_rank[world.label_at(sx, sy)].min(axis=1)
    return float(seg.sum()), float(seg[here <= best].sum())
