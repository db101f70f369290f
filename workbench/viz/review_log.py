"""The rerun side of a recording review: statics, time series, then one pass over the camera frames."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import rerun as rr

from ..geometry import to_world
from ..ingest.patches import decode_image
from ..plan.costmap import cost_map
from . import blueprint, colors, frames
from .review_scene import ReviewScene, ReviewSummary, camera_stride, review_frames
from .scene import SPACES, log_spaces
from .sink import CAPTURE_TIME, RrdSink

Color = tuple[int, int, int]


def _ts(t_ns: np.ndarray) -> np.ndarray:
    return np.asarray(t_ns, np.int64).astype("datetime64[ns]")


def jpeg(rgb: np.ndarray, quality: int) -> rr.EncodedImage:
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg")


def camera_image(msg: Any, msgtype: str, *, quality: int = 85) -> rr.EncodedImage | None:
    """The recording's own compressed bytes where it has them (no re-encoding), else the frame as JPEG."""
    if msgtype.endswith("CompressedImage"):
        data = bytes(msg.data)
        media = "image/png" if data[:4] == b"\x89PNG" else "image/jpeg" if data[:2] == b"\xff\xd8" else None
        if media:
            return rr.EncodedImage(contents=data, media_type=media)
    bgr = decode_image(msg, msgtype)
    return None if bgr is None else jpeg(bgr[..., ::-1], quality)


@dataclass
class _Canvas:
    """Where a review draws: the rerun stream, the scene, the reduced BEV geometry and the recorded path."""

    rec: rr.RecordingStream
    scene: ReviewScene
    geo: frames.Geometry
    track: frames.Track


def _series(rec: rr.RecordingStream, path: str, t_ns: np.ndarray, frame: np.ndarray, values: np.ndarray, *,
            name: str, color: Color, width: float = 1.5) -> None:
    rec.log(path, rr.SeriesLines(names=name, colors=color, widths=width), static=True)
    if len(values):
        rec.send_columns(path, indexes=[rr.TimeColumn(CAPTURE_TIME, timestamp=_ts(t_ns)),
                                        rr.TimeColumn("frame", sequence=frame)],
                         columns=rr.Scalars.columns(scalars=np.asarray(values, np.float64)))


def _top(novelty: np.ndarray, tau: float | None) -> float | None:
    values = np.concatenate([novelty[np.isfinite(novelty)], [tau] if tau is not None else []])
    return float(values.max()) if len(values) and values.max() > 0 else None


def _bounds(xy: np.ndarray, margin: float) -> tuple[float, float, float, float] | None:
    if not len(xy):
        return None
    (x0, y0), (x1, y1) = xy.min(0) - margin, xy.max(0) + margin
    return float(x0), float(x1), float(y0), float(y1)


def write_review(scene: ReviewScene, out: str | Path | None, *, spawn: bool = False,
                 progress: Callable[[float], None] | None = None) -> ReviewSummary:
    """Write `scene` to `out` (.rrd, renamed into place once complete) or a spawned viewer; `progress(fraction)`
    as the reviewed frames go by."""
    src, models = scene.src, scene.models
    st = src.streams
    reviewed = review_frames(st.camera_t, scene.cfg.rate_hz)
    geo = frames.geometry(src, scene.cfg.scale)
    track = frames.Track.of(st.odom)
    whole = track.path_until(st.odom.t[-1]) * [1, -1]
    bp = blueprint.recording([(m.id, m.short) for m in models],
                             [(p.entity, f"{p.cluster}: no match — label it") for p in scene.pending],
                             _top(scene.novelty, scene.tau), _bounds(whole, margin=2.0), geo.size)
    sink = RrdSink(out, "workbench_review", bp, spawn=spawn)
    with sink:
        c = _Canvas(sink.rec, scene, geo, track)
        c.rec.log("review", rr.TextDocument(_describe(scene), media_type="text/markdown"), static=True)
        for m, s, pr, kp in zip(models, scene.scored, scene.projs, scene.known_phi):
            log_spaces(c.rec, m, pr, scene.known, kp)
            for space in SPACES:
                c.rec.log(f"latent/{m.id}/{space}/log", rr.Points3D(pr[space](s.phi[space]), colors=s.colors,
                                                                     radii=0.015), static=True)
        for p in scene.pending:  # static: the operator looks at them whatever the time
            c.rec.log(p.entity, rr.Image(p.grid), static=True)
        _log_series(c)
        _log_events(c)
        c.rec.log("world/recorded_path", rr.LineStrips2D([whole], colors=(90, 90, 90), radii=0.02),
                  static=True)
        stride, logged = _log_camera(c, reviewed, progress=progress)
        summary = ReviewSummary(str(src.path), (st.end_ns - st.start_ns) / 1e9, len(st.camera_t), stride, logged,
                                [int(k) for k in reviewed], len(scene.samples), [m.name for m in models], scene.tau,
                                notes=scene.notes, pending=[(p.cluster, p.n_samples, p.command) for p in scene.pending])
        summary.bytes = sink.close()
    return summary


def _log_series(c: _Canvas) -> None:
    """Per model u_vis and u_pro, the first model's novelty and τ per sample; the speed per camera frame."""
    scene, rec = c.scene, c.rec
    samples, cam_t = scene.samples, scene.src.streams.camera_t
    n_frames = len(cam_t)
    sample_frame = (np.searchsorted(cam_t, samples.t_ns, side="right") - 1).clip(0, max(n_frames - 1, 0))
    for i, (m, s) in enumerate(zip(scene.models, scene.scored)):
        color = colors.model_color(i)
        _series(rec, f"timeseries/u_vis/{m.id}", samples.t_ns, sample_frame, s.u_vis, name=m.short, color=color)
        _series(rec, f"timeseries/u_pro/{m.id}", samples.t_ns, sample_frame, s.u_pro, name=m.short, color=color)
    _series(rec, "timeseries/novelty/score", samples.t_ns, sample_frame, scene.novelty,
            name=f"(u_vis − u_pro)² · {scene.models[0].short}", color=colors.NOVELTY)
    if scene.tau is not None:  # on the score's axis, so where the score crosses it reads off the plot
        _series(rec, "timeseries/novelty/threshold", samples.t_ns, sample_frame, np.full(len(samples), scene.tau),
                name=f"τ = {scene.tau:.3g}", color=colors.THRESHOLD, width=3.0)
    half = np.int64(0.25e9)
    (x0, x1), (y0, y1) = (v.reshape(2, -1) for v in c.track.pose(np.concatenate([cam_t - half, cam_t + half]))[:2])
    _series(rec, "timeseries/speed", cam_t, np.arange(n_frames), np.hypot(x1 - x0, y1 - y0) / 0.5, name="speed",
            color=colors.SPEED)


def _log_events(c: _Canvas) -> None:
    """Text entries at their times: the novel stretches, and each model's adaptation decisions."""
    scene = c.scene
    st = scene.src.streams
    cam_t = st.camera_t
    events = [(a, "WARN", f"{scene.models[0].name}: novelty above τ from {a:.1f} s to {b:.1f} s")
              for a, b in scene.stretches]
    events += [e for s in scene.scored for e in s.events]
    for t, level, text in sorted(events, key=lambda e: e[0]):
        t_ns = st.start_ns + int(t * 1e9)
        c.rec.set_time(CAPTURE_TIME, timestamp=np.datetime64(t_ns, "ns"))
        c.rec.set_time("frame", sequence=int(np.searchsorted(cam_t, t_ns, side="right") - 1) if len(cam_t) else 0)
        c.rec.log("events", rr.TextLog(text, level=level))


def _log_camera(c: _Canvas, reviewed: np.ndarray, *, progress: Callable[[float], None] | None) -> tuple[int, int]:
    """One pass over the camera frames in log order: every n-th frame's image (within the camera's share of the
    file), and at the `reviewed` ones the BEV, cost maps and plans. Returns (n, frames logged)."""
    src, cfg = c.scene.src, c.scene.cfg
    st = src.streams
    cam_t = st.camera_t
    n_frames = len(cam_t)
    review_set = {int(k) for k in reviewed}
    messages = src.rec.messages([src.roles.camera])
    head = list(itertools.islice(messages, 30))
    fps = (n_frames - 1) / max((cam_t[-1] - cam_t[0]) / 1e9, 1e-9) if n_frames > 1 else 0.0
    sizes = [len(bytes(m.msg.data)) for m in head]
    stride = camera_stride(sizes, fps, cfg.camera_mb_per_min)
    sorted_of_log = np.empty_like(st.camera_log_order)
    sorted_of_log[st.camera_log_order] = np.arange(n_frames)
    logged, prev_t = 0, None
    ctype = src.roles.camera_type
    for log_idx, m in enumerate(itertools.chain(head, messages)):
        k = int(sorted_of_log[log_idx])
        if k % stride and k not in review_set:
            continue
        c.rec.set_time("frame", sequence=k)
        c.rec.set_time(CAPTURE_TIME, timestamp=np.datetime64(int(cam_t[k]), "ns"))
        if k % stride == 0:
            img = camera_image(m.msg, ctype)
            if img is not None:
                c.rec.log("camera/image", img)
                logged += 1
        if k in review_set:
            bgr = decode_image(m.msg, ctype)
            if bgr is not None:
                _review_frame(c, t_ns=int(cam_t[k]), after=prev_t, rgb=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
            prev_t = int(cam_t[k])
            if progress:
                progress(len([r for r in reviewed if r <= k]) / len(reviewed))
    return stride, logged


def _review_frame(c: _Canvas, *, t_ns: int, after: int | None, rgb: np.ndarray) -> None:
    """The BEV, each model's cost map and plan, the robot and the current samples at the frame of `t_ns`; the
    current samples are those since the reviewed frame at `after` (from the start if None)."""
    rec, geo, track, scene, cfg = c.rec, c.geo, c.track, c.scene, c.scene.cfg
    bev = geo.proj.project(rgb)
    rec.log("bev/image", jpeg(frames.bev_image(geo, bev), cfg.jpeg_quality))
    goal = track.goal(t_ns, cfg.lookahead_m)
    vel = track.velocity(t_ns)
    rec.log("plan/goal", rr.Points2D([frames.to_pixels(geo, goal)], colors=colors.GOAL, radii=6))
    x, y, yaw = (float(v) for v in track.pose(t_ns))
    rec.log("world/path", rr.LineStrips2D([track.path_until(t_ns) * [1, -1]], colors=(255, 220, 0), radii=0.04))
    rec.log("world/robot", rr.Arrows2D(origins=[[x, -y]], vectors=[[0.6 * np.cos(yaw), -0.6 * np.sin(yaw)]],
                                       colors=(255, 220, 0), radii=0.05))
    sample_t = scene.samples.t_ns
    now = sample_t <= t_ns if after is None else (sample_t > after) & (sample_t <= t_ns)
    for i, (m, s, pr) in enumerate(zip(scene.models, scene.scored, scene.projs)):
        cmap = cost_map(m.model, bev, geo.proj, frac=geo.frac)
        p = frames.plan_frame(cmap, goal, vel, cfg.plan_dt)
        rec.log(f"cost/{m.id}/image", jpeg(frames.cost_image(geo, cmap), cfg.jpeg_quality))
        color = colors.model_color(i)
        pick = frames.pick_arcs(p, cfg.max_arcs)
        rec.log(f"plan/{m.id}/candidates", rr.LineStrips2D(frames.to_pixels(geo, p.arcs[pick, :, :2]),
                                                           colors=(*color, 90), radii=0.6))
        chosen = p.arcs[p.best, :, :2] if p.best >= 0 else np.zeros((0, 2))
        rec.log(f"plan/{m.id}/chosen", rr.LineStrips2D([frames.to_pixels(geo, chosen)], colors=color, radii=2.5))
        # The command as a label of its own entity, centred just below the image, where it reads (over the coloured
        # map it did not, and a corner clipped it). The cost view shows it; the shared BEV view (both models' arcs)
        # leaves it out so two labels never sit on each other.
        w, h = geo.size
        rec.log(f"plan/{m.id}/command", rr.Points2D([[0.5 * w, 1.08 * h]], colors=color, radii=0.5,
                                                    labels=f"v {p.command[0]:.2f} m/s · ω {p.command[1]:.2f} rad/s"))
        rec.log(f"world/plan/{m.id}", rr.LineStrips2D([to_world(chosen, x, y, yaw) * [1, -1]], colors=color,
                                                      radii=0.04))
        for space in SPACES:
            rec.log(f"latent/{m.id}/{space}/current", rr.Points3D(pr[space](s.phi[space][now]),
                                                                  colors=colors.CURRENT, radii=0.04))


def _describe(scene: ReviewScene) -> str:
    lines = [f"# Review of `{scene.src.path}`", "", "Models:"] + [f"- **{m.name}**: `{m.path}`" for m in scene.models]
    lines += ["", f"BEV and cost views: magenta dot = the planner's goal, where the robot was "
              f"{scene.cfg.lookahead_m:g} m further along the recorded path; each model's chosen arc in its colour, "
              "its command (v, ω) at the arc's end.",
              "World view: x right, y up (the odometry frame seen from above).",
              "Latent spaces: PCA to 3-D fitted on the known data; grey = log samples, orange = flagged novel, "
              "decision colours = adaptation clusters (magenta: no match), yellow = the current frame's samples."]
    for p in scene.pending:
        lines += ["", f"**{p.cluster}** feels like no known terrain ({p.n_samples} samples here; its patches are "
                  "beside the camera). To answer for it:", "", f"    {p.command}"]
    if scene.notes:
        lines += ["", "Notes:"] + [f"- {n}" for n in scene.notes]
    return "\n".join(lines)
