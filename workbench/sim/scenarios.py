"""The named scenarios `workbench simulate` can record: single-terrain walks and the three evaluation worlds."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import WorkbenchError
from .terrains import PHYSICS
from .world import Region


@dataclass(frozen=True)
class Scenario:
    """A named walk or evaluation world that `workbench simulate` can record."""

    name: str
    description: str
    background: str  # terrain everywhere no region covers
    regions: tuple[Region, ...] = ()
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)  # x, y, yaw
    goal: tuple[float, float] | None = None  # evaluation worlds have one; walks meander
    route: tuple[tuple[float, float], ...] = ()  # the recorded walk follows this, if given
    shadows: bool = False  # tree shadows by default
    obstacles: tuple[tuple[float, float, float], ...] = ()  # trees (x, y, radius)
    duration: float = 15.0  # default recording length, s


_WALKS = {
    "concrete": "light grey concrete with joints and cracks; smooth and firm (known)",
    "grass": "green grass; soft, feet sink 2-4 cm (known)",
    "marble_rocks": "large pale marble rocks; rough, irregular footholds (known)",
    "pebble_pavement": "multicoloured pebbles in mortar; looks new, feels like concrete (novel)",
    "bush": "dark green leafy clumps; looks new, feels like marble rocks (novel)",
    "mud": "glossy brown mud; looks new, feels like nothing known (novel)",
    "dirt": "packed brown trail dirt; looks new, feels like concrete (the trail's)",
    "gravel": "loose grey-beige gravel; looks new, feels like concrete (the trail's)",
    "mulch": "reddish-brown wood-chip mulch; looks new, feels like grass (the trail's)",
}

SCENARIOS: dict[str, Scenario] = {name: Scenario(name, f"walk on {desc}", name) for name, desc in _WALKS.items()}
assert set(SCENARIOS) == set(PHYSICS)

_ENV1_PATH = ((0.0, 0.0), (3.0, -2.5), (8.0, -3.5), (13.0, -3.5), (17.5, -2.5), (20.0, 0.0))
_ENV2_PATH = ((0.0, 0.0), (3.0, 2.5), (8.0, 3.2), (13.0, 3.2), (17.5, 2.5), (20.0, 0.0))
_ENV3_PATH = ((0.0, 0.0), (3.5, 2.6), (10.0, 2.8), (16.5, 2.6), (20.0, 0.0))

SCENARIOS.update({
    "env1": Scenario(
        "env1", "evaluation world 1: a concrete path around marble rocks in grass (all terrains known)", "grass",
        (Region("concrete", "band", _ENV1_PATH, 1.6),
         Region("marble_rocks", "blob", ((6.5, 0.3), (10.0, -0.2), (13.5, 0.4)), 1.6)),
        goal=(20.0, 0.0), route=_ENV1_PATH, duration=30.0),
    "env2": Scenario(
        "env2", "evaluation world 2: a pebble-pavement path beside grass (pebble pavement is novel)", "grass",
        (Region("pebble_pavement", "band", _ENV2_PATH, 1.6),),
        goal=(20.0, 0.0), route=_ENV2_PATH, duration=30.0),
    "env3": Scenario(
        "env3", "evaluation world 3: a shadowed concrete walk with bushes (bush is novel)", "grass",
        (Region("concrete", "band", _ENV3_PATH, 1.6),
         Region("bush", "blob", ((7.0, 0.0), (10.5, 0.4), (14.0, -0.2), (10.0, -2.0)), 1.3)),
        goal=(20.0, 0.0), route=_ENV3_PATH, shadows=True,
        obstacles=((6.0, 4.6, 0.4), (11.0, 5.0, 0.5), (15.5, 4.5, 0.4)), duration=30.0),
})


def scenario(name: str) -> Scenario:
    try:
        return SCENARIOS[name]
    except KeyError:
        raise WorkbenchError(f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}") from None
