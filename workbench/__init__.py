"""workbench: an offline, log-driven data and adaptation workbench for preference-aligned terrain navigation."""

from .threads import configure_runtime

__version__ = "0.1.0"

configure_runtime()  # before any module of the package imports torch
