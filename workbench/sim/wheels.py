"""A physical model of what a four-wheeled robot (Clearpath Jackal) feels: IMU and wheel signals from speed, turn
rate and terrain physics, the wheeled counterpart of workbench.sim.proprio's legs.

The same terrain table drives both: surface vibration (roughness, spectrum, compliance) shakes the body and the
wheels alike; irregular footholds become bumps a wheel rolls over; a foot's slip becomes wheel slip (a wheel turning
faster than the ground passes); sinking in becomes rolling resistance. So pebble pavement rolls like concrete,
bushes like marble rocks, and mud like nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from .noise import smooth_noise
from .proprio import GRAVITY, param_tracks, quat_rpy, surface_vibration, terrain_weights
from .robot import Trajectory
from .terrains import TerrainPhysics

WHEELS = ("front_left", "front_right", "rear_left", "rear_right")
WHEEL_RADIUS = 0.098  # m (Jackal)
TRACK = 0.37  # m, between left and right wheels (Jackal)
SIDE = np.array([1.0, -1.0, 1.0, -1.0])  # left wheels +1


@dataclass
class WheelSignals:
    """Every signal on the simulation clock (N samples), named as ProprioSignals' for the IMU and joints."""

    ang_vel: np.ndarray  # (N, 3) rad/s, body frame
    lin_acc: np.ndarray  # (N, 3) m/s², body frame, gravity included
    orientation: np.ndarray  # (N, 4) quaternion x, y, z, w
    joint_pos: np.ndarray  # (N, 4) wheel angle, rad (counts turns)
    joint_vel: np.ndarray  # (N, 4) wheel speed, rad/s
    joint_effort: np.ndarray  # (N, 4) wheel torque, N·m


def simulate_wheels(traj: Trajectory, labels: np.ndarray, table: list[TerrainPhysics], rate: float,
                    rng: np.random.Generator) -> WheelSignals:
    """Signals for a drive along `traj` whose body is on terrain `table[labels[i]]` at sample i."""
    n, dt = len(traj.t), 1.0 / rate
    p = param_tracks(labels, table, rate)
    w = terrain_weights(labels, len(table), rate)
    v = traj.speed
    standing = np.zeros(n, bool) if traj.standing is None else traj.standing
    gain = np.where(standing, 0.0, 0.2 + v)  # a wheel at rest rolls over nothing
    vib = surface_vibration(w, table, rate, rng, channels=9) * gain[:, None]

    # Bumps: each wheel meets irregular ground at a rate that grows with speed (a foothold per ~15 cm rolled).
    ring = np.exp(-np.arange(int(0.1 * rate)) * dt / 0.03) * np.sin(2 * np.pi * 14 * np.arange(int(0.1 * rate)) * dt)
    hits = rng.random((n, 4)) < p["spike_prob"][:, None] * np.abs(v)[:, None] * dt / 0.15
    bumps = np.stack([signal.lfilter(ring, [1.0], hits[:, k] * p["spike_amp"] * (0.5 + rng.random(n)))
                      for k in range(4)], 1)

    # Wheel speed: the ground speed of its side, plus slip (loose or soft ground), plus the bumps' jolts.
    side_speed = v[:, None] - SIDE[None, :] * traj.yaw_rate[:, None] * TRACK / 2
    slip = 2.5 * p["slip"][:, None] * (1 + 0.5 * np.stack([smooth_noise(n, rate, 1.5, rng) for _ in range(4)], 1))
    slip = np.where(standing[:, None], 0.0, np.clip(slip, 0, None))
    wobble = p["foothold_var"][:, None] * (3.0 * vib[:, 5:9] + 0.4 * bumps)
    joint_vel = side_speed * (1 + slip) / WHEEL_RADIUS + wobble + 0.02 * rng.standard_normal((n, 4))
    joint_pos = np.cumsum(joint_vel, 0) * dt

    # Torque: acceleration, rolling resistance (sinking in), slip (churning), and the bumps.
    accel = np.gradient(v, dt)
    resist = np.where(standing, 0.0, 0.6 + 40.0 * p["sink_mean"] + 8.0 * p["slip"])
    joint_effort = (1.2 * accel + resist)[:, None] * (1 + p["effort_var"][:, None] * 0.5 * vib[:, 5:9]) \
        + 0.15 * bumps + 0.05 * rng.standard_normal((n, 4))

    sway = p["sway_amp"] * np.sin(2 * np.pi * p["sway_hz"] * traj.t + rng.uniform(0, 2 * np.pi)) * \
        (1 + 0.3 * smooth_noise(n, rate, 0.2, rng))
    front, left = bumps[:, :2].sum(1) - bumps[:, 2:].sum(1), bumps[:, ::2].sum(1) - bumps[:, 1::2].sum(1)
    lin_acc = np.stack([
        accel + 0.3 * vib[:, 1],
        v * traj.yaw_rate + 0.3 * vib[:, 2] + 1.5 * sway,
        GRAVITY + vib[:, 0] + bumps.sum(1),
    ], 1) + 0.04 * rng.standard_normal((n, 3))
    ang_vel = np.stack([
        0.08 * vib[:, 3] + sway + 0.03 * left,
        0.08 * vib[:, 4] + 0.03 * front,
        traj.yaw_rate,
    ], 1) + 0.005 * rng.standard_normal((n, 3))
    roll = signal.lfilter([dt], [1, -0.98], ang_vel[:, 0])
    pitch = signal.lfilter([dt], [1, -0.98], ang_vel[:, 1])
    return WheelSignals(ang_vel, lin_acc, quat_rpy(roll, pitch, traj.yaw), joint_pos, joint_vel, joint_effort)
