"""The robot's motion: smooth paths at varying walking speed, and the trot gait's phase along them."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .noise import smooth_noise


@dataclass(frozen=True)
class RobotConfig:
    body_height: float = 0.52  # body origin above the ground while walking, m (Spot's nominal stand)
    speed_min: float = 0.5  # slowest walking speed, m/s
    speed_max: float = 1.2  # fastest walking speed, m/s
    max_yaw_rate: float = 0.6  # turn-rate bound for smooth paths, rad/s
    stride_hz_base: float = 1.6  # trot stride frequency at standstill, Hz
    stride_hz_per_mps: float = 0.4  # stride frequency gain with speed (≈2 Hz at 1 m/s)
    master_rate_hz: float = 200.0  # internal simulation clock, Hz (= IMU rate)


@dataclass
class Trajectory:
    """The body's planar pose over time on the simulation clock."""

    t: np.ndarray  # seconds from the start
    x: np.ndarray
    y: np.ndarray
    yaw: np.ndarray
    speed: np.ndarray  # forward speed, m/s
    yaw_rate: np.ndarray  # rad/s
    gait_phase: np.ndarray  # stride phase, rad, increasing
    # Where the robot stands still, all four feet down (a log's first seconds, before it walks); None: nowhere.
    standing: np.ndarray | None = None

    def at(self, t: float | np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interpolated (x, y, yaw) at times `t`."""
        yaw = np.interp(t, self.t, np.unwrap(self.yaw))
        return np.asarray(np.interp(t, self.t, self.x)), np.asarray(np.interp(t, self.t, self.y)), np.asarray(yaw)


def _speed_profile(n: int, cfg: RobotConfig, rng: np.random.Generator) -> np.ndarray:
    mid, half = (cfg.speed_min + cfg.speed_max) / 2, (cfg.speed_max - cfg.speed_min) / 2
    v = mid + half * np.tanh(0.9 * smooth_noise(n, cfg.master_rate_hz, 0.08, rng))
    ramp = np.clip(np.arange(n) / (1.0 * cfg.master_rate_hz), 0, 1)  # start from rest over 1 s
    return np.clip(v, cfg.speed_min, cfg.speed_max) * (0.3 + 0.7 * ramp)


def _finish(t, yaw, v, start, cfg: RobotConfig) -> Trajectory:
    dt = 1.0 / cfg.master_rate_hz
    x = start[0] + np.concatenate([[0.0], np.cumsum(v[:-1] * np.cos(yaw[:-1]) * dt)])
    y = start[1] + np.concatenate([[0.0], np.cumsum(v[:-1] * np.sin(yaw[:-1]) * dt)])
    stride = cfg.stride_hz_base + cfg.stride_hz_per_mps * v
    phase = 2 * np.pi * np.cumsum(stride) * dt
    return Trajectory(t, x, y, np.angle(np.exp(1j * yaw)), v, np.gradient(np.unwrap(yaw), dt), phase)


def wander(duration: float, start: tuple[float, float, float], cfg: RobotConfig, rng: np.random.Generator,
           radius: float = 6.0) -> Trajectory:
    """A smooth walk that meanders and turns back towards its start once farther than `radius`."""
    n = int(round(duration * cfg.master_rate_hz)) + 1
    t = np.arange(n) / cfg.master_rate_hz
    v = _speed_profile(n, cfg, rng)
    wiggle = 0.35 * cfg.max_yaw_rate * smooth_noise(n, cfg.master_rate_hz, 0.15, rng)
    dt = 1.0 / cfg.master_rate_hz
    yaw = np.empty(n)
    x, y, h = start
    for i in range(n):  # a feedback loop (the homing term depends on the position reached so far)
        yaw[i] = h
        dist = np.hypot(x - start[0], y - start[1])
        home = np.arctan2(start[1] - y, start[0] - x)
        pull = np.clip((dist - radius) / radius, 0, 1) * np.angle(np.exp(1j * (home - h)))
        rate = np.clip(wiggle[i] + 1.2 * pull, -cfg.max_yaw_rate, cfg.max_yaw_rate)
        x += v[i] * np.cos(h) * dt
        y += v[i] * np.sin(h) * dt
        h += rate * dt
    return _finish(t, yaw, v, start, cfg)


def follow(waypoints: np.ndarray, cfg: RobotConfig, rng: np.random.Generator, max_duration: float,
           lookahead: float = 1.0) -> Trajectory:
    """Walk along `waypoints` (N, 2) with pure pursuit until the last one is within 0.3 m (or time runs out)."""
    n_max = int(round(max_duration * cfg.master_rate_hz)) + 1
    v_all = _speed_profile(n_max, cfg, rng)
    dt = 1.0 / cfg.master_rate_hz
    wp = np.asarray(waypoints, dtype=float)
    seg = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(wp, axis=0).T))])
    dense = np.stack([np.interp(np.arange(0, seg[-1], 0.05), seg, wp[:, k]) for k in (0, 1)], 1)
    d0 = dense[min(10, len(dense) - 1)] - dense[0]
    x, y, h = wp[0, 0], wp[0, 1], float(np.arctan2(d0[1], d0[0]))
    yaw, k = [], 0
    for i in range(n_max):
        yaw.append(h)
        if np.hypot(wp[-1, 0] - x, wp[-1, 1] - y) < 0.3:
            break
        d = np.hypot(dense[k:, 0] - x, dense[k:, 1] - y)
        k += int(np.argmin(d[: 200]))
        target = dense[min(k + int(lookahead / 0.05), len(dense) - 1)]
        err = np.angle(np.exp(1j * (np.arctan2(target[1] - y, target[0] - x) - h)))
        h += np.clip(2.0 * err, -cfg.max_yaw_rate, cfg.max_yaw_rate) * dt
        x += v_all[i] * np.cos(yaw[-1]) * dt
        y += v_all[i] * np.sin(yaw[-1]) * dt
    n = len(yaw)
    return _finish(np.arange(n) / cfg.master_rate_hz, np.array(yaw), v_all[:n], (wp[0, 0], wp[0, 1]), cfg)


def from_commands(start: tuple[float, float, float], commands: np.ndarray, dt: float,
                  cfg: RobotConfig) -> Trajectory:
    """The trajectory of executing (v, ω) `commands` (T, 2), each held for `dt` s, from `start` (x, y, yaw):
    what a planner drove, on the simulation clock, so that it can be recorded as a walk."""
    cmd = np.asarray(commands, float).reshape(-1, 2)
    if len(cmd) == 0:
        raise ValueError("a driven trajectory needs at least one command")
    per = max(1, int(round(dt * cfg.master_rate_hz)))
    v = np.repeat(cmd[:, 0], per)
    w = np.repeat(cmd[:, 1], per)
    # The heading integrates the held yaw rates; positions follow from it as for every other walk.
    yaw = start[2] + np.concatenate([[0.0], np.cumsum(w[:-1]) / cfg.master_rate_hz])
    t = np.arange(len(v)) / cfg.master_rate_hz
    return _finish(t, yaw, v, start, cfg)


def stand_first(traj: Trajectory, seconds: float, cfg: RobotConfig) -> Trajectory:
    """`traj` after `seconds` of standing at its start, as a driver records a robot that is placed, stands, then
    walks: the walk's first metres then have the IMU history and earlier camera views the later ones have."""
    n = int(round(seconds * cfg.master_rate_hz))
    if n <= 0:
        return traj
    t = np.concatenate([np.arange(n) / cfg.master_rate_hz, traj.t + n / cfg.master_rate_hz])

    def hold(a: np.ndarray, value: float) -> np.ndarray:
        return np.concatenate([np.full(n, value), a])

    before = np.zeros(len(traj.t), bool) if traj.standing is None else traj.standing
    return Trajectory(t, hold(traj.x, traj.x[0]), hold(traj.y, traj.y[0]), hold(traj.yaw, traj.yaw[0]),
                      hold(traj.speed, 0.0), hold(traj.yaw_rate, 0.0), hold(traj.gait_phase, traj.gait_phase[0]),
                      np.concatenate([np.ones(n, bool), before]))


def until(traj: Trajectory, seconds: float | None = None, metres: float | None = None) -> Trajectory:
    """The start of `traj`: its first `seconds`, or up to where it has walked `metres`."""
    if metres is not None:
        dist = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(traj.x), np.diff(traj.y)))])
        if dist[-1] < metres:
            raise ValueError(f"the walk covers {dist[-1]:.1f} m, less than {metres:g} m")
        n = int(np.searchsorted(dist, metres)) + 1
    else:
        n = int(np.searchsorted(traj.t, traj.t[0] + (seconds or 0.0), side="right"))
    standing = None if traj.standing is None else traj.standing[:n]
    return Trajectory(traj.t[:n], traj.x[:n], traj.y[:n], traj.yaw[:n], traj.speed[:n], traj.yaw_rate[:n],
                      traj.gait_phase[:n], standing)
