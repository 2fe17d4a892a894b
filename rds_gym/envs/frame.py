"""The task frame: a plane in the world with 2-D coordinates in dataset units (LASA millimetres).

It is where dataset units meet metres, and the only place where they do (:data:`METRES_PER_UNIT`): a
dataset point ``(x, y)`` is the world point ``origin + scale * (x * x_axis + y * y_axis)``. With the
defaults the plane is ``z = 0.25 m``, the dataset origin (every LASA shape's goal) 0.46 m in front of the
arm's base, dataset ``+y`` pointing away from the robot (world ``+x``) and dataset ``+x`` to the robot's
right (world ``-y``): seen from above with the robot at the bottom, the drawing looks like the dataset's
plot.

The scale, 1 mm of data = 5 mm of drawing, makes the largest LASA shape (about 51 mm across) 0.26 m
wide and the union of all 26 shapes (about 100 mm x 95 mm) 0.5 m x 0.47 m. Larger scales leave parts
of some shapes outside what the Panda reaches with its gripper pointing straight down (0.006 already
does, for NShape near the base and RShape far from it); at this scale every demonstration of every
shape is reachable with a margin of 5 mm of data in all directions.

Every conversion is written once, component by component, so it applies alike to plain floats (the
per-step path: several times cheaper than numpy calls on 3-vectors) and to arrays of points.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rds_gym import validation

METRES_PER_UNIT = 0.005
"""World metres per dataset unit (LASA millimetre): the one scale between data and simulation."""

Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class TaskFrame:
    """A plane in the world with 2-D coordinates in dataset units.

    Attributes
    ----------
    origin : world point (m) of the dataset origin (the goal of every LASA shape).
    x_axis, y_axis : orthonormal world directions of dataset ``+x`` and ``+y``.
    scale : metres per dataset unit.
    """

    origin: Vec3 = (0.46, 0.0, 0.25)
    x_axis: Vec3 = (0.0, -1.0, 0.0)
    y_axis: Vec3 = (1.0, 0.0, 0.0)
    scale: float = METRES_PER_UNIT
    _rows: tuple[Vec3, Vec3] = field(init=False, repr=False, compare=False)
    _inv_scale: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("origin", "x_axis", "y_axis"):
            object.__setattr__(self, name, tuple(validation.vector(name, getattr(self, name), 3).tolist()))
        object.__setattr__(self, "scale", validation.positive("scale", self.scale))
        axes = np.array([self.x_axis, self.y_axis])
        if not np.allclose(axes @ axes.T, np.eye(2)):
            raise ValueError("x_axis and y_axis must be orthonormal")
        object.__setattr__(self, "_rows", (self.x_axis, self.y_axis))
        object.__setattr__(self, "_inv_scale", 1.0 / self.scale)

    @property
    def normal(self) -> np.ndarray:
        """World unit normal ``x_axis × y_axis`` of the plane (up, with the defaults)."""
        return np.cross(self.x_axis, self.y_axis)

    # -- the conversions, component by component: floats (one point) or arrays alike --------------
    def point_to_world(self, x: Any, y: Any) -> tuple[Any, Any, Any]:
        """World coordinates (m) of the task point ``(x, y)`` (dataset units)."""
        (x0, x1, x2), (y0, y1, y2) = self._rows
        (o0, o1, o2), s = self.origin, self.scale
        return o0 + s * (x * x0 + y * y0), o1 + s * (x * x1 + y * y1), o2 + s * (x * x2 + y * y2)

    def vector_to_task(self, wx: Any, wy: Any, wz: Any) -> tuple[Any, Any]:
        """Task components (dataset units) of a world vector (m); the out-of-plane part is dropped."""
        (x0, x1, x2), (y0, y1, y2), k = *self._rows, self._inv_scale
        return (x0 * wx + x1 * wy + x2 * wz) * k, (y0 * wx + y1 * wy + y2 * wz) * k

    def point_to_task(self, wx: Any, wy: Any, wz: Any) -> tuple[Any, Any]:
        """Task coordinates of a world point (m): its offset from the origin, in the plane."""
        o0, o1, o2 = self.origin
        return self.vector_to_task(wx - o0, wy - o1, wz - o2)

    def state_to_task(self, position: Sequence[float], velocity: Sequence[float]) -> tuple[np.ndarray, Vec2]:
        """A world position (m) and velocity (m/s) as a task position ``(2,)`` array and velocity pair."""
        return np.array(self.point_to_task(*position)), self.vector_to_task(*velocity)

    # -- arrays of points --------------------------------------------------------------------------
    def to_world(self, p: Any) -> np.ndarray:
        """Task points ``(..., 2)`` (dataset units) to world points ``(..., 3)`` (m) in the plane."""
        p = np.asarray(p, dtype=float)
        return np.stack(np.broadcast_arrays(*self.point_to_world(p[..., 0], p[..., 1])), axis=-1)

    def to_task(self, w: Any) -> np.ndarray:
        """World points ``(..., 3)`` to task coordinates ``(..., 2)``; the out-of-plane part is dropped."""
        w = np.asarray(w, dtype=float)
        return np.stack(self.point_to_task(w[..., 0], w[..., 1], w[..., 2]), axis=-1)

    def vel_to_task(self, v: Any) -> np.ndarray:
        """World velocities ``(..., 3)`` (m/s) to task velocities ``(..., 2)`` (dataset units/s)."""
        v = np.asarray(v, dtype=float)
        return np.stack(self.vector_to_task(v[..., 0], v[..., 1], v[..., 2]), axis=-1)
