"""The closed-loop evaluator's logger: each trial's rendered frames, cost maps, planned arcs and path over a
top-down terrain map, on the timelines `step` and `sim_time`."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from ..evaluate.closed_loop import Step
from ..geometry import to_robot
from ..plan.bev import BevConfig, bev_pixel
from ..plan.costmap import CostMapConfig
from ..sim.world import World
from . import colors, frames
from .review_log import jpeg
from .sink import RrdSink

MAP_RES_M = 0.05  # terrain map cell in the file: 1 cm labels would make a 3000 x 3000 image per world


class TrialRecorder:
    """Opens a rerun recording saved atomically to `path` on `close()` (nothing on disk if it never closes)."""

    def __init__(self, path: str | Path, *, bev: BevConfig = BevConfig(), costmap: CostMapConfig = CostMapConfig(),
                 scale: float = 0.5, max_arcs: int = 30, jpeg_quality: int = 75):
        self.sink = RrdSink(path, "workbench_evaluate")
        self.rec = self.sink.rec
        self.bev, self.cm, self.scale, self.max_arcs, self.quality = bev, costmap, scale, max_arcs, jpeg_quality
        self.size, self.tile_r, self.tile_c = frames.tile_maps((bev.height_px, bev.width_px), scale, costmap)
        self.maps: dict[str, tuple[float, float, float]] = {}  # env -> (x0, y0, metres per map pixel)
        self.keys: dict[str, dict[str, set[int]]] = {}  # env -> method -> trials seen

    def _map(self, env: str, xy: np.ndarray) -> np.ndarray:
        """World metres -> map pixels (column = x, row = y, as the world's label grid is stored)."""
        x0, y0, res = self.maps.get(env, (0.0, 0.0, 1.0))
        return (np.asarray(xy, float)[..., :2] - [x0, y0]) / res + 0.5

    def world(self, env: str, world: World, reference: np.ndarray) -> None:
        k = max(1, int(round(MAP_RES_M / world.res)))
        labels = world.labels[::k, ::k]
        lut = colors.terrain_colors(world.terrains)
        # Strided, so map pixel j is cell j·k; `_map` adds rerun's half pixel to land on its centre.
        self.maps[env] = (world.origin[0], world.origin[1], world.res * k)
        self.rec.log(f"eval/{env}/world/terrain", rr.Image(lut[labels]), static=True)
        self.rec.log(f"eval/{env}/world/legend", rr.TextDocument(
            "\n".join(f"- {t}: rgb{tuple(int(c) for c in lut[i])}" for i, t in enumerate(world.terrains)),
            media_type="text/markdown"), static=True)
        ref = np.asarray(reference, float).reshape(-1, 2)
        self.rec.log(f"eval/{env}/world/reference", rr.LineStrips2D([self._map(env, ref)], colors=(255, 255, 255),
                                                                    radii=1.0), static=True)
        if world.obstacles:
            obs = np.asarray(world.obstacles, float)
            self.rec.log(f"eval/{env}/world/obstacles", rr.Points2D(self._map(env, obs[:, :2]),
                                                                    radii=obs[:, 2] / (world.res * k),
                                                                    colors=(60, 30, 10)), static=True)

    def step(self, s: Step) -> None:
        """One control step of a trial (the evaluator's `StepRecorder` protocol)."""
        env, plan, pose, frame_bgr, bev_rgb, cmap = s.env, s.plan, s.pose, s.frame_bgr, s.bev_rgb, s.cmap
        base = f"eval/{env}/{s.method}/trial_{s.trial}"
        self.keys.setdefault(env, {}).setdefault(s.method, set()).add(s.trial)
        rec = self.rec
        rec.set_time("step", sequence=s.index)
        rec.set_time("sim_time", duration=float(s.t))
        if frame_bgr is not None:
            rec.log(f"{base}/camera", self._jpeg(frame_bgr))
        x, y, yaw = pose
        pick = frames.pick_arcs(plan, self.max_arcs)
        chosen = plan.arcs[plan.best, :, :2] if plan.best >= 0 else np.zeros((0, 2))
        if bev_rgb is not None:
            small = cv2.resize(bev_rgb, self.size, interpolation=cv2.INTER_AREA)
            rec.log(f"{base}/bev/image", self._jpeg(small[..., ::-1]))
            if cmap is not None:
                img = colors.cost_rgb(cmap.cost, cmap.valid)[self.tile_r[:, None], self.tile_c[None, :]]
                img[~small.any(-1)] = 0  # only the ground the camera saw
                rec.log(f"{base}/bev/cost", self._jpeg(img[..., ::-1]))
            rec.log(f"{base}/bev/candidates", rr.LineStrips2D(self._bev(plan.arcs[pick], pose),
                                                              colors=(200, 200, 255, 90), radii=0.6))
            rec.log(f"{base}/bev/chosen", rr.LineStrips2D([self._bev(chosen[None], pose)[0]], colors=(40, 120, 255),
                                                          radii=2.5))
        rec.log(f"{base}/world/path", rr.LineStrips2D([self._map(env, np.asarray(s.path).reshape(-1, 2))],
                                                      colors=(255, 220, 0), radii=0.8))
        rec.log(f"{base}/world/robot", rr.Arrows2D(origins=self._map(env, np.array([[x, y]])),
                                                   vectors=[[np.cos(yaw) * 12, np.sin(yaw) * 12]],
                                                   colors=(255, 220, 0)))
        rec.log(f"{base}/world/candidates", rr.LineStrips2D(self._map(env, plan.arcs[pick]),
                                                            colors=(200, 200, 255, 60), radii=0.4))
        rec.log(f"{base}/world/chosen", rr.LineStrips2D([self._map(env, chosen)], colors=(40, 120, 255), radii=1.0))

    def _bev(self, arcs_world: np.ndarray, pose: tuple[float, float, float]) -> np.ndarray:
        """World-frame arcs (K, P, 2+) -> logged BEV image coordinates through the robot's pose."""
        fl = to_robot(arcs_world[..., :2], *pose)
        col, row = bev_pixel(self.bev, fl[..., 0], fl[..., 1])
        return (np.stack([col, row], -1) + 0.5) * self.scale

    def _jpeg(self, bgr: np.ndarray) -> rr.EncodedImage:
        return jpeg(bgr[..., ::-1], self.quality)

    def blueprint(self) -> rrb.Blueprint:
        """A tab per world: the map with every trial, and each method's camera and BEV + cost."""
        tabs = []
        for env, methods in self.keys.items():
            # Every trial named: a `*` inside a query matches nothing in rerun 0.41 (only a trailing /** does).
            per = [rrb.Vertical(rrb.Spatial2DView(name=f"{m} camera", origin="/", contents=[
                                    f"+ /eval/{env}/{m}/trial_{k}/camera" for k in sorted(trials)]),
                                rrb.Spatial2DView(name=f"{m} BEV + cost", origin="/", contents=[
                                    f"+ /eval/{env}/{m}/trial_{k}/bev/**" for k in sorted(trials)]))
                   for m, trials in methods.items()]
            world = rrb.Spatial2DView(name=f"{env} world (top-down)", origin="/", contents=[
                f"+ /eval/{env}/world/**", *(f"+ /eval/{env}/{m}/trial_{k}/world/**" for m, trials in methods.items()
                                            for k in sorted(trials))])
            tabs.append(rrb.Horizontal(world, *per, column_shares=[2] + [1] * len(per), name=env))
        return rrb.Blueprint(rrb.Tabs(*tabs) if tabs else rrb.Spatial2DView(origin="/eval"),
                             rrb.TimePanel(timeline="sim_time"))

    def close(self) -> int:
        """Send the layout (now that every world and method is known), finish and rename into place."""
        self.rec.send_blueprint(self.blueprint())
        return self.sink.close()

    def abort(self) -> None:
        self.sink.abort()

    def __enter__(self) -> TrialRecorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        if exc_type is not None:
            self.abort()
        else:
            self.close()
