"""What a recording review computes and hands to its rerun side (`review_log`): the settings, each model's scores,
the whole scene in one bundle; and what comes back: which camera frames are logged, and the summary."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import WorkbenchError
from .latent import Projection
from .scene import Known, Reviewed
from .source import LogSamples, Source


@dataclass(frozen=True)
class ReviewConfig:
    """How a review samples the log: rates, image scale, the planner's goal, the camera's budget."""

    rate_hz: float = 1.0  # BEV, cost maps and plans per second of log: ~30 ms per map and model bounds it
    camera_mb_per_min: float = 20.0  # camera JPEGs are thinned to every n-th frame beyond this
    scale: float = 0.5  # BEV-shaped images are logged at this fraction of the BEV's 150 px/m
    lookahead_m: float = 4.0  # the planner's goal: where the robot was this far further along its path
    plan_dt: float = 0.4  # the planning period whose dynamic window bounds the candidates (the evaluator's)
    max_arcs: int = 40  # candidate arcs drawn per model and frame
    known_per_terrain: int = 250  # known samples per terrain in the latent spaces
    jpeg_quality: int = 75  # for the BEV and cost images (camera frames keep the recording's own bytes)

    def validate(self) -> None:
        if not (self.rate_hz > 0 and self.camera_mb_per_min > 0 and 0 < self.scale <= 1):
            raise WorkbenchError(f"--rate must be positive, not {self.rate_hz}")


@dataclass
class Scored:
    """Per model, per log sample."""

    u_vis: np.ndarray
    u_pro: np.ndarray
    phi: dict[str, np.ndarray]
    colors: np.ndarray  # (N, 3) in the latent spaces: adaptation cluster decision, novel, or plain
    events: list[tuple[float, str, str]]  # (time s, level, text) of the model's adaptation decisions here
    novelty: np.ndarray  # the first model's smoothed (u_vis − u_pro)²
    novel: np.ndarray  # above τ


@dataclass
class Pending:
    """A cluster of this recording that a PATERN⁺ could not extrapolate: what an operator sees to answer for it,
    and the command that gives the answer."""

    model_id: str
    cluster: str
    n_samples: int  # of this recording inside the cluster's time ranges
    grid: np.ndarray  # (H, W, 3) RGB: those samples' patches
    command: str  # `workbench label ...` with the answer left to fill in

    @property
    def entity(self) -> str:
        return f"clusters/{self.model_id}/{self.cluster}"


@dataclass
class ReviewScene:
    """Everything a recording review logs: the opened recording and its samples, the models (parallel lists, in
    command-line order) with their scores and latent spaces, the known data, the novelty threshold, the settings."""

    src: Source
    samples: LogSamples
    time_s: np.ndarray  # (N,) each sample's seconds from the log's start
    models: list[Reviewed]
    scored: list[Scored]
    projs: list[dict[str, Projection]]  # per model: a projection per latent space
    known: Known | None
    known_phi: list[dict[str, np.ndarray] | None]  # per model: the known data's embeddings
    tau: float | None  # the novelty threshold, if there is one
    stretches: list[tuple[float, float]]  # (start s, end s) where the first model's novelty stays above τ
    cfg: ReviewConfig
    notes: list[str]
    pending: list[Pending] = field(default_factory=list)

    @property
    def novelty(self) -> np.ndarray:
        """The first model's smoothed (u_vis − u_pro)² per sample."""
        return self.scored[0].novelty


@dataclass
class ReviewSummary:
    """What a recording review logged, its notes and the labels it waits for."""

    source: str
    duration_s: float
    n_camera_frames: int  # in the recording
    camera_stride: int  # every n-th frame logged
    n_camera_logged: int
    review_frames: list[int]  # camera frame indices with BEV, cost maps and plans
    n_samples: int
    models: list[str]
    threshold: float | None
    bytes: int = 0
    notes: list[str] = field(default_factory=list)
    pending: list[tuple[str, int, str]] = field(default_factory=list)  # (cluster, samples here, label command)

    def describe(self) -> str:
        mb_min = self.bytes / 1e6 / max(self.duration_s / 60, 1e-9)
        every = f" (one in {self.camera_stride}, to stay small)" if self.camera_stride > 1 else ""
        lines = [f"review of {self.source} ({self.duration_s:.1f} s) with {' vs '.join(self.models)}: "
                 f"{self.n_camera_logged} of {self.n_camera_frames} camera frames{every}; "
                 f"{len(self.review_frames)} frames with BEV, cost maps and plans; {self.n_samples} samples; "
                 f"{self.bytes / 1e6:.1f} MB ({mb_min:.1f} MB per minute of log)"]
        for cluster, n, command in self.pending:
            lines += [f"cluster {cluster} ({n} samples here) feels like no known terrain; its patches are beside the "
                      f"camera. To answer for it:", f"  {command}"]
        return "\n".join(lines)


def review_frames(cam_t: np.ndarray, rate_hz: float) -> np.ndarray:
    """The first camera frame at or after each tick of `rate_hz`."""
    if len(cam_t) == 0:
        return np.zeros(0, int)
    ticks = np.arange(cam_t[0], cam_t[-1] + 1, 1e9 / rate_hz)
    return np.unique(np.searchsorted(cam_t, ticks).clip(0, len(cam_t) - 1))


def camera_stride(sizes: list[int], fps: float, budget_mb_per_min: float) -> int:
    """Every n-th camera frame so that the camera stays within its share of the file."""
    if not sizes or fps <= 0:
        return 1
    mb_per_min = float(np.mean(sizes)) * fps * 60 / 1e6
    return max(1, math.ceil(mb_per_min / budget_mb_per_min))
