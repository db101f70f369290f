"""Ingest: recordings → a labeled, paired vision/proprio dataset of one shard per recording, in input order; the
shards are written by any executor straight into the dataset being built, and kept for `resume` if some fail."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..datasets import DatasetWriter
from ..datasets.info import PatchInfo, SourceInfo
from ..datasets.stats import per_terrain_counts
from ..errors import WorkbenchError
from ..hashing import sha256
from ..ros.reader import open_recording
from . import labels as labelling
from .calibration import calibrate
from .config import IngestConfig
from .patches import extract_patches
from .robot import SPOT
from .samples import usable_samples
from .streams import read_streams
from .topics import resolve

NO_VIEW_DECODED = "no camera view of the patch decoded"  # a dropped sample's reason, beside sampling's


@dataclass(frozen=True)
class Labels:
    """How a recording's samples are labeled: one terrain, time ranges, or none (unlabeled)."""

    terrain: str | None = None  # the whole log is this terrain
    ranges: tuple[labelling.LabelRange, ...] | None = None  # or these time ranges (else unlabeled)
    path: str | None = None  # where the ranges came from, for messages


@dataclass
class ShardReport:
    """What ingesting one recording gave: samples per terrain, dropped poses, warnings."""

    path: str
    n_samples: int
    per_terrain: dict[str | None, int]  # None: unlabeled
    dropped: dict[str, int]
    warnings: list[str]
    seconds: float  # log duration


def ingest_recording(path: str | Path, out: Path, config: IngestConfig, labels: Labels, source_label: str,
                     progress: Callable[[str, float], None] | None = None) -> ShardReport:
    """Write the one-recording dataset of `path` to `out`; `progress(stage, fraction)` as it goes."""
    path = Path(path)
    with open_recording(path) as rec:  # a bag holds its files open until closed
        notes: list[str] = []  # the recording's own warnings go first, once both passes have added theirs
        roles = resolve(rec, config.topics, config.robot)
        streams = read_streams(rec, roles, config.robot)
        notes += streams.notes
        if progress:
            progress("read", 0.4)
        duration = (streams.end_ns - streams.start_ns) / 1e9
        if labels.ranges is not None:
            labelling.check_ranges_fit(list(labels.ranges), duration, labels.path, path)
        calib, cal_notes = calibrate(streams, config.camera_fallback, config.ground_z)
        notes += cal_notes
        usable = usable_samples(streams, calib, config)
        plan, feats, names, groups, dropped = (usable.plan, usable.features, usable.feature_names, usable.groups,
                                               usable.dropped)
        if len(usable) == 0:
            why = "; ".join(f"{k}: {v}" for k, v in dropped.items()) or "the robot did not move"
            raise WorkbenchError("no samples: no pose along the path has both a camera view and proprioception "
                                 f"({why})", path)
        time_s = (plan.t - streams.start_ns) / 1e9
        terrain = labelling.assign(time_s, labels.terrain, list(labels.ranges) if labels.ranges is not None else None)
        notes += [f"{group} features absent: {why}" for group, why in streams.absent.items()]
        n, v = plan.frames.shape
        patch = PatchInfo(size_px=config.sampling.patch_px, px_per_m=config.sampling.px_per_m)
        with DatasetWriter(out, n, v, names, groups, _config_dict(config), patch=patch) as writer:
            kept: list[int] = []  # the samples with a view that decoded, written compactly in sample order

            def emit(i: int, patches: np.ndarray, valid: np.ndarray) -> None:
                if valid.any():
                    writer.set_patches(len(kept), patches, valid)
                    kept.append(i)

            bad = extract_patches(rec, roles.camera, roles.camera_type, streams.camera_log_order, plan, calib,
                                  config.sampling.patch_px, emit,
                                  (lambda k: progress("patches", 0.4 + 0.6 * k / n)) if progress else None)
            if not kept:
                raise WorkbenchError(f"no samples: none of the {bad} camera frames on {roles.camera} that the "
                                     "samples need could be decoded", path)
            if len(kept) < n:  # a sample without one view is dropped, as one no camera frame saw
                dropped[NO_VIEW_DECODED] = n - len(kept)
                writer.keep_first(len(kept))
                keep = np.asarray(kept)
                plan = dataclasses.replace(plan, **{f.name: getattr(plan, f.name)[keep]
                                                    for f in dataclasses.fields(plan)})
                time_s, feats, terrain = time_s[keep], feats[keep], [terrain[i] for i in kept]
                n = len(kept)
            if bad:
                lost = f"; the {dropped[NO_VIEW_DECODED]} samples left without a view are dropped" \
                    if NO_VIEW_DECODED in dropped else ""
                notes.append(f"{roles.camera}: {bad} frames could not be decoded; their views are marked invalid{lost}")
            notes = [*rec.warnings, *notes]  # reading messages adds what it finds (a message that does not decode)
            writer.set_rows({
                "id": [f"{source_label}:{i}" for i in range(n)], "source": np.zeros(n, np.int32), "time_s": time_s,
                "stamp_ns": plan.t, "x": plan.x, "y": plan.y, "yaw": plan.yaw, "speed": plan.speed, "terrain": terrain,
                "features": feats,
            })
            writer.add_source(SourceInfo(path=str(path), size_bytes=_size(path), sha256=sha256(path), format=rec.format,
                                         duration_s=duration, n_samples=n, dropped=dict(sorted(dropped.items())),
                                         warnings=notes))
        return ShardReport(str(path), n, per_terrain_counts(terrain), dict(sorted(dropped.items())), notes, duration)


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file()) if path.is_dir() else path.stat().st_size


def _config_dict(config: IngestConfig) -> dict:
    d = dataclasses.asdict(config)
    if config.robot == SPOT:  # absent means Spot: Spot's datasets read as they did before robots were described
        del d["robot"]
    d["workbench_version"] = __version__
    return d


