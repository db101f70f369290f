"""A recording review: camera, BEV, cost maps and plans frame by frame, time series and latent spaces, for one
model or two side by side; the computation is plain functions, the rerun calls sit in `write_review`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from ..adapt import novelty as N
from ..adapt.pipeline import ingest_config_of
from ..errors import WorkbenchError
from .scene import Reviewed, embed, fit_spaces, known_data, load_models
from .source import LogSamples, log_samples, open_source


@dataclass(frozen=True)
class ReviewConfig:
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
class ReviewSummary:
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

    def describe(self) -> str:
        mb_min = self.bytes / 1e6 / max(self.duration_s / 60, 1e-9)
        every = f" (one in {self.camera_stride}, to stay small)" if self.camera_stride > 1 else ""
        return (f"review of {self.source} ({self.duration_s:.1f} s) with {' vs '.join(self.models)}: "
                f"{self.n_camera_logged} of {self.n_camera_frames} camera frames{every}; "
                f"{len(self.review_frames)} frames with BEV, cost maps and plans; {self.n_samples} samples; "
                f"{self.bytes / 1e6:.1f} MB ({mb_min:.1f} MB per minute of log)")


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


def same_source(name: str, path: Path) -> bool:
    """Whether an adaptation report's source name (SOURCE or SOURCE:recording) is this recording."""
    for cand in (name, name.rsplit(":", 1)[-1]):
        p = Path(cand)
        if p.exists() and p.resolve() == path.resolve():
            return True
    return Path(name.rsplit(":", 1)[-1]).name == path.name  # written elsewhere: the file name still tells


def score(models: list[Reviewed], samples: LogSamples, time_s: np.ndarray, path: Path, tau_of) -> list[Scored]:
    """Each model's utilities and embeddings of the log's samples; `tau_of(scores)` gives the first model's
    smoothed novelty and which samples it flags."""
    from . import colors

    out = []
    for m in models:
        if len(samples) and samples.features.shape[1] != m.model.n_features:
            raise WorkbenchError(f"the model and the recording have different feature schemas "
                                 f"({m.model.n_features} vs {samples.features.shape[1]} features)", path)
        sc = N.scores(m.model, samples.patches, samples.views, samples.features)
        if not out:
            novelty, novel = tau_of(sc)
        cols = np.tile(np.array(colors.UNLABELED, np.uint8), (len(samples), 1))
        cols[novel] = colors.NOVEL
        events = []
        for c in (m.adaptation or {}).get("clusters", []):
            for r in c["time_ranges"]:
                if not same_source(r["source"], path):
                    continue
                inside = (time_s >= r["start_s"]) & (time_s <= r["end_s"])
                cols[inside] = colors.decision_color(c)
                level = "INFO" if c["decision"] == "extrapolated" else "WARN"
                events.append((r["start_s"], level, f"{m.name}: {c['name']} begins: {c['decision']}; {c['reason']}"))
                events.append((r["end_s"], "DEBUG", f"{m.name}: {c['name']} ends"))
        # Ingest fills the valid views first, so view 0 (what N.scores keeps) is a real patch.
        out.append(Scored(sc.u_vis, sc.u_pro, {"phi_vis": sc.phi_vis, "phi_pro": sc.phi_pro}, cols, events,
                          novelty, novel))
    return out


def threshold(models: list[Reviewed], known, novelty_cfg: N.NoveltyConfig) -> tuple[float | None, str]:
    """τ on (u_vis − u_pro)² of the first model: from a PATERN⁺ model's adaptation (calibrated on its base),
    else calibrated here on the known data."""
    for m in models:
        ad = m.adaptation
        if ad and Path(ad.get("base_model", "")).name == Path(models[0].path).name:
            return float(ad["calibration"]["tau_u"]), f"τ from {m.name}'s adaptation"
    if known is None:
        return None, "no novelty threshold: no known data to calibrate it on"
    sc = N.scores(models[0].model, known.patches, known.views, known.features)
    cal = N.calibrate(models[0].model, sc, known.labels, known.source, known.time_s, novelty_cfg)
    return cal.tau_u, "τ calibrated on the known data"


def review_recording(source: str, model_paths: list[str], out: str | Path | None, cfg: ReviewConfig = ReviewConfig(),
                     known_paths: list[str] | None = None, spawn: bool = False,
                     progress: Callable[[float], None] | None = None) -> ReviewSummary:
    cfg.validate()
    models = load_models(model_paths)
    src = open_source(source, ingest_config_of(models[0].model))
    try:
        samples = log_samples(src)
        time_s = (samples.t_ns - src.streams.start_ns) / 1e9
        known, notes = known_data(models, known_paths, cfg.known_per_terrain)
        ncfg = N.NoveltyConfig()
        tau, how = threshold(models, known, ncfg)
        notes = src.notes + notes + [how]

        def tau_of(sc):
            nov = N.smooth(sc.disagreement, np.zeros(len(samples), int), time_s, ncfg.smooth)
            return nov, (nov > tau if tau is not None else np.zeros(len(samples), bool))

        scored = score(models, samples, time_s, src.path, tau_of)
        novelty, novel = scored[0].novelty, scored[0].novel
        known_phi = [embed(m.model, known.patches, known.views, known.features) if known else None for m in models]
        projs = [fit_spaces(m, kp, s.phi) for m, kp, s in zip(models, known_phi, scored)]
        stretches = [(time_s[a], time_s[b - 1]) for _, a, b in N.stretches(novel, np.zeros(len(novel), int), time_s)
                     if b - a >= ncfg.min_stretch]
        from .review_log import write_review

        return write_review(src, models, samples, time_s, scored, novelty, tau, stretches, known, known_phi, projs,
                            out, spawn, cfg, notes, progress)
    finally:
        src.rec.close()  # also when something above fails
