"""A recording opened for review: its streams and calibration (ingest's pass one), and its samples scored the
way ingest and adapt make them (footprint patches paired with proprioceptive features)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..ingest.calibration import Calibration, calibrate
from ..ingest.config import IngestConfig
from ..ingest.patches import extract_patches
from ..ingest.sampling import plan_samples
from ..ingest.streams import Streams, read_streams
from ..ingest.topics import Roles, resolve
from ..ingest.windows import proprio_features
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

    def __len__(self) -> int:
        return len(self.t_ns)


def open_source(path: str | Path, config: IngestConfig) -> Source:
    rec = open_recording(path)
    roles = resolve(rec, config.topics)
    streams = read_streams(rec, roles)
    calib, notes = calibrate(streams, config.camera_fallback, config.ground_z)
    return Source(Path(path), rec, roles, streams, calib, config, list(rec.warnings) + streams.notes + notes)


def log_samples(src: Source) -> LogSamples:
    """The log's samples as ingest would write them (none if the robot never moved far enough)."""
    cfg = src.config
    plan, _ = plan_samples(src.streams, src.calib, cfg.sampling, cfg.gaps, cfg.ground_z)
    feats, usable, _ = proprio_features(src.streams, plan.t, cfg.features, cfg.gaps)
    keep = np.flatnonzero(usable)
    plan = dataclasses.replace(plan, **{f.name: getattr(plan, f.name)[keep] for f in dataclasses.fields(plan)})
    n, v = plan.frames.shape
    px = cfg.sampling.patch_px
    patches = np.zeros((n, v, px, px, 3), np.uint8)
    views = np.zeros((n, v), bool)

    def emit(i: int, p: np.ndarray, ok: np.ndarray) -> None:
        patches[i], views[i] = p, ok

    if n:
        extract_patches(src.rec, src.roles.camera, src.roles.camera_type, src.streams.camera_log_order, plan,
                        src.calib, px, emit)
    return LogSamples(plan.t, plan.x, plan.y, plan.speed, patches, views, feats[keep])
