"""Headless images: TinyRenderer camera matrices, and paths drawn onto the image in numpy.

PyBullet's TinyRenderer (the renderer of ``DIRECT`` mode) does not draw debug lines, so paths are
projected with the same view and projection matrices and painted onto the returned image.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet

REFERENCE_RGB = (0, 170, 255)
"""Colour of the reference path (light blue)."""
PATH_RGB = (255, 40, 0)
"""Colour of the executed path (red-orange)."""
GOAL_RGB = (20, 200, 20)
"""Colour of the goal marker (green)."""


@dataclass(frozen=True)
class Camera:
    """A pinhole camera: PyBullet view and projection matrices (column-major, as PyBullet returns them)."""

    view: tuple[float, ...]
    projection: tuple[float, ...]
    width: int
    height: int

    @classmethod
    def look_at(
        cls,
        eye: Sequence[float],
        target: Sequence[float],
        up: Sequence[float],
        width: int = 480,
        height: int = 480,
        fov: float = 40.0,
        near: float = 0.05,
        far: float = 5.0,
    ) -> Camera:
        view = pybullet.computeViewMatrix(list(eye), list(target), list(up))
        proj = pybullet.computeProjectionMatrixFOV(fov, width / height, near, far)
        return cls(tuple(view), tuple(proj), int(width), int(height))

    @classmethod
    def orbit(
        cls,
        target: Sequence[float],
        distance: float,
        yaw: float,
        pitch: float,
        width: int = 480,
        height: int = 480,
        fov: float = 40.0,
    ) -> Camera:
        view = pybullet.computeViewMatrixFromYawPitchRoll(list(target), distance, yaw, pitch, 0.0, 2)
        proj = pybullet.computeProjectionMatrixFOV(fov, width / height, 0.05, 5.0)
        return cls(tuple(view), tuple(proj), int(width), int(height))

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel coordinates ``(N, 2)`` (column, row) of world points ``(N, 3)``, and which are in front."""
        pts = np.atleast_2d(np.asarray(points, dtype=float))
        hom = np.concatenate([pts, np.ones((len(pts), 1))], axis=1)
        m = np.asarray(self.projection).reshape(4, 4).T @ np.asarray(self.view).reshape(4, 4).T
        clip = hom @ m.T
        w = clip[:, 3]
        front = w > 1e-9
        w = np.where(front, w, 1.0)
        ndc = clip[:, :2] / w[:, None]
        px = np.stack([(ndc[:, 0] + 1.0) * 0.5 * self.width, (1.0 - ndc[:, 1]) * 0.5 * self.height], axis=1)
        return px - 0.5, front


def draw_polyline(
    image: np.ndarray,
    pixels: np.ndarray,
    color: Sequence[int],
    thickness: int = 2,
    mask: np.ndarray | None = None,
) -> None:
    """Paint a polyline through ``pixels`` ``(N, 2)`` (column, row) onto ``image`` ``(H, W, 3)`` in place."""
    pixels = np.asarray(pixels, dtype=float)
    if len(pixels) == 0:
        return
    if mask is None:
        mask = np.ones(len(pixels), dtype=bool)
    pts = [pixels[:1]] if mask[0] else []
    for a, b, ok in zip(pixels[:-1], pixels[1:], mask[:-1] & mask[1:], strict=True):
        if not ok:
            continue
        n = int(np.ceil(np.max(np.abs(b - a)) * 2.0)) + 1
        if n > 20000:  # a segment far outside the image: not worth drawing
            continue
        s = np.linspace(0.0, 1.0, n)[:, None]
        pts.append(a + s * (b - a))
    if not pts:
        return
    p = np.rint(np.concatenate(pts)).astype(int)
    h, w = image.shape[:2]
    r0 = -(thickness // 2)
    for dr in range(r0, r0 + thickness):
        for dc in range(r0, r0 + thickness):
            rows, cols = p[:, 1] + dr, p[:, 0] + dc
            ok = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
            image[rows[ok], cols[ok]] = color


def draw_marker(image: np.ndarray, pixel: np.ndarray, color: Sequence[int], radius: int = 4) -> None:
    """A filled square of side ``2 radius + 1`` centred on ``pixel`` (column, row)."""
    c, r = np.rint(np.asarray(pixel, dtype=float)).astype(int)
    h, w = image.shape[:2]
    image[
        max(r - radius, 0) : max(min(r + radius + 1, h), 0),
        max(c - radius, 0) : max(min(c + radius + 1, w), 0),
    ] = color
