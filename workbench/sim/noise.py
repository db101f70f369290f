"""Smooth random signals used for paths, speeds, exposure drift and terrain vibration."""

from __future__ import annotations

import numpy as np
from scipy import signal


def smooth_noise(n: int, rate_hz: float, corner_hz: float, rng: np.random.Generator) -> np.ndarray:
    """Unit-variance noise low-passed at `corner_hz`, n samples at `rate_hz` (zero-phase, so no start-up lag)."""
    pad = int(3 * rate_hz / max(corner_hz, 1e-3))
    x = rng.standard_normal(n + 2 * pad)
    sos = signal.butter(2, min(corner_hz / (rate_hz / 2), 0.99), output="sos")
    y = signal.sosfiltfilt(sos, x)[pad : pad + n]
    return y / (y.std() + 1e-12)


def band_noise(n: int, rate_hz: float, low_hz: float, high_hz: float, rng: np.random.Generator) -> np.ndarray:
    """Unit-variance noise band-passed to [low_hz, high_hz]."""
    nyq = rate_hz / 2
    sos = signal.butter(2, [low_hz / nyq, min(high_hz / nyq, 0.99)], btype="band", output="sos")
    y = signal.sosfilt(sos, rng.standard_normal(n + 200))[200:]
    return y / (y.std() + 1e-12)
