"""A DWA-style local planner: constant (v, ω) commands inside Spot-like limits rolled out as arcs, scored by
J = J_G + J_P(Γ), with J_P(Γ) = Σ_{s∈Γ} exp(-u_vis(f_vis(Π(s)))) Δs, and arcs that hit an obstacle discarded.

J_G is the cost-to-go from the arc's end: a Dijkstra field over the fused cost map where a metre costs
length_weight + pref_weight exp(-u). A straight-line goal term would let a short horizon cut across any detour
that keeps to preferred terrain, or stall on cheap ground. With J_P costing the arc's own metres without the
length term, walking on along the cheapest path beats standing still by length_weight per metre."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PlannerConfig:
    """The DWA planner's dynamic window, horizon and cost weights."""

    v_max: float = 1.0  # forward speed limit, m/s (Spot walks up to 1.6; the paper's runs were ~1)
    w_max: float = 0.8  # yaw-rate limit, rad/s
    acc_v: float = 1.0  # forward acceleration limit, m/s², bounds the dynamic window
    acc_w: float = 2.0  # yaw acceleration limit, rad/s²
    n_v: int = 20  # forward speeds sampled across the window
    n_w: int = 25  # yaw rates sampled across the window: n_v x n_w = 500 candidates
    horizon_s: float = 3.0  # arc duration, s
    n_points: int = 20  # states per arc (the original planner)
    length_weight: float = 1.0  # J_G: per metre of the way to the goal
    pref_weight: float = 10.0  # J_P: per unit of Σ exp(-u) Δs over the arc's states (m)
    robot_radius: float = 0.4  # clearance kept from obstacles, m (half the 0.6 x 0.6 m footprint's diagonal)

    def validate(self) -> None:
        if not (self.v_max > 0 and self.w_max > 0 and self.n_v >= 1 and self.n_w >= 2 and self.horizon_s > 0
                and self.n_points >= 2):
            raise ValueError("planner limits, sample counts and horizon must be positive")


@dataclass
class Plan:
    """One DWA step's candidates, their costs and the chosen command."""

    commands: np.ndarray  # (K, 2) candidate (v, ω)
    arcs: np.ndarray  # (K, P, 3) states (x, y, yaw) along each candidate, in the frame the pose is given in
    goal_cost: np.ndarray  # (K,) J_G: the cost-to-go from the arc's end
    pref_cost: np.ndarray  # (K,) J_P
    feasible: np.ndarray  # (K,) bool: clear of obstacles
    best: int  # index of the chosen candidate (-1: none feasible)

    @property
    def total(self) -> np.ndarray:
        return np.where(self.feasible, self.goal_cost + self.pref_cost, np.inf)

    @property
    def command(self) -> tuple[float, float]:
        if self.best < 0:
            return 0.0, 0.0
        v, w = self.commands[self.best]
        return float(v), float(w)


def window(v: float, w: float, dt: float, cfg: PlannerConfig) -> np.ndarray:
    """Candidate commands reachable within `dt` of the current (v, ω), on a regular grid inside the limits (a
    recorded velocity may exceed them)."""
    v, w = float(np.clip(v, 0.0, cfg.v_max)), float(np.clip(w, -cfg.w_max, cfg.w_max))
    vs = np.linspace(max(0.0, v - cfg.acc_v * dt), min(cfg.v_max, v + cfg.acc_v * dt), cfg.n_v)
    ws = np.linspace(max(-cfg.w_max, w - cfg.acc_w * dt), min(cfg.w_max, w + cfg.acc_w * dt), cfg.n_w)
    vv, ww = np.meshgrid(vs, ws, indexing="ij")
    return np.stack([vv.ravel(), ww.ravel()], 1)


def rollout(pose: tuple[float, float, float], commands: np.ndarray, cfg: PlannerConfig) -> np.ndarray:
    """Exact unicycle arcs (K, P, 3) from `pose` under each constant command, at P evenly spaced times."""
    x0, y0, th0 = pose
    t = np.linspace(cfg.horizon_s / cfg.n_points, cfg.horizon_s, cfg.n_points)
    v, w = commands[:, :1], commands[:, 1:]
    th = th0 + w * t
    straight = np.abs(w) < 1e-6
    ws = np.where(straight, 1.0, w)
    x = np.where(straight, x0 + v * t * np.cos(th0), x0 + v / ws * (np.sin(th) - np.sin(th0)))
    y = np.where(straight, y0 + v * t * np.sin(th0), y0 - v / ws * (np.cos(th) - np.cos(th0)))
    return np.stack([x, y, th], -1)


def clear_of(arcs: np.ndarray, obstacles: np.ndarray, radius: float) -> np.ndarray:
    """(K,) True where no state of an arc comes within `radius` of an obstacle circle (x, y, r)."""
    if len(obstacles) == 0:
        return np.ones(len(arcs), bool)
    d = np.hypot(arcs[..., None, 0] - obstacles[:, 0], arcs[..., None, 1] - obstacles[:, 1])
    return (d > obstacles[:, 2] + radius).all(axis=(1, 2))


def reach_m(cfg: PlannerConfig) -> float:
    """How far from the pose any candidate arc ends (its chord is at most v_max x horizon): where a planning step
    looks the cost-to-go up (`CostToGo.solve(near=)`)."""
    return cfg.v_max * cfg.horizon_s


def per_metre(cost: np.ndarray | float, cfg: PlannerConfig) -> np.ndarray | float:
    """What a metre over ground of cost exp(-u) adds to J: the cost-to-go field is built from the same."""
    return cfg.length_weight + cfg.pref_weight * cost


def plan(pose: tuple[float, float, float], velocity: tuple[float, float], dt: float,
         cost_to_go: Callable[[np.ndarray], np.ndarray],
         cost_at: Callable[[np.ndarray], np.ndarray] | None = None, cfg: PlannerConfig = PlannerConfig(),
         obstacles: np.ndarray | None = None, inside: Callable[[np.ndarray], np.ndarray] | None = None) -> Plan:
    """One planning step from `pose` (x, y, yaw) at `velocity` (v, ω); commands reachable within `dt`.

    `cost_to_go(xy (K, 2)) -> (K,)` toward the goal; `cost_at(xy (K, P, 2)) -> (K, P)` gives exp(-u) at arc
    states (None: J_P = 0, the geometric planner); `obstacles` (M, 3) circles; `inside(xy) -> bool` marks
    where the robot may be.
    """
    commands = window(*velocity, dt, cfg)
    arcs = rollout(pose, commands, cfg)
    obstacles = np.zeros((0, 3)) if obstacles is None else np.asarray(obstacles, float).reshape(-1, 3)
    feasible = clear_of(arcs, obstacles, cfg.robot_radius)
    if inside is not None:
        feasible &= inside(arcs[..., :2]).all(axis=1)
    length = commands[:, 0] * cfg.horizon_s
    goal_cost = cost_to_go(arcs[:, -1, :2])
    # Each state's exp(-u) weighs the distance it stands for, so J_P is the cost integral along Γ: summed per
    # state alone, standing still on cheap ground would beat walking on.
    pref = np.zeros(len(commands)) if cost_at is None else cost_at(arcs[..., :2]).mean(axis=1) * length
    pref_cost = cfg.pref_weight * pref
    total = np.where(feasible, goal_cost + pref_cost, np.inf)
    best = int(np.argmin(total)) if np.isfinite(total).any() else -1
    return Plan(commands, arcs, goal_cost, pref_cost, feasible, best)
