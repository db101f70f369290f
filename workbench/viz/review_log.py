"""The rerun side of a recording review: statics, time series, then one pass over the camera frames."""

from __future__ import annotations

import itertools
from typing import Callable

import cv2
import numpy as np
import rerun as rr

from ..geometry import to_world
from ..ingest.patches import decode_image
from ..plan.costmap import cost_map
from . import blueprint, colors, frames
from .scene import SPACES, log_spaces
from .sink import RrdSink

MODEL_COLORS = [(40, 120, 255), (255, 255, 255), (255, 160, 0)]  # chosen trajectory per model


def _ts(t_ns) -> np.ndarray:
    return np.asarray(t_ns, np.int64).astype("datetime64[ns]")


def jpeg(rgb: np.ndarray, quality: int) -> rr.EncodedImage:
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
    return rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg")


def camera_image(msg, msgtype: str, quality: int = 85) -> rr.EncodedImage | None:
    """The recording's own compressed bytes where it has them (no re-encoding), else the frame as JPEG."""
    if msgtype.endswith("CompressedImage"):
        data = bytes(msg.data)
        media = "image/png" if data[:4] == b"\x89PNG" else "image/jpeg" if data[:2] == b"\xff\xd8" else None
        if media:
            return rr.EncodedImage(contents=data, media_type=media)
    bgr = decode_image(msg, msgtype)
    return None if bgr is None else jpeg(bgr[..., ::-1], quality)


def _series(rec, path: str, t_ns, frame, values, name: str, color) -> None:
    rec.log(path, rr.SeriesLines(names=name, colors=color), static=True)
    if len(values):
        rec.send_columns(path, indexes=[rr.TimeColumn("log_time", timestamp=_ts(t_ns)),
                                        rr.TimeColumn("frame", sequence=frame)],
                         columns=rr.Scalars.columns(scalars=np.asarray(values, np.float64)))


def write_review(src, models, samples, time_s, scored, novelty, tau, stretches, known, known_phi, projs, out, spawn,
                 cfg, notes, progress: Callable[[float], None] | None = None):
    from .review import ReviewSummary, camera_stride, review_frames

    st = src.streams
    cam_t = st.camera_t
    n_frames = len(cam_t)
    reviewed = review_frames(cam_t, cfg.rate_hz)
    review_set = set(int(k) for k in reviewed)
    geo = frames.geometry(src, cfg.scale)
    track = frames.Track.of(st.odom)
    sample_frame = (np.searchsorted(cam_t, samples.t_ns, side="right") - 1).clip(0, max(n_frames - 1, 0))
    bp = blueprint.recording([(m.id, m.name) for m in models])
    sink = RrdSink(out, "workbench_review", bp, spawn=spawn)
    with sink:
        rec = sink.rec
        rec.log("review", rr.TextDocument(_describe(src, models, notes), media_type="text/markdown"), static=True)
        for m, s, pr, kp in zip(models, scored, projs, known_phi):
            log_spaces(rec, m, pr, known, kp)
            for space in SPACES:
                rec.log(f"latent/{m.id}/{space}/log", rr.Points3D(pr[space](s.phi[space]), colors=s.colors,
                                                                   radii=0.015), static=True)
        for i, (m, s) in enumerate(zip(models, scored)):
            c = MODEL_COLORS[i % len(MODEL_COLORS)]
            _series(rec, f"timeseries/u_vis/{m.id}", samples.t_ns, sample_frame, s.u_vis, m.name, c)
            _series(rec, f"timeseries/u_pro/{m.id}", samples.t_ns, sample_frame, s.u_pro, m.name, c)
        _series(rec, "timeseries/novelty/score", samples.t_ns, sample_frame, novelty,
                f"(u_vis − u_pro)² · {models[0].name}", (255, 140, 0))
        if tau is not None:
            _series(rec, "timeseries/novelty/threshold", samples.t_ns, sample_frame, np.full(len(samples), tau),
                    "τ", (200, 200, 200))
        half = np.int64(0.25e9)
        (x0, x1), (y0, y1) = (v.reshape(2, -1) for v in track.pose(np.concatenate([cam_t - half, cam_t + half]))[:2])
        _series(rec, "timeseries/speed", cam_t, np.arange(n_frames), np.hypot(x1 - x0, y1 - y0) / 0.5, "speed",
                (120, 200, 255))
        events = [(a, "WARN", f"{models[0].name}: novelty above τ from {a:.1f} s to {b:.1f} s") for a, b in stretches]
        events += [e for s in scored for e in s.events]
        for t, level, text in sorted(events, key=lambda e: e[0]):
            t_ns = st.start_ns + int(t * 1e9)
            rec.set_time("log_time", timestamp=np.datetime64(t_ns, "ns"))
            rec.set_time("frame", sequence=int(np.searchsorted(cam_t, t_ns, side="right") - 1) if n_frames else 0)
            rec.log("events", rr.TextLog(text, level=level))
        whole = track.path_until(st.odom.t[-1])
        rec.log("world/recorded_path", rr.LineStrips2D([whole * [1, -1]], colors=(90, 90, 90), radii=0.02),
                static=True)

        messages = src.rec.messages([src.roles.camera])
        head = list(itertools.islice(messages, 30))
        fps = (n_frames - 1) / max((cam_t[-1] - cam_t[0]) / 1e9, 1e-9) if n_frames > 1 else 0.0
        sizes = [len(bytes(m.msg.data)) for m in head]
        stride = camera_stride(sizes, fps, cfg.camera_mb_per_min)
        sorted_of_log = np.empty_like(st.camera_log_order)
        sorted_of_log[st.camera_log_order] = np.arange(n_frames)
        logged, prev_t = 0, -np.inf
        ctype = src.roles.camera_type
        for log_idx, m in enumerate(itertools.chain(head, messages)):
            k = int(sorted_of_log[log_idx])
            if k % stride and k not in review_set:
                continue
            rec.set_time("frame", sequence=k)
            rec.set_time("log_time", timestamp=np.datetime64(int(cam_t[k]), "ns"))
            if k % stride == 0:
                img = camera_image(m.msg, ctype)
                if img is not None:
                    rec.log("camera/image", img)
                    logged += 1
            if k in review_set:
                bgr = decode_image(m.msg, ctype)
                if bgr is not None:
                    _review_frame(rec, geo, track, models, scored, projs, samples, int(cam_t[k]), prev_t,
                                  cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), cfg)
                prev_t = cam_t[k]
                if progress:
                    progress(len([r for r in reviewed if r <= k]) / len(reviewed))
        summary = ReviewSummary(str(src.path), (st.end_ns - st.start_ns) / 1e9, n_frames, stride, logged,
                                [int(k) for k in reviewed], len(samples), [m.name for m in models], tau, notes=notes)
        summary.bytes = sink.close()
    return summary


def _review_frame(rec, geo, track, models, scored, projs, samples, t_ns, prev_t, rgb, cfg) -> None:
    bev = geo.proj.project(rgb)
    rec.log("bev/image", jpeg(frames.bev_image(geo, bev), cfg.jpeg_quality))
    goal = track.goal(t_ns, cfg.lookahead_m)
    vel = track.velocity(t_ns)
    rec.log("plan/goal", rr.Points2D([frames.to_pixels(geo, goal)], colors=(255, 0, 255), radii=6,
                                     labels="goal (4 m along the recorded path)"))
    x, y, yaw = (float(v) for v in track.pose(t_ns))
    rec.log("world/path", rr.LineStrips2D([track.path_until(t_ns) * [1, -1]], colors=(255, 220, 0), radii=0.04))
    rec.log("world/robot", rr.Arrows2D(origins=[[x, -y]], vectors=[[0.6 * np.cos(yaw), -0.6 * np.sin(yaw)]],
                                       colors=(255, 220, 0), radii=0.05))
    now = (samples.t_ns > prev_t) & (samples.t_ns <= t_ns)
    for i, (m, s, pr) in enumerate(zip(models, scored, projs)):
        cmap = cost_map(m.model, bev, geo.proj, frac=geo.frac)
        p = frames.plan_frame(cmap, goal, vel, cfg.plan_dt)
        rec.log(f"cost/{m.id}/image", jpeg(frames.cost_image(geo, cmap), cfg.jpeg_quality))
        color = MODEL_COLORS[i % len(MODEL_COLORS)]
        pick = frames.pick_arcs(p, cfg.max_arcs)
        rec.log(f"plan/{m.id}/candidates", rr.LineStrips2D(frames.to_pixels(geo, p.arcs[pick, :, :2]),
                                                           colors=(*color, 90), radii=0.6))
        chosen = p.arcs[p.best, :, :2] if p.best >= 0 else np.zeros((0, 2))
        rec.log(f"plan/{m.id}/chosen", rr.LineStrips2D([frames.to_pixels(geo, chosen)], colors=color, radii=2.5,
                                                       labels=f"{m.name}: v {p.command[0]:.2f} m/s, "
                                                              f"ω {p.command[1]:.2f} rad/s"))
        rec.log(f"world/plan/{m.id}", rr.LineStrips2D([to_world(chosen, x, y, yaw) * [1, -1]], colors=color,
                                                      radii=0.04))
        for space in SPACES:
            rec.log(f"latent/{m.id}/{space}/current", rr.Points3D(pr[space](s.phi[space][now]),
                                                                  colors=colors.CURRENT, radii=0.04))


def _describe(src, models, notes) -> str:
    lines = [f"# Review of `{src.path}`", "", "Models:"] + [f"- **{m.name}**: `{m.path}`" for m in models]
    lines += ["", "World view: x right, y up (the odometry frame seen from above).",
              "Latent spaces: PCA to 3-D fitted on the known data; grey = log samples, orange = flagged novel, "
              "decision colours = adaptation clusters (magenta: no match), yellow = the current frame's samples."]
    if notes:
        lines += ["", "Notes:"] + [f"- {n}" for n in notes]
    return "\n".join(lines)
