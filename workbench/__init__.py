"""workbench: an offline, log-driven data and adaptation workbench for preference-aligned terrain navigation."""

from .threads import configure_runtime

__version__ = "0.1.0"

__all__ = ["__version__", "configure_runtime"]

configure_runtime()  # before any module of the package imports torch
