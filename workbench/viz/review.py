"""A recording review: camera, BEV, cost maps and plans frame by frame, time series and latent spaces, for one
model or two side by side; the computation is plain functions, the rerun calls sit in `review_log.write_review`."""

from __future__ import annotations

import shlex
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..adapt import novelty as N
from ..models.data import check_features, ingest_config_of, is_base
from . import colors
from .dataset_review import patch_grid
from .review_log import write_review
from .review_scene import Pending, ReviewConfig, ReviewScene, ReviewSummary, Scored
from .scene import Known, Reviewed, embed, fit_spaces, known_data, load_models, same_source
from .source import LogSamples, log_samples, open_source

__all__ = ["ReviewConfig", "ReviewSummary", "review_recording", "score", "threshold"]

DEFAULT_CONFIG = ReviewConfig()
NoveltyOf = Callable[[N.Scores], tuple[np.ndarray, np.ndarray]]  # scores -> (smoothed novelty, flagged novel)


def score(models: list[Reviewed], samples: LogSamples, time_s: np.ndarray, path: Path, tau_of: NoveltyOf
          ) -> list[Scored]:
    """Each model's utilities and embeddings of the log's samples; `tau_of(scores)` gives the first model's
    smoothed novelty and which samples it flags."""
    out: list[Scored] = []
    for m in models:
        if len(samples):
            check_features(m.model, samples.feature_names, path)
        sc = N.scores(m.model, samples.patches, samples.views, samples.features)
        if not out:
            novelty, novel = tau_of(sc)
        cols = np.tile(np.array(colors.UNLABELED, np.uint8), (len(samples), 1))
        cols[novel] = colors.NOVEL
        events = []
        for c in m.clusters:
            for r in c.time_ranges:
                if not same_source(r.source, path):
                    continue
                inside = (time_s >= r.start_s) & (time_s <= r.end_s)
                cols[inside] = colors.decision_color(c)
                level = "INFO" if c.decision == "extrapolated" else "WARN"
                events.append((r.start_s, level, f"{m.name}: {c.name} begins: {c.decision}; {c.reason}"))
                events.append((r.end_s, "DEBUG", f"{m.name}: {c.name} ends"))
        # Ingest fills the valid views first, so view 0 (what N.scores keeps) is a real patch.
        out.append(Scored(sc.u_vis, sc.u_pro, {"phi_vis": sc.phi_vis, "phi_pro": sc.phi_pro}, cols, events,
                          novelty, novel))
    return out


def pending_labels(models: list[Reviewed], samples: LogSamples, time_s: np.ndarray, path: Path) -> list[Pending]:
    """Each `no_match` cluster of a reviewed PATERN⁺ that lies in this recording: a grid of its samples' patches
    and the `workbench label` command that answers for it."""
    out = []
    for m in models:
        ranked = [t for g in (m.model.meta.base_preferences or m.model.meta.preferences) for t in g]
        for c in m.clusters:
            if c.decision != "no_match":
                continue
            inside = np.zeros(len(samples), bool)
            for r in c.time_ranges:
                if same_source(r.source, path):
                    inside |= (time_s >= r.start_s) & (time_s <= r.end_s)
            if not inside.any():
                continue
            command = shlex.join(["workbench", "label", m.path, "--cluster", c.name, "--as", "TERRAIN", "--by",
                                  "YOUR_NAME", "--out", f"{m.path.rstrip('/')}-labeled"])
            command += f"   (TERRAIN: one of {', '.join(ranked)}; or --rank N instead of --as)"
            out.append(Pending(m.id, c.name, int(inside.sum()), patch_grid(samples.patches[inside],
                                                                           samples.views[inside]), command))
    return out


def threshold(models: list[Reviewed], known: Known | None, novelty_cfg: N.NoveltyConfig) -> tuple[float | None, str]:
    """τ on (u_vis − u_pro)² of the first model: from a PATERN⁺ model's adaptation (calibrated on its base),
    else calibrated here on the known data."""
    for m in models:
        ad = m.adaptation
        if ad is not None and is_base(ad, models[0].path):
            return float(ad.calibration.tau_u), f"τ from {m.name}'s adaptation"
    if known is None:
        return None, "no novelty threshold: no known data to calibrate it on"
    sc = N.scores(models[0].model, known.patches, known.views, known.features)
    cal = N.calibrate(models[0].model, sc, known.labels, known.source, known.time_s, novelty_cfg)
    return cal.tau_u, "τ calibrated on the known data"


def review_recording(source: str, model_paths: list[str], out: str | Path | None, cfg: ReviewConfig = DEFAULT_CONFIG,
                     *, known_paths: list[str] | None = None, spawn: bool = False,
                     progress: Callable[[float], None] | None = None) -> ReviewSummary:
    """Write a rerun review of a recording under one or two models, as `workbench review` does.

    Args:
        source: the recording (any format `open_recording` reads).
        model_paths: one model folder, or two (PATERN⁻ and PATERN⁺) side by side.
        out: the `.rrd` file to write; None with `spawn`.
        cfg: how often BEV, cost maps and plans are made, and the camera's budget.
        known_paths: the known datasets shown in the latent spaces (default: the model's own, where they exist).
        spawn: stream to a new viewer instead of a file.
        progress: called with the fraction done.

    Returns:
        What was logged (`describe()` prints it), with notes and the labels a no_match cluster waits for.

    Raises:
        WorkbenchError: for a recording or model that cannot be read, or data the model cannot score.
    """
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

        def tau_of(sc: N.Scores) -> tuple[np.ndarray, np.ndarray]:
            nov = N.smooth(sc.disagreement, np.zeros(len(samples), int), time_s, ncfg.smooth)
            return nov, (nov > tau if tau is not None else np.zeros(len(samples), bool))

        scored = score(models, samples, time_s, src.path, tau_of)
        novel = scored[0].novel
        known_phi = [embed(m.model, known.patches, known.views, known.features) if known else None for m in models]
        projs = [fit_spaces(m, kp, s.phi) for m, kp, s in zip(models, known_phi, scored)]
        stretches = [(time_s[a], time_s[b - 1]) for _, a, b in N.stretches(novel, np.zeros(len(novel), int), time_s)
                     if b - a >= ncfg.min_stretch]
        scene = ReviewScene(src=src, samples=samples, time_s=time_s, models=models, scored=scored, projs=projs,
                            known=known, known_phi=known_phi, tau=tau, stretches=stretches, cfg=cfg, notes=notes,
                            pending=pending_labels(models, samples, time_s, src.path))
        return write_review(scene, out, spawn=spawn, progress=progress)
    finally:
        src.rec.close()  # also when something above fails
