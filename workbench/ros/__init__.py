"""ROS message types, log writers and readers (MCAP with ROS2 or ROS1 profile, ROS1 bag)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..lazy import lazy_exports

if TYPE_CHECKING:  # imported on first use (workbench.lazy): the package itself imports nothing heavy
    from .inspect import format_inspect, inspect_recording
    from .reader import open_recording
    from .recording import Message, Recording, TopicInfo
    from .topics import PROFILES, Profile, TopicNames

__all__ = ["Message", "PROFILES", "Profile", "Recording", "TopicInfo", "TopicNames", "format_inspect",
           "inspect_recording", "open_recording"]

__getattr__ = lazy_exports(__name__, __file__)
