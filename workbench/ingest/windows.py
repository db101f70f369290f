"""Proprioceptive features per sample: the 2 s before the robot stands on the patch, resampled to fixed rates."""

from __future__ import annotations

import numpy as np

from ..signal import anti_alias
from .config import GapConfig
from .features import FeatureConfig, window_features
from .sampling import gap_mask
from .streams import Series, Streams

BATCH = 256  # windows resampled at a time: memory stays flat however long the log


def _band_limited(s: Series, rate: float) -> Series:
    """`s` low-passed below `rate`'s Nyquist when it was sampled faster, so that resampling does not alias."""
    src = 1e9 / float(np.median(np.diff(s.t)))
    return Series(s.t, anti_alias(s.v, src, rate)) if src > 1.25 * rate else s


def _resample(s: Series, t_end: np.ndarray, window_s: float, rate: float) -> np.ndarray:
    """(B, n, C): `s` linearly interpolated on a fixed grid ending at each `t_end` (ns)."""
    n = int(round(window_s * rate))
    offsets = (np.arange(n) - n + 1) / rate  # the grid ends at t_end: the latest sample is the foot on the patch
    q = ((t_end[:, None] - s.t[0]) / 1e9 + offsets[None, :]).ravel()
    ts = (s.t - s.t[0]) / 1e9
    return np.stack([np.interp(q, ts, s.v[:, c]) for c in range(s.v.shape[1])], 1).reshape(len(t_end), n, -1)


def proprio_features(streams: Streams, t: np.ndarray, cfg: FeatureConfig, gaps: GapConfig
                     ) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """(features (N, F) float32, usable (N,) bool, dropped {reason: count}) for sample times `t` (ns)."""
    w = cfg.window_s
    ok = np.ones(len(t), bool)
    dropped: dict[str, int] = {}
    checks = [("imu", streams.imu, gaps.imu_s), ("joints", streams.joints, gaps.slow_s),
              ("feet", streams.feet, gaps.slow_s)]
    for name, s, max_gap in ((n, s, g) for n, s, g in checks if s is not None):
        early = (t - w * 1e9 < s.t[0]) & ok
        if early.any():
            dropped[f"less than {w:g} s of {name} history"] = int(early.sum())
            ok &= ~early
        bad = ~gap_mask(s.t, t, w, 0.0, max_gap) & ok
        if bad.any():
            dropped[f"gap in {name}"] = int(bad.sum())
            ok &= ~bad
    imu = _band_limited(streams.imu, cfg.inertial_rate_hz) if streams.imu is not None else None
    joint_s = _band_limited(streams.joints, cfg.slow_rate_hz) if streams.joints is not None else None
    feet_s = _band_limited(streams.feet, cfg.slow_rate_hz) if streams.feet is not None else None
    n_features = None
    out = []
    for b in range(0, len(t), BATCH):
        tb = t[b : b + BATCH]
        inertial = _resample(imu, tb, w, cfg.inertial_rate_hz) if imu is not None else None
        joints = _resample(joint_s, tb, w, cfg.slow_rate_hz) if joint_s is not None else None
        feet = _resample(feet_s, tb, w, cfg.slow_rate_hz) if feet_s is not None else None
        f = window_features(inertial, joints, feet, cfg)
        n_features = f.shape[1]
        out.append(f)
    feats = np.concatenate(out) if out else np.zeros((0, n_features or 0), np.float32)
    return feats, ok, dropped
