"""How each terrain feels to the robot: the physical parameters behind the proprioceptive signals.

Chosen so that feel, not looks, relates the novel terrains to the known ones: pebble_pavement feels like
concrete, bush like marble_rocks, and mud like nothing known. The long trail's (workbench.sim.trail): dirt and
gravel feel like concrete (firm, flat footholds: dirt a touch softer and slipperier than concrete, gravel
with a little more high-frequency rattle and slip from loose stones), and mulch like grass (compliant chips the
feet sink 2-4 cm into, low-passed vibration), so PATERN⁺ extrapolates dirt and gravel to concrete's rank and
mulch to grass's: the trail ranks its surfaces over mulch, as the paper's operator did.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np


@dataclass(frozen=True)
class TerrainPhysics:
    roughness: float  # vertical vibration from the surface, m/s² RMS per m/s of speed
    rough_band_hz: tuple[float, float]  # frequency band of that vibration, Hz
    damping_hz: float  # compliance low-passes the vibration above this, Hz
    spike_prob: float  # chance a footfall lands on an irregular foothold (impact spike)
    spike_amp: float  # impact spike size, m/s²
    sink_mean: float  # foot penetration into the surface, m
    sink_std: float  # its step-to-step spread, m
    mu: float  # ground friction coefficient (ground_mu_est)
    slip: float  # foot slip per step, m
    effort_var: float  # relative step-to-step spread of joint effort
    foothold_var: float  # joint-angle irregularity from uneven footholds, rad
    sway_amp: float  # low-frequency body sway, rad/s
    sway_hz: float  # its frequency, Hz


PHYSICS: dict[str, TerrainPhysics] = {
    "concrete": TerrainPhysics(0.35, (15.0, 45.0), 60.0, 0.0, 0.0, 0.002, 0.001, 0.85, 0.004, 0.08, 0.01, 0.0, 0.5),
    "grass": TerrainPhysics(0.6, (4.0, 20.0), 7.0, 0.02, 1.0, 0.030, 0.006, 0.62, 0.015, 0.18, 0.03, 0.02, 0.6),
    "marble_rocks": TerrainPhysics(2.4, (6.0, 40.0), 50.0, 0.55, 6.0, 0.004, 0.006, 0.72, 0.025, 0.60, 0.10, 0.05, 0.8),
    "pebble_pavement": TerrainPhysics(0.45, (15.0, 45.0), 55.0, 0.02, 0.8, 0.003, 0.0015, 0.82, 0.006, 0.10, 0.015,
                                      0.0, 0.5),
    "bush": TerrainPhysics(2.2, (6.0, 38.0), 42.0, 0.5, 5.0, 0.008, 0.007, 0.68, 0.03, 0.58, 0.095, 0.06, 0.75),
    "mud": TerrainPhysics(0.5, (2.0, 10.0), 8.0, 0.05, 1.0, 0.120, 0.025, 0.30, 0.150, 0.35, 0.04, 0.40, 0.45),
    "dirt": TerrainPhysics(0.42, (12.0, 42.0), 50.0, 0.01, 0.6, 0.005, 0.002, 0.80, 0.008, 0.10, 0.015, 0.0, 0.5),
    "gravel": TerrainPhysics(0.5, (15.0, 45.0), 55.0, 0.03, 0.9, 0.006, 0.002, 0.78, 0.010, 0.11, 0.02, 0.005, 0.5),
    "mulch": TerrainPhysics(0.65, (4.0, 20.0), 7.5, 0.03, 1.0, 0.028, 0.007, 0.60, 0.018, 0.19, 0.032, 0.025, 0.6),
}


def physics(name: str) -> TerrainPhysics:
    try:
        return PHYSICS[name]
    except KeyError:
        raise ValueError(f"unknown terrain {name!r}; known: {', '.join(PHYSICS)}") from None


def varied(p: TerrainPhysics, rng: np.random.Generator, spread: float = 0.08) -> TerrainPhysics:
    """The same terrain on another day: every scalar parameter jittered by a few percent."""
    changes: dict[str, Any] = {}
    for f in fields(p):
        v = getattr(p, f.name)
        if isinstance(v, float):
            changes[f.name] = v * float(np.exp(spread * rng.standard_normal()))
    return replace(p, **changes)
