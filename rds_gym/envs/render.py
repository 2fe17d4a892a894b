"""Headless images: TinyRenderer camera matrices, and paths drawn onto the image in numpy.

PyBullet's TinyRenderer (the renderer of ``DIRECT`` mode) does not draw debug lines, so paths are
projected with the same view and projection matrices and painted onto the returned image
(:class:`PathView`, which also draws them as debug lines in the GUI).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from rds_gym.envs.sim import bullet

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
        eye: npt.ArrayLike,
        target: npt.ArrayLike,
        up: npt.ArrayLike,
        width: int = 480,
        height: int = 480,
        fov: float = 40.0,
        near: float = 0.05,
        far: float = 5.0,
    ) -> Camera:
        pybullet = bullet()
        view = pybullet.computeViewMatrix(*(np.asarray(v, dtype=float).tolist() for v in (eye, target, up)))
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
        pybullet = bullet()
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


COLOUR_KEY: tuple[tuple[str, tuple[int, int, int]], ...] = (
    ("reference", REFERENCE_RGB),
    ("executed path", PATH_RGB),
    ("goal", GOAL_RGB),
)
"""What each colour :class:`PathView` paints means, as :func:`draw_colour_key` writes it below a frame."""


def draw_colour_key(
    image: np.ndarray, entries: Sequence[tuple[str, Sequence[int]]] = COLOUR_KEY, title: str | None = None
) -> np.ndarray:
    """``image`` ``(H, W, 3)`` with a colour key in a white strip below it (the scene is not covered):
    the ``title`` line, then a swatch and a label per ``(label, rgb)`` entry, as many per line as fit
    the width. PIL's built-in font, scaled with the image; the result is ``(H + strip, W, 3)`` uint8."""
    from PIL import Image, ImageDraw, ImageFont

    frame = np.asarray(image, dtype=np.uint8)
    h, w = frame.shape[:2]
    size = max(10, w // 32)
    try:
        font: Any = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: one bitmap size
        font = ImageFont.load_default()
    measure = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    pad, swatch, line_h = max(3, size // 3), size, int(size * 1.4)
    items = [(label, rgb, swatch + pad + int(measure.textlength(label, font=font))) for label, rgb in entries]
    rows: list[list[tuple[str, Sequence[int], int]]] = [[]]
    used = pad
    for item in items:  # greedy: a new line when the next entry does not fit
        if rows[-1] and used + item[2] + 2 * pad > w:
            rows.append([])
            used = pad
        rows[-1].append(item)
        used += item[2] + 2 * pad
    strip_h = line_h * (len(rows) + (1 if title else 0)) + 2 * pad
    canvas = Image.new("RGB", (w, h + strip_h), (255, 255, 255))
    canvas.paste(Image.fromarray(frame), (0, 0))
    draw = ImageDraw.Draw(canvas)
    y = h + pad
    if title:
        draw.text((pad, y), title, fill=(0, 0, 0), font=font)
        y += line_h
    for row in rows:
        x = pad
        for label, rgb, width in row:
            draw.rectangle([x, y + 1, x + swatch, y + swatch], fill=tuple(int(c) for c in rgb))
            draw.text((x + swatch + pad, y), label, fill=(0, 0, 0), font=font)
            x += width + 2 * pad
        y += line_h
    return np.asarray(canvas)


class PathView:
    """Pictures of an episode: the reference (light blue) and the executed path (red), and the goal.

    Task-space points reach the world through ``to_world`` (the controller's: the task frame, or forward
    kinematics for joint configurations); their world positions are kept, per episode, so each point is
    mapped once.

    Parameters
    ----------
    sim : the simulation to draw and take images in.
    to_world : task points ``(N, d)`` to world points ``(N, 3)``.
    camera : builds the camera of :meth:`image` (called once, at the first image).
    goal : task-space goal to mark in green, or ``None``.
    max_reference_points : map about this many reference points (a stride), or all with ``None``.
    """

    def __init__(
        self,
        sim: Any,
        to_world: Callable[[np.ndarray], np.ndarray],
        camera: Callable[[], Camera],
        goal: np.ndarray | None = None,
        max_reference_points: int | None = None,
    ) -> None:
        self.sim, self.to_world, self._make_camera = sim, to_world, camera
        self.goal, self.max_reference_points = goal, max_reference_points
        self._camera: Camera | None = None
        self._gui_items: list[int] = []
        self.reset()

    def reset(self) -> None:
        """Forget the previous episode's points."""
        self._reference: np.ndarray | None = None
        self._path = np.zeros((0, 3))

    def _reference_world(self, reference: np.ndarray) -> np.ndarray:
        if self._reference is None:
            n = self.max_reference_points
            self._reference = self.to_world(
                reference if n is None else reference[:: max(1, len(reference) // n)]
            )
        return self._reference

    def _path_world(self, path: np.ndarray) -> np.ndarray:
        if len(self._path) < len(path):
            self._path = np.concatenate([self._path, self.to_world(path[len(self._path) :])])
        return self._path[: len(path)]

    def image(self, reference: np.ndarray, path: np.ndarray) -> np.ndarray:
        """An ``(H, W, 3)`` uint8 TinyRenderer image with ``reference`` and ``path`` (task points) drawn."""
        if self._camera is None:
            self._camera = self._make_camera()
        cam = self._camera
        img = self.sim.camera_image(cam.width, cam.height, cam.view, cam.projection)
        ref_px, ref_ok = cam.project(self._reference_world(reference))
        draw_polyline(img, ref_px, REFERENCE_RGB, 3, ref_ok)
        path_px, path_ok = cam.project(self._path_world(path))
        draw_polyline(img, path_px, PATH_RGB, 2, path_ok)
        if self.goal is not None:
            goal_px, _ = cam.project(self.to_world(self.goal))
            draw_marker(img, goal_px[0], GOAL_RGB, 4)
        return img

    def gui_reference(self, reference: np.ndarray) -> None:
        """GUI: replace the drawn reference by ``reference`` (about 100 debug lines)."""
        for item in self._gui_items:
            self.sim.removeUserDebugItem(item)
        pts = self.to_world(reference[:: max(1, len(reference) // 100)])
        colour = np.array(REFERENCE_RGB) / 255
        self._gui_items = [
            self.sim.addUserDebugLine(a, b, colour, 2) for a, b in zip(pts[:-1], pts[1:], strict=True)
        ]

    def gui_step(self, a: np.ndarray, b: np.ndarray) -> None:
        """GUI: draw the executed segment from task point ``a`` to ``b``."""
        wa, wb = self.to_world(np.stack([a, b]))
        self._gui_items.append(self.sim.addUserDebugLine(wa, wb, np.array(PATH_RGB) / 255, 3))
