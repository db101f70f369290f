"""The feature groups each recording will give, found before any work from its topics (and the first messages of
its feet topic): recordings whose groups differ cannot stand in one dataset, and are refused before any is
ingested rather than after all of them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from ..datasets.info import groups_text
from ..errors import WorkbenchError
from ..ros.reader import Recording, open_recording
from .config import IngestConfig
from .robot import GROUP_NAMES, SPOT, RobotDescription
from .streams import has_foot_terrain
from .topics import Roles, resolve

FEET_PEEK = 20  # feet messages looked at: the group is there if one of them carries terrain estimates


def expected_groups(rec: Recording, roles: Roles, robot: RobotDescription = SPOT) -> dict[str, bool]:
    """feature group -> present, as ingesting `rec` would record it (inertial needs an IMU topic, feet a
    FootStateArray with terrain estimates or the robot's feet field; neither where the robot has none)."""
    feet = False
    if roles.feet:
        for k, m in enumerate(rec.messages([roles.feet])):
            feet = has_foot_terrain(m.msg, robot)
            if feet or k + 1 >= FEET_PEEK:
                break
    present = {"inertial": roles.imu is not None, "joints": roles.joints is not None, "feet": feet}
    return {g: present[g] for g in GROUP_NAMES}


def check_same_groups(paths: Sequence[str | Path], config: IngestConfig,
                      existing: tuple[str, dict[str, bool]] | None = None) -> None:
    """Refuse recordings (and, appending, the dataset `existing`: its name and groups) whose feature groups
    differ, naming one of each kind. A recording that cannot be read is left to fail in its own task."""
    kinds: dict[tuple[tuple[str, bool], ...], list[str]] = {}
    if existing is not None:
        kinds[tuple(sorted(existing[1].items()))] = [existing[0]]
    for path in paths:
        try:
            with open_recording(path) as rec:
                groups = expected_groups(rec, resolve(rec, config.topics, config.robot), config.robot)
        except WorkbenchError:
            continue
        kinds.setdefault(tuple(sorted(groups.items())), []).append(str(path))
    if len(kinds) < 2:
        return
    listing = " vs ".join(f"{_names(names)} ({groups_text(dict(groups))})" for groups, names in kinds.items())
    raise WorkbenchError(f"the recordings' feature groups differ, so they cannot form one dataset: {listing}; "
                         "ingest each kind into a dataset of its own")


def _names(names: list[str]) -> str:
    shown = ", ".join(names[:3])
    return shown if len(names) <= 3 else f"{shown} and {len(names) - 3} more"
