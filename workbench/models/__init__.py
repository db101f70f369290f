"""PATERN's networks, their training, and a self-describing model format (safetensors + JSON)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports
from .model import PaternModel, load

if TYPE_CHECKING:  # imported on first use (workbench.lazy): training pulls in the datasets and ingest's settings
    from .data import train_from_datasets
    from .preferences import Preferences, read_preferences
    from .training import TrainConfig

__all__ = ["PaternModel", "Preferences", "TrainConfig", "load", "read_preferences", "train_from_datasets"]

__getattr__ = lazy_exports(__name__, __file__)
