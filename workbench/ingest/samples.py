"""The samples a recording yields, as ingest writes them and a review shows them: the poses Π plans along the path
that also have proprioception (feature windows with no gap), with their features and the features' names."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .calibration import Calibration
from .config import IngestConfig
from .features import feature_names
from .robot import GROUP_NAMES
from .sampling import SamplePlan, plan_samples
from .streams import Streams
from .windows import proprio_features


@dataclass
class UsableSamples:
    plan: SamplePlan  # only the usable poses
    features: np.ndarray  # (N, F) raw proprioceptive features
    feature_names: list[str]
    # feature group → present (inertial absent without an IMU, feet without terrain state, either where the robot
    # has none)
    groups: dict[str, bool]
    dropped: dict[str, int]  # poses left out, by reason

    def __len__(self) -> int:
        return len(self.features)


def usable_samples(streams: Streams, calib: Calibration, config: IngestConfig) -> UsableSamples:
    """Every planned pose with a camera view and a full proprioceptive window (none if the robot did not move)."""
    plan, dropped = plan_samples(streams, calib, config.sampling, config.gaps, config.ground_z)
    feats, usable, more = proprio_features(streams, plan.t, config.features, config.gaps)
    for k, v in more.items():
        dropped[k] = dropped.get(k, 0) + v
    keep = np.flatnonzero(usable)
    plan = dataclasses.replace(plan, **{f.name: getattr(plan, f.name)[keep] for f in dataclasses.fields(plan)})
    groups = {g: config.robot.has(g) and g not in streams.absent for g in GROUP_NAMES}
    names = feature_names(config.features, tuple(g for g, on in groups.items() if on), config.robot)
    assert not len(keep) or len(names) == feats.shape[1]
    return UsableSamples(plan, feats[keep], names, groups, dropped)
