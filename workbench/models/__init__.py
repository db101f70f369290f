"""PATERN's networks, their training, and a self-describing model format (safetensors + JSON)."""

from .model import PaternModel, load

__all__ = ["PaternModel", "load"]
