"""The bird's-eye view of one camera frame: the ground ahead of the robot resampled at 150 px/m, robot at the
bottom centre (the original code's geometry), through the homography that camera_info and the mount give."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from ..geometry import PinholeCamera, ground_to_image


@dataclass(frozen=True)
class BevConfig:
    """The bird's-eye view's geometry: size, resolution and where the robot stands in it."""

    px_per_m: float = 150.0  # resolution, px/m (the original code; the patches' scale)
    height_px: int = 749  # rows: ~5 m ahead of the robot (the original code)
    width_px: int = 1476  # columns: ~9.8 m across, centred on the robot's heading (the original code)
    max_range_m: float = 5.0  # ground farther from the robot than this is left empty: too coarse to judge

    def validate(self) -> None:
        if not (self.px_per_m > 0 and self.height_px >= 64 and self.width_px >= 64 and self.max_range_m > 0):
            raise ValueError("BEV px_per_m and max_range_m must be positive and the image at least 64x64 px")


def bev_to_ground(cfg: BevConfig) -> np.ndarray:
    """BEV pixel (col, row, 1) -> ground (forward, left, 1): row 0 is the far edge, column 0 the robot's left."""
    s = 1.0 / cfg.px_per_m
    return np.array([[0.0, -s, (cfg.height_px - 0.5) * s], [-s, 0.0, (cfg.width_px - 1) / 2.0 * s], [0.0, 0.0, 1.0]])


def bev_pixel(cfg: BevConfig, forward, left) -> tuple[np.ndarray, np.ndarray]:
    """BEV (col, row) of ground points in the robot's frame: the layout alone decides it."""
    a = bev_to_ground(cfg)
    return (np.asarray(left, float) - a[1, 2]) / a[1, 0], (np.asarray(forward, float) - a[0, 2]) / a[0, 1]


class BevProjector:
    """Warps frames of one camera into the BEV; the valid-pixel mask is fixed by the calibration."""

    def __init__(self, camera: PinholeCamera, t_ground_cam: np.ndarray, cfg: BevConfig = BevConfig(),
                 undistort: tuple[np.ndarray, np.ndarray] | None = None):
        """`t_ground_cam`: the camera's optical frame in the robot's ground frame (origin on the ground under
        the body, x forward, z up); `undistort`: cv2 remap tables when the lens has distortion."""
        cfg.validate()
        self.camera, self.cfg, self.undistort = camera, cfg, undistort
        self.bev_to_ground = bev_to_ground(cfg)
        self.bev_to_image = ground_to_image(camera, t_ground_cam) @ self.bev_to_ground
        self.valid, near = self._valid_mask()
        self._mask = near.astype(np.uint8)
        seen = np.nonzero(self.valid.any(1))[0]
        self.seen_rows = int(seen[-1]) + 1 if seen.size else 0  # BEV rows (from the far edge) holding every seen pixel

    def _valid_mask(self) -> tuple[np.ndarray, np.ndarray]:
        """(seen: ground inside the image and range; near: in front of the camera and in range)."""
        h, w = self.cfg.height_px, self.cfg.width_px
        cols, rows = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
        p = np.stack([cols, rows, np.ones_like(cols)], -1) @ self.bev_to_image.T
        front = p[..., 2] > 1e-9  # in front of the camera, not its mirror image behind it
        z = np.where(front, p[..., 2], 1.0)
        u, v = p[..., 0] / z, p[..., 1] / z
        inside = front & (u >= 0) & (u <= self.camera.width - 1) & (v >= 0) & (v <= self.camera.height - 1)
        fwd, left = self.ground(rows, cols)
        near = front & (np.hypot(fwd, left) <= self.cfg.max_range_m)
        return inside & near, near

    def ground(self, rows, cols) -> tuple[np.ndarray, np.ndarray]:
        """(forward, left) metres in the robot's ground frame of BEV pixel coordinates."""
        a = self.bev_to_ground
        cols, rows = np.asarray(cols, float), np.asarray(rows, float)
        return a[0, 1] * rows + a[0, 2], a[1, 0] * cols + a[1, 2]

    def pixel(self, forward, left) -> tuple[np.ndarray, np.ndarray]:
        """BEV (col, row) of ground points given in the robot's frame: the inverse of `ground`."""
        return bev_pixel(self.cfg, forward, left)

    def project(self, image: np.ndarray, rows: int | None = None, cols: int | None = None) -> np.ndarray:
        """The BEV of one frame (same channel order as `image`). Ground beside the field of view repeats the
        image's edge rather than going black: a partly seen tile then keeps its colours, which black would
        push far from anything the model was trained on; beyond `max_range_m` the BEV is black. `rows` and
        `cols` warp only the first rows and columns (the same pixels there) and leave the rest black: the ground
        nearest the robot is out of view, and the mirrored fill is the slowest part of the warp."""
        if self.undistort is not None:
            image = cv2.remap(image, *self.undistort, cv2.INTER_LINEAR)
        h, w = self.cfg.height_px, self.cfg.width_px
        rows = h if rows is None else min(max(rows, 1), h)
        cols = w if cols is None else min(max(cols, 1), w)
        if (rows, cols) == (h, w):
            bev = cv2.warpPerspective(image, self.bev_to_image, (w, h), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                                      borderMode=cv2.BORDER_REFLECT_101)
            return cv2.bitwise_and(bev, bev, mask=self._mask)
        # The first rows and columns of the same warp (the homography and the output pixels' coordinates unchanged),
        # masked into a black BEV: bitwise_and leaves dst as it was where the mask is 0.
        part = cv2.warpPerspective(image, self.bev_to_image, (cols, rows),
                                   flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REFLECT_101)
        bev = np.zeros((h, w, *image.shape[2:]), image.dtype)
        cv2.bitwise_and(part, part, dst=bev[:rows, :cols], mask=self._mask[:rows, :cols])
        return bev

    def masked(self, bev: np.ndarray) -> np.ndarray:
        """The BEV for showing: black wherever the camera did not see (not the model's mirrored fill)."""
        return cv2.bitwise_and(bev, bev, mask=self.valid.astype(np.uint8))
