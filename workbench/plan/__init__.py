"""Planning on learned terrain costs: the bird's-eye view, cost maps, a fused world cost grid and a DWA planner."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (workbench.lazy): the package itself imports nothing heavy
    from .bev import BevConfig, BevProjector
    from .costmap import CostMap, CostMapConfig, cost_map
    from .costtogo import CostToGo
    from .dwa import Plan, PlannerConfig, plan
    from .grid import CostGrid

__all__ = ["BevConfig", "BevProjector", "CostGrid", "CostMap", "CostMapConfig", "CostToGo", "Plan", "PlannerConfig",
           "cost_map", "plan"]

__getattr__ = lazy_exports(__name__, __file__)
