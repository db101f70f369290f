"""A physical model of what Spot feels: IMU, joint and foot signals from gait phase, speed and terrain physics.

Vibration is terrain roughness × speed shaped by the terrain's spectrum and damped by its compliance;
compliance also sets penetration and knee flexion, friction sets slip, the trot's phase sets contacts.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from scipy import signal

from .noise import band_noise, smooth_noise
from .robot import Trajectory
from .terrains import TerrainPhysics

LEGS = ("front_left", "front_right", "rear_left", "rear_right")
JOINT_NAMES = tuple(f"{leg}_{j}" for leg in LEGS for j in ("hip_x", "hip_y", "knee"))
LEG_PHASE = np.array([0.0, np.pi, np.pi, 0.0])  # trot: diagonal pairs FL+RR and FR+RL
FOOT_NOMINAL = np.array([[0.30, 0.17], [0.30, -0.17], [-0.30, 0.17], [-0.30, -0.17]])
GRAVITY = 9.81


@dataclass
class ProprioSignals:
    """Every signal on the simulation clock (N samples); sensors sample from these."""

    ang_vel: np.ndarray  # (N, 3) rad/s, body frame
    lin_acc: np.ndarray  # (N, 3) m/s², body frame, gravity included
    orientation: np.ndarray  # (N, 4) quaternion x, y, z, w
    joint_pos: np.ndarray  # (N, 12) rad
    joint_vel: np.ndarray  # (N, 12) rad/s
    joint_effort: np.ndarray  # (N, 12) N·m
    contact: np.ndarray  # (N, 4) uint8: 1 made, 2 lost
    foot_pos: np.ndarray  # (N, 4, 3) m, body frame
    ground_mu: np.ndarray  # (N, 4)
    slip_dist: np.ndarray  # (N, 4, 3) m
    slip_vel: np.ndarray  # (N, 4, 3) m/s
    contact_normal: np.ndarray  # (N, 4, 3)
    pen_mean: np.ndarray  # (N, 4) m
    pen_std: np.ndarray  # (N, 4) m


def param_tracks(labels: np.ndarray, table: list[TerrainPhysics], rate: float) -> dict[str, np.ndarray]:
    """Per-sample parameter arrays, eased over 0.25 s where the terrain under the robot changes."""
    k = max(1, int(0.25 * rate))
    box = np.ones(k) / k
    out = {}
    for f in fields(TerrainPhysics):
        if f.name == "rough_band_hz":
            continue
        raw = np.array([getattr(p, f.name) for p in table])[labels]
        out[f.name] = np.convolve(np.pad(raw, (k // 2, k - 1 - k // 2), mode="edge"), box, mode="valid")
    return out


def terrain_weights(labels: np.ndarray, n_labels: int, rate: float) -> np.ndarray:
    k = max(1, int(0.25 * rate))
    onehot = np.eye(n_labels)[labels]
    return signal.convolve(np.pad(onehot, ((k // 2, k - 1 - k // 2), (0, 0)), mode="edge"),
                           np.ones((k, 1)) / k, mode="valid")


def surface_vibration(w: np.ndarray, table: list[TerrainPhysics], rate: float, rng: np.random.Generator,
                      channels: int = 5) -> np.ndarray:
    """(N, channels) surface vibration per unit speed gain: each terrain's own spectrum, damped by its compliance,
    blended by its presence `w` (N, terrains)."""
    n = len(w)
    vib = np.zeros((n, channels))
    for i, tp in enumerate(table):
        if w[:, i].max() == 0:
            continue
        lo, hi = tp.rough_band_hz
        sos = signal.butter(2, min(tp.damping_hz / (rate / 2), 0.99), output="sos")
        raw = np.stack([band_noise(n, rate, lo, hi, rng) for _ in range(channels)], 1)
        vib += w[:, i : i + 1] * tp.roughness * signal.sosfilt(sos, raw, axis=0)
    return vib


def simulate_proprio(traj: Trajectory, labels: np.ndarray, table: list[TerrainPhysics], rate: float,
                     rng: np.random.Generator) -> ProprioSignals:
    """Signals for a walk along `traj` whose body stands on terrain `table[labels[i]]` at sample i."""
    n, dt = len(traj.t), 1.0 / rate
    p = param_tracks(labels, table, rate)
    w = terrain_weights(labels, len(table), rate)
    v, phase, t = traj.speed, traj.gait_phase, traj.t
    standing = np.zeros(n, bool) if traj.standing is None else traj.standing
    # A standing robot excites no surface vibration (it walks over nothing); walking, it grows with speed.
    speed_gain = np.where(standing, 0.0, 0.25 + v)

    vib = surface_vibration(w, table, rate, rng) * speed_gain[:, None]

    # Footfalls every half stride; some land on irregular footholds and ring the body.
    step = np.floor(phase / np.pi).astype(int)
    n_steps = step[-1] + 2
    touchdown = np.flatnonzero(np.diff(step, prepend=step[0]) > 0)
    spikes = np.zeros(n)
    ring = np.exp(-np.arange(int(0.08 * rate)) * dt / 0.025) * np.sin(2 * np.pi * 22 * np.arange(int(0.08 * rate)) * dt)
    for td in touchdown.tolist():
        if rng.random() < p["spike_prob"][td]:
            seg = slice(td, min(n, td + len(ring)))
            spikes[seg] += p["spike_amp"][td] * (0.5 + rng.random()) * ring[: seg.stop - seg.start]

    sway = p["sway_amp"] * np.sin(2 * np.pi * p["sway_hz"] * t + rng.uniform(0, 2 * np.pi)) * (
        1 + 0.3 * smooth_noise(n, rate, 0.2, rng))
    accel = np.gradient(v, dt)
    lin_acc = np.stack([
        accel + 0.4 * v * np.sin(2 * phase) + 0.3 * vib[:, 1],
        v * traj.yaw_rate + 0.3 * v * np.sin(phase) + 0.3 * vib[:, 2] + 2.0 * sway,
        GRAVITY + 1.5 * v * np.cos(2 * phase) + vib[:, 0] + spikes,
    ], 1) + 0.04 * rng.standard_normal((n, 3))
    ang_vel = np.stack([
        0.15 * v * np.cos(phase) + 0.08 * vib[:, 3] + sway + 0.02 * spikes,
        0.10 * v * np.sin(2 * phase) + 0.08 * vib[:, 4] - 0.015 * spikes,
        traj.yaw_rate + 0.05 * v * np.sin(phase),
    ], 1) + 0.005 * rng.standard_normal((n, 3))

    roll = signal.lfilter([dt], [1, -0.98], ang_vel[:, 0])  # leaky integration: the body levels itself
    pitch = signal.lfilter([dt], [1, -0.98], ang_vel[:, 1])
    orientation = quat_rpy(roll, pitch, traj.yaw)

    # Per-step draws: how each foot lands on this step.
    sink_draw = rng.standard_normal((n_steps, 4))
    foothold = rng.standard_normal((n_steps, 4, 3))
    effort_draw = rng.standard_normal((n_steps, 4))
    mu_draw = rng.standard_normal((n_steps, 4))
    normal_draw = rng.standard_normal((n_steps, 4, 2))

    theta = phase[:, None] + LEG_PHASE[None, :]
    leg_step = np.floor((theta + np.pi / 2) / (2 * np.pi)).astype(int) * 2 + (LEG_PHASE[None, :] > 0)
    leg_step = np.clip(leg_step, 0, n_steps - 1)
    stance = (np.cos(theta) > -0.1) | standing[:, None]  # standing: every foot down
    lift = np.where(standing[:, None], 0.0, np.clip(-np.cos(theta) - 0.1, 0, None) ** 1.5)
    legs = np.arange(4)[None, :]
    sink = np.clip(p["sink_mean"][:, None] + p["sink_std"][:, None] * sink_draw[leg_step, legs], 0, None)
    hold = p["foothold_var"][:, None, None] * foothold[leg_step, legs]
    eff = 1 + p["effort_var"][:, None] * effort_draw[leg_step, legs]

    side = np.array([1, -1, 1, -1])[None, :]
    hip_x = side * (0.03 * np.sin(theta) + 0.5 * sway[:, None] / 10) + hold[..., 0]
    hip_y = 0.80 + 0.25 * v[:, None] * np.sin(theta) + hold[..., 1]
    knee = -1.55 - 0.45 * lift - 3.0 * sink + hold[..., 2]
    joint_pos = np.stack([hip_x, hip_y, knee], 2).reshape(n, 12) + 0.002 * rng.standard_normal((n, 12))
    joint_vel = np.gradient(joint_pos, dt, axis=0) + 0.02 * rng.standard_normal((n, 12))
    load = np.where(stance, 1.0, 0.15) * eff * (1 + 4 * sink)
    effort_noise = p["effort_var"][:, None] * np.stack([smooth_noise(n, rate, 8.0, rng) for _ in range(4)], 1)
    joint_effort = np.stack([
        side * 4.0 * load + 1.5 * effort_noise,
        12.0 * load + 3.0 * effort_noise + 2.0 * v[:, None],
        -22.0 * load - 4.0 * effort_noise,
    ], 2).reshape(n, 12) + 0.2 * rng.standard_normal((n, 12))

    contact = np.where(stance, 1, 2).astype(np.uint8)
    foot_pos = np.empty((n, 4, 3))
    foot_pos[..., 0] = FOOT_NOMINAL[None, :, 0] - 0.15 * v[:, None] * np.sin(theta)
    foot_pos[..., 1] = FOOT_NOMINAL[None, :, 1] + hold[..., 0] * 0.2
    foot_pos[..., 2] = -0.52 + 0.08 * lift - sink
    ground_mu = np.where(stance, p["mu"][:, None] * (1 + 0.04 * mu_draw[leg_step, legs]), 0.0)
    time_in_stance = np.mod(theta + np.pi / 2 + 0.1, 2 * np.pi) / (2 * np.pi)
    slip_mag = p["slip"][:, None] * (1 + 0.3 * np.abs(mu_draw[leg_step, legs])) * np.where(stance, time_in_stance, 0)
    slip_mag = np.where(standing[:, None], 0.0, slip_mag)  # a foot that does not push does not slip
    slip_dist = np.stack([slip_mag, 0.3 * slip_mag * np.sign(hold[..., 0]), np.zeros_like(slip_mag)], 2)
    slip_vel = np.gradient(slip_dist, dt, axis=0) + 0.003 * rng.standard_normal((n, 4, 3))
    tilt = 2.0 * p["foothold_var"][:, None, None] * normal_draw[leg_step, legs]
    normal = np.concatenate([tilt, np.ones((n, 4, 1))], 2)
    normal /= np.linalg.norm(normal, axis=2, keepdims=True)
    pen_std = 0.3 * p["sink_std"][:, None] + 0.0005 * np.abs(rng.standard_normal((n, 4)))
    pen_mean = sink + 0.0005 * rng.standard_normal((n, 4))
    return ProprioSignals(ang_vel, lin_acc, orientation, joint_pos, joint_vel, joint_effort, contact, foot_pos,
                          ground_mu, slip_dist, slip_vel, normal, pen_mean, pen_std)


def quat_rpy(roll, pitch, yaw) -> np.ndarray:
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    return np.stack([sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy,
                     cr * cp * sy - sr * sp * cy, cr * cp * cy + sr * sp * sy], 1)
