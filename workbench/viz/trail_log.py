"""The trail evaluation's rerun recording: the whole trail top-down (its surfaces, the patches on it, trees, the
route), each method's driven path and interventions, and its camera frames and cost maps at a reduced rate."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..evaluate.names import METHOD_NAMES
from ..evaluate.trail_run import TrailFrame
from ..sim.trail import TRAIL_TERRAINS, Trail
from . import colors
from .review_log import jpeg
from .sink import RrdSink

FRAME_EVERY = 10  # every 10th control step (4 s of simulated time) in the file: ~940 frames per method on 4.8 km
INTERVENTION = (255, 40, 40)
# Drives over the map: rerun draws 2D lines and points at the same default order (30), and the trail's surface bands
# (LineStrips2D as wide as the trail) hid the driven paths lying on them.
DRIVE_LAYER = 40.0
METHOD_COLORS = {"patern+": (255, 220, 0), "patern-": (80, 200, 255), "geometric": (230, 230, 230)}


def _view(xy: np.ndarray) -> np.ndarray:
    """World metres -> the 2-D view's coordinates (its y grows downward: north stays up)."""
    return np.asarray(xy, float)[..., :2] * [1.0, -1.0]


def _runs(values: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of each run of equal values."""
    cut = np.flatnonzero(np.diff(values)) + 1
    edges = np.concatenate([[0], cut, [len(values)]])
    return list(zip(edges[:-1].tolist(), edges[1:].tolist()))


def _strips(path: np.ndarray) -> list[np.ndarray]:
    """A driven path split where it was put back on the trail (NaN rows)."""
    bad = ~np.isfinite(path).all(1)
    return [path[a:b] for a, b in _runs(bad) if not bad[a] and b - a >= 2]


def log_map(rec: rr.RecordingStream, trail: Trail) -> None:
    """The whole trail, static: each surface stretch as a band of the trail's width, the patches on it, trees and
    the global route's waypoints."""
    lut = colors.terrain_colors(TRAIL_TERRAINS)
    for a, b in _runs(trail.surface):
        b = min(b + 1, len(trail.surface))  # stretches join without a gap
        label = int(trail.surface[a])
        rec.log(f"trail/map/surface/{a}", rr.LineStrips2D([_view(trail.xy[a:b])], colors=[lut[label]],
                                                          radii=float(np.mean(trail.width[a:b])) / 2), static=True)
    if trail.crossings:
        rec.log("trail/map/patches", rr.LineStrips2D([_view(np.vstack([p, p[:1]])) for _, p in trail.crossings],
                                                     colors=[lut[label] for label, _ in trail.crossings], radii=0.15),
                static=True)
    if len(trail.trees):
        rec.log("trail/map/trees", rr.Points2D(_view(trail.trees), radii=trail.trees[:, 2], colors=(60, 30, 10)),
                static=True)
    rec.log("trail/map/route", rr.Points2D(_view(trail.route), radii=0.3, colors=(255, 255, 255)), static=True)
    rec.log("trail/map/legend", rr.TextDocument(
        "\n".join(f"- {t}: rgb{tuple(int(c) for c in lut[i])}" for i, t in enumerate(TRAIL_TERRAINS))
        + f"\n- intervention: rgb{INTERVENTION}", media_type="text/markdown"), static=True)


def log_drive(rec: rr.RecordingStream, method: str, row: dict, path: np.ndarray, frames: list[TrailFrame]) -> None:
    """One method's walk: its whole path and interventions (static), then its robot, frames and cost maps on
    `sim_time` and `step`."""
    color = METHOD_COLORS.get(method, (255, 255, 255))
    base = f"trail/{part(method)}"
    strips = _strips(np.asarray(path, float).reshape(-1, 2))
    if strips:
        rec.log(f"{base}/path", rr.LineStrips2D([_view(s) for s in strips], colors=color, radii=0.25,
                                                draw_order=DRIVE_LAYER), static=True)
    marks = row.get("intervention_list", [])
    if marks:
        rec.log(f"{base}/interventions", rr.Points2D(
            _view(np.array([[m["x"], m["y"]] for m in marks])), radii=1.5, colors=INTERVENTION,
            labels=[f"{METHOD_NAMES[method]}: {m['reason']} at {m['s']:.0f} m" for m in marks],
            draw_order=DRIVE_LAYER + 1), static=True)
    for f in frames:
        rec.set_time("step", sequence=f.k)
        rec.set_time("sim_time", duration=f.t)
        x, y, yaw = f.pose
        rec.log(f"{base}/robot", rr.Arrows2D(origins=_view(np.array([[x, y]])),
                                             vectors=[[3 * np.cos(yaw), -3 * np.sin(yaw)]], colors=color, radii=0.3,
                                             draw_order=DRIVE_LAYER + 1))
        if f.camera_jpeg is not None:
            rec.log(f"{base}/camera", rr.EncodedImage(contents=f.camera_jpeg, media_type="image/jpeg"))
        if f.cost is not None and f.valid is not None:
            # Tiles as the robot sees them: row 0 is the far edge, column 0 its left.
            tiles = colors.cost_rgb(f.cost, f.valid)
            rec.log(f"{base}/cost", jpeg(np.repeat(np.repeat(tiles, 8, 0), 8, 1), 90))


def part(method: str) -> str:
    """A method's name as an entity path part: rerun escapes the `+` of patern+ (`patern\\+`); the blueprint's
    queries below name it so too, rather than rely on rerun's forgiving parse of both."""
    return str(rr.escape_entity_path_part(method))


def blueprint(methods: list[str]) -> rrb.Blueprint:
    """The trail top-down with every method's path, beside each learned method's camera and cost map."""
    # Each entity named: a `*` inside a query matches nothing in rerun 0.41 (only a trailing /** is supported).
    top = rrb.Spatial2DView(name="trail (top-down)", origin="/trail",
                            contents=["+ /trail/map/**", *(f"+ /trail/{part(m)}/{what}" for m in methods
                                                           for what in ("path", "interventions", "robot"))])
    per = [rrb.Vertical(rrb.Spatial2DView(name=f"{METHOD_NAMES[m]} camera", origin=f"/trail/{part(m)}/camera"),
                        rrb.Spatial2DView(name=f"{METHOD_NAMES[m]} cost", origin=f"/trail/{part(m)}/cost"))
           for m in methods if m != "geometric"]
    return rrb.Blueprint(rrb.Horizontal(top, *per, column_shares=[2] + [1] * len(per)),
                         rrb.TimePanel(timeline="sim_time"))


def write_trail_rrd(path: str | Path, trail: Trail, rows: list[dict], paths: dict[str, np.ndarray],
                    frames: dict[str, list[TrailFrame]]) -> int:
    """The recording at `path`, written under a temporary name and renamed when complete; its size in bytes."""
    methods = [r["method"] for r in rows]
    with RrdSink(path, "workbench_trail") as sink:
        log_map(sink.rec, trail)
        for r in rows:
            log_drive(sink.rec, r["method"], r, paths[r["method"]], frames.get(r["method"], []))
        sink.rec.send_blueprint(blueprint(methods))
        return sink.close()
