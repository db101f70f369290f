"""Closed-loop evaluation in the simulated worlds: reference paths, metrics, the paper's tables."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (workbench.lazy): the package itself imports nothing heavy
    from .run import EvaluateConfig, evaluate
    from .tables import Results, format_tables, summary
    from .trail_run import TrailEvalConfig, evaluate_trail, format_trail

__all__ = ["EvaluateConfig", "Results", "TrailEvalConfig", "evaluate", "evaluate_trail", "format_tables",
           "format_trail", "summary"]

__getattr__ = lazy_exports(__name__, __file__)
