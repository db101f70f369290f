"""workbench: an offline, log-driven data and adaptation workbench for preference-aligned terrain navigation."""

__version__ = "0.1.0"
