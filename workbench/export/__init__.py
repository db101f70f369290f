"""The deployment artifact: a model's cost as ONNX graphs with what a robot needs to call them, and onnxruntime
running them as a planning cost backend."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (workbench.lazy): the package itself imports nothing heavy
    from .artifact import ExportConfig, export
    from .runtime import OnnxCosts, onnx_costs, patch_costs, read_artifact

__all__ = ["ExportConfig", "OnnxCosts", "export", "onnx_costs", "patch_costs", "read_artifact"]

__getattr__ = lazy_exports(__name__, __file__)
