"""The front camera: its mount and intrinsics, and rendering by exact perspective projection of the textured ground.

Lighting, vignetting, haze and the night headlight depend only on the pixel (the ground is flat and the camera
rigid on the body), so they are fixed per-pixel gain maps; each frame is one homography warp plus arithmetic.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import WorkbenchError
from ..geometry import LINK_TO_OPTICAL, PinholeCamera, ground_to_image, pixel_rays_ground, planar_pose, rot_y, transform
from .noise import smooth_noise
from .world import World

LIGHTINGS = ("day", "overcast", "night")
_NOISE_BANK = 6


@dataclass(frozen=True)
class CameraRig:
    width: int = 640  # image width, px
    height: int = 480  # image height, px
    hfov_deg: float = 90.0  # horizontal field of view, degrees
    mount_x: float = 0.34  # camera ahead of the body origin, m (the paper's robot)
    mount_height: float = 0.733  # camera above the ground, m (the paper's robot)
    pitch_deg: float = 15.0  # camera pitched down, degrees (the paper's robot)
    max_range: float = 7.0  # ground farther than this is lost in haze, m (the BEV reaches 5 m)
    jpeg_quality: int = 70  # JPEG quality of the published frames, 1-100

    def validate(self) -> None:
        """A WorkbenchError naming the setting, for a rig that cannot see the ground ahead."""
        if not (16 <= self.width <= 8192 and 16 <= self.height <= 8192):
            raise WorkbenchError(f"rig.width and rig.height must be 16-8192 px, not {self.width}x{self.height}")
        if not 10 <= self.hfov_deg <= 170:
            raise WorkbenchError(f"rig.hfov_deg must be 10-170, not {self.hfov_deg:g}")
        if not 0.1 <= self.mount_height <= 5 or not -90 < self.pitch_deg < 90:
            raise WorkbenchError("rig.mount_height must be 0.1-5 m and rig.pitch_deg between -90 and 90 "
                                 "(positive: down)")
        if not 1 <= self.jpeg_quality <= 100 or not self.max_range > 1:
            raise WorkbenchError("rig.jpeg_quality must be 1-100 and rig.max_range over 1 m")

    def camera(self) -> PinholeCamera:
        return PinholeCamera.from_fov(self.width, self.height, self.hfov_deg)

    def t_body_link(self, body_height: float) -> np.ndarray:
        """camera_link in the body frame (x forward, z up), pitched down by `pitch_deg`."""
        return transform(rot_y(np.radians(self.pitch_deg)), [self.mount_x, 0.0, self.mount_height - body_height])

    def t_body_optical(self, body_height: float) -> np.ndarray:
        return self.t_body_link(body_height) @ transform(LINK_TO_OPTICAL, [0, 0, 0])


@dataclass(frozen=True)
class Lighting:
    tint_rgb: tuple[float, float, float]  # colour cast of the light
    ambient: float  # overall light level
    contrast: float  # 1 = full texture contrast; overcast flattens it
    exposure_drift: float  # relative auto-exposure variation over time
    noise_sigma: float  # sensor noise, grey levels
    sky_rgb: tuple[int, int, int]
    headlight: float  # strength of the robot's headlight cone (night)
    shadow_strength: float  # how dark tree shadows are under this light


LIGHTING = {
    "day": Lighting((1.05, 1.0, 0.92), 1.0, 1.0, 0.12, 2.5, (200, 220, 245), 0.0, 0.6),
    "overcast": Lighting((0.95, 0.98, 1.04), 0.85, 0.7, 0.05, 3.5, (190, 195, 200), 0.0, 0.25),
    "night": Lighting((0.72, 0.9, 1.4), 0.10, 1.0, 0.04, 11.0, (12, 14, 24), 1.7, 0.15),
}


def lighting(name: str) -> Lighting:
    try:
        return LIGHTING[name]
    except KeyError:
        raise WorkbenchError(f"unknown lighting {name!r}; choose one of {', '.join(LIGHTINGS)}") from None


class Renderer:
    """Renders JPEG camera frames of `world` from body poses."""

    def __init__(self, world: World, rig: CameraRig, light: Lighting, body_height: float,
                 frame_times: np.ndarray, rng: np.random.Generator):
        self.world, self.rig, self.light, self.body_height = world, rig, light, body_height
        self.camera = rig.camera()
        self.t_body_cam = rig.t_body_optical(body_height)
        self.rng = rng
        xy, hits = pixel_rays_ground(self.camera, self.t_body_cam, body_height)
        dist = np.where(hits, np.hypot(xy[..., 0], xy[..., 1]), np.inf)
        ground = dist <= rig.max_range
        # Far ground samples the 2x-reduced texture, against aliasing; the rows split at 3 m.
        rows_far = np.flatnonzero((dist > 3.0).all(axis=1) | ~ground.any(axis=1))
        self.split_row = int(rows_far.max()) + 1 if rows_far.size else 0
        seen = np.flatnonzero(ground.any(axis=1))
        self.top_row = int(seen.min()) if seen.size else self.camera.height  # rows above see only sky
        self.tex = [cv2.cvtColor(world.texture, cv2.COLOR_RGB2BGR)]
        self.tex.append(cv2.pyrDown(self.tex[0]))

        h, w = self.camera.height, self.camera.width
        u, v = np.meshgrid(np.linspace(-1, 1, w), np.linspace(-1, 1, h) * h / w)
        vignette = (1 - 0.35 * (u**2 + v**2)).astype(np.float32)
        haze = np.clip((np.where(ground, dist, rig.max_range) - 3.5) / (rig.max_range - 3.5), 0, 1) ** 1.5
        haze = np.where(ground, 0.7 * haze, 1.0)
        gain = np.full((h, w), light.ambient, np.float32)
        if light.headlight > 0:
            ang = np.arctan2(np.abs(xy[..., 1]), xy[..., 0] - rig.mount_x)
            lamp = light.headlight * np.exp(-((ang / 0.5) ** 2)) / (1 + (dist / 2.2) ** 2)
            gain = gain + np.where(ground, lamp, 0).astype(np.float32)
        tint = np.array(light.tint_rgb[::-1], np.float32)  # BGR
        sky = np.array(light.sky_rgb[::-1], np.float32)
        ground_gain = (gain * (1 - haze) * vignette)[..., None] * tint * light.contrast
        flat = (1 - light.contrast) * 128.0 * (gain * (1 - haze) * vignette)[..., None] * tint
        self.gain = np.where(ground[..., None], ground_gain, 0).astype(np.float32)
        self.offset = (flat * ground[..., None] + haze[..., None] * sky * vignette[..., None]
                       * min(1.0, light.ambient * 1.2)).astype(np.float32)
        self.exposure = 1 + light.exposure_drift * np.tanh(smooth_noise(len(frame_times) + 8, 15.0, 0.2, rng))
        # Fresh per-pixel noise costs more than the rest of a frame; a bank of frames drawn once is as good.
        grey = rng.standard_normal((_NOISE_BANK, h, w, 1), dtype=np.float32)
        chroma = rng.standard_normal((_NOISE_BANK, h, w, 3), dtype=np.float32)
        self.noise = light.noise_sigma * (grey + 0.35 * chroma)

    def render(self, index: int, x: float, y: float, yaw: float, speed: float) -> np.ndarray:
        """The BGR frame at pose (x, y, yaw), the `index`-th of the recording."""
        t_world_cam = planar_pose(x, y, yaw, self.body_height) @ self.t_body_cam
        img_to_world = np.linalg.inv(ground_to_image(self.camera, t_world_cam))
        h, w = self.camera.height, self.camera.width
        out: np.ndarray = np.zeros((h, w, 3), np.uint8)
        split, top = self.split_row, self.top_row
        for level, (r0, r1) in enumerate(((split, h), (top, split))):
            if r1 <= r0:
                continue
            m = np.diag([0.5**level, 0.5**level, 1.0]) @ self.world.world_to_texture() @ img_to_world
            m = m @ np.array([[1, 0, 0], [0, 1, r0], [0, 0, 1.0]])
            out[r0:r1] = cv2.warpPerspective(self.tex[level], m, (w, r1 - r0),
                                             flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                             borderMode=cv2.BORDER_REPLICATE)
        # Motion blur along the image's vertical axis, which is the direction of travel for a front camera.
        a = float(np.clip(0.18 * speed, 0, 0.3))
        out = cv2.filter2D(out, -1, np.array([[a], [1 - 2 * a], [a]], np.float32))
        e = float(self.exposure[index])
        img = cv2.multiply(out, self.gain, scale=e, dtype=cv2.CV_32F)
        img = cv2.scaleAdd(self.offset, e, img)
        img += self.noise[self.rng.integers(_NOISE_BANK)]
        np.clip(img, 0, 255, out=img)
        return img.astype(np.uint8)

    def encode(self, bgr: np.ndarray) -> bytes:
        ok, buf = cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, self.rig.jpeg_quality])
        if not ok:
            raise RuntimeError("JPEG encoding failed")
        return buf.tobytes()
