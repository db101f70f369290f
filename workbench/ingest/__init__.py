"""Recordings in, labeled paired vision/proprio samples out."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (workbench.lazy): the package itself imports nothing heavy
    from .config import CameraFallback, GapConfig, IngestConfig, SamplingConfig, TopicMap, load_ingest_config
    from .features import FeatureConfig
    from .fleet import IngestFailed, ingest
    from .pipeline import Labels, ShardReport
    from .robot import PRESETS, RobotDescription, preset

__all__ = ["CameraFallback", "FeatureConfig", "GapConfig", "IngestConfig", "IngestFailed", "Labels", "PRESETS",
           "RobotDescription", "SamplingConfig", "ShardReport", "TopicMap", "ingest", "load_ingest_config", "preset"]

__getattr__ = lazy_exports(__name__, __file__)
