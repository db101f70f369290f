"""A recording opened for review: its streams and calibration (ingest's pass one), and its samples scored the
way ingest and adapt make them (footprint patches paired with proprioceptive features)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..ingest.calibration import Calibration, calibrate
from ..ingest.config import IngestConfig
from ..ingest.patches import extract_patches
from ..ingest.samples import usable_samples
from ..ingest.streams import Streams, read_streams
from ..ingest.topics import Roles, resolve
from ..ros.reader import Recording, open_recording


@dataclass
class Source:
    path: Path
    rec: Recording
    roles: Roles
    streams: Streams
    calib: Calibration
    config: IngestConfig
    notes: list[str]


@dataclass
class LogSamples:
    t_ns: np.ndarray  # (N,) capture time of the moment the robot stands on the patch
    x: np.ndarray
    y: np.ndarray
    speed: np.ndarray
    patches: np.ndarray  # (N, V, S, S, 3) RGB
    views: np.ndarray  # (N, V) bool
    features: np.ndarray  # (N, F)
    feature_names: list[str]

    def __len__(self) -> int:
        return len(self.t_ns)


def open_source(path: str | Path, config: IngestConfig) -> Source:
    """The recording at `path`, open (the caller closes `Source.rec`), with its streams read and calibrated."""
    rec = open_recording(path)
    try:
        roles = resolve(rec, config.topics, config.robot)
        streams = read_streams(rec, roles, config.robot)
        calib, notes = calibrate(streams, config.camera_fallback, config.ground_z)
    except BaseException:
        rec.close()
        raise
    return Source(Path(path), rec, roles, streams, calib, config, list(rec.warnings) + streams.notes + notes)


def log_samples(src: Source) -> LogSamples:
    """The log's samples as ingest would write them (none if the robot never moved far enough)."""
    cfg = src.config
    usable = usable_samples(src.streams, src.calib, cfg)
    plan = usable.plan
    n, v = plan.frames.shape
    px = cfg.sampling.patch_px
    patches = np.zeros((n, v, px, px, 3), np.uint8)
    views = np.zeros((n, v), bool)

    def emit(i: int, p: np.ndarray, ok: np.ndarray) -> None:
        patches[i], views[i] = p, ok

    if n:
        extract_patches(src.rec, src.roles.camera, src.roles.camera_type, src.streams.camera_log_order, plan,
                        src.calib, px, emit)
    return LogSamples(plan.t, plan.x, plan.y, plan.speed, patches, views, usable.features, usable.feature_names)
