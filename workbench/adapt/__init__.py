"""Adaptation (PATERN⁺): detect visually novel terrain, extrapolate its preference from how it feels, retrain."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (workbench.lazy): the package itself imports nothing heavy
    from .clustering import ClusterConfig
    from .label import Labeled, format_label
    from .novelty import NoveltyConfig
    from .pipeline import AdaptConfig, adapt
    from .report import AdaptReport, SourceNovelty, format_report

__all__ = ["AdaptConfig", "AdaptReport", "ClusterConfig", "Labeled", "NoveltyConfig", "SourceNovelty", "adapt",
           "format_label", "format_report"]

__getattr__ = lazy_exports(__name__, __file__)
