"""Proprioceptive window features: per-channel statistics and log power in fixed frequency bands.

Every channel is resampled to a fixed rate before this, so the vector is independent of message rates and of
the window's phase: the same terrain gives the same features whatever the driver published.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from .robot import GROUP_NAMES, SPOT, RobotDescription


@dataclass(frozen=True)
class FeatureConfig:
    """How proprioceptive features are computed over the window before each sample ([features])."""

    window_s: float = 2.0  # history before the robot stands on the patch, s (the paper)
    inertial_rate_hz: float = 200.0  # IMU channels resampled to this, Hz
    slow_rate_hz: float = 24.0  # joint and foot channels resampled to this, Hz
    # Band edges (Hz) of the log power spectral density per channel. They stop well below each rate's
    # Nyquist frequency (100 and 12 Hz): near it, power depends on the source rate and on the window's phase.
    inertial_bands: tuple[float, ...] = (0.5, 1.5, 3.0, 5.0, 8.0, 12.0, 20.0, 35.0, 60.0)
    slow_bands: tuple[float, ...] = (0.5, 1.5, 3.0, 5.0, 8.0)
    stats: tuple[str, ...] = ("mean", "std")  # statistics of centre and spread per channel


# The inertial channels (every robot's IMU gives them); the joint and feet channels follow the robot
# (workbench.ingest.robot). Inertial and feet are optional: a plain spot_ros2 robot has no IMU, and ROS2 Spot drivers
# publish no terrain state.
INERTIAL = ("ang_vel_x", "ang_vel_y", "lin_acc_z")


def channels(group: str, robot: RobotDescription = SPOT) -> tuple[str, ...]:
    """The channel names of a feature group, in vector order."""
    if group == "inertial":
        return INERTIAL
    return robot.joint_channels() if group == "joints" else robot.feet_channels()


def _band_names(bands: tuple[float, ...]) -> list[str]:
    return [f"psd_{lo:g}-{hi:g}Hz" for lo, hi in zip(bands[:-1], bands[1:])]


def feature_names(cfg: FeatureConfig, groups: tuple[str, ...] = GROUP_NAMES,
                  robot: RobotDescription = SPOT) -> list[str]:
    """Every column's name (group.channel.feature): the feature schema info.json and model.json record."""
    names = []
    for g in groups:
        bands = cfg.inertial_bands if g == "inertial" else cfg.slow_bands
        for ch in channels(g, robot):
            names += [f"{g}.{ch}.{s}" for s in cfg.stats] + [f"{g}.{ch}.{b}" for b in _band_names(bands)]
    return names


def channel_features(x: np.ndarray, rate: float, bands: tuple[float, ...], stats: tuple[str, ...]) -> np.ndarray:
    """Features of windows `x` shaped (..., n, C) sampled at `rate`: (..., C * (len(stats) + len(bands) - 1))."""
    out = []
    if "mean" in stats:
        out.append(x.mean(-2))
    if "std" in stats:
        out.append(x.std(-2))
    if "median" in stats:
        out.append(np.median(x, -2))
    nper = min(x.shape[-2], int(rate))  # 1 s segments: 1 Hz resolution, averaged over the window
    f, pxx = signal.welch(x, fs=rate, nperseg=nper, axis=-2, detrend="constant")
    for lo, hi in zip(bands[:-1], bands[1:]):
        sel = (f >= lo) & (f < hi)
        if not sel.any():  # a band narrower than the resolution takes its nearest bin
            sel = np.abs(f - (lo + hi) / 2) == np.abs(f - (lo + hi) / 2).min()
        out.append(np.log(pxx[..., sel, :].mean(-2) + 1e-10))
    feats = np.stack(out, -1)  # (..., C, n_features_per_channel)
    return feats.reshape(*feats.shape[:-2], -1)


def window_features(inertial: np.ndarray | None, joints: np.ndarray | None, feet: np.ndarray | None,
                    cfg: FeatureConfig) -> np.ndarray:
    """Feature vectors of windows: inertial (..., n_i, 3) at the inertial rate, joints (..., n_s, C_j) and feet
    (..., n_s, C_f) at the slow rate (Spot: 24 and 6 channels), each None to leave its group out of the vector;
    batches of windows go through in one call."""
    groups = ((inertial, cfg.inertial_rate_hz, cfg.inertial_bands), (joints, cfg.slow_rate_hz, cfg.slow_bands),
              (feet, cfg.slow_rate_hz, cfg.slow_bands))
    parts = [channel_features(x, rate, bands, cfg.stats) for x, rate, bands in groups if x is not None]
    return np.concatenate(parts, -1).astype(np.float32)
