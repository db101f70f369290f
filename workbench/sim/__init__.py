"""A Spot-like robot walking over a procedural terrain world, written out as a ROS recording."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (workbench.lazy): the package itself imports nothing heavy
    from .scenarios import SCENARIOS, Scenario
    from .simulate import Rates, SimConfig

__all__ = ["Rates", "SCENARIOS", "Scenario", "SimConfig"]

__getattr__ = lazy_exports(__name__, __file__)
