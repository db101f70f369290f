"""Signal helpers shared by the simulator (sensor drivers) and ingest (resampling to fixed rates)."""

from __future__ import annotations

import numpy as np
from scipy import signal


def anti_alias(values: np.ndarray, rate: float, target_rate: float) -> np.ndarray:
    """`values` (n, C) sampled at `rate`, low-passed (zero phase) below 0.8 x the Nyquist of `target_rate`."""
    cutoff = 0.8 * (target_rate / 2) / (rate / 2)
    if cutoff >= 1.0 or len(values) < 30:
        return values
    sos = signal.butter(4, cutoff, output="sos")
    return signal.sosfiltfilt(sos, values, axis=0)
