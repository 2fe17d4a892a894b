"""Drawing a LASA shape with the end effector in a horizontal plane in front of the arm.

The task frame is where dataset units meet metres, and the only place where they do
(:data:`METRES_PER_UNIT`): a dataset point ``(x, y)`` (mm) is the world point
``origin + METRES_PER_UNIT * (x * x_axis + y * y_axis)``. With the defaults the shape lies in the
plane ``z = 0.25 m``, its goal (the dataset origin) 0.46 m in front of the base, dataset ``+y`` pointing
away from the robot (world ``+x``) and dataset ``+x`` to the robot's right (world ``-y``): seen from
above with the robot at the bottom, the drawing looks like the dataset's plot.

The scale, 1 mm of data = 5 mm of drawing, makes the largest LASA shape (about 51 mm across) 0.26 m
wide, and the union of all 26 shapes (about 100 mm x 95 mm) 0.5 m x 0.47 m. Larger scales leave
parts of some shapes outside what the Panda reaches with its gripper pointing straight down
(0.006 already does, for NShape near the base and RShape far from it); at this scale every
demonstration of every shape is reachable with a margin of 5 mm of data in all directions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration

METRES_PER_UNIT = 0.005
"""World metres per dataset unit (LASA millimetre): the one scale between data and simulation."""

WORKSPACE = np.array([[-60.0, 60.0], [-60.0, 60.0]])
"""Task-frame box (dataset units, rows x and y) that position set-points are clamped to.

It holds every LASA demonstration (x in [-50, 48.4], y in [-44.8, 49.8]) with 10 mm to spare. Its
far corners are beyond the arm's reach; there the end effector gets as close as the IK can.
"""

MAX_DEMO_SPEED = 71.3
"""Largest speed (mm/s) over all 7 x 26 LASA single-shape demonstrations (Zshape)."""

DEFAULT_MAX_SPEED = 100.0
"""Default action scale (mm/s per axis): 1.4 x :data:`MAX_DEMO_SPEED`, enough for every demonstration."""


@dataclass(frozen=True)
class TaskFrame:
    """A plane in the world with 2-D coordinates in dataset units.

    Attributes
    ----------
    origin : world point (m) of the dataset origin (the goal of every LASA shape).
    x_axis, y_axis : orthonormal world directions of dataset ``+x`` and ``+y``.
    scale : metres per dataset unit.
    """

    origin: tuple[float, float, float] = (0.46, 0.0, 0.25)
    x_axis: tuple[float, float, float] = (0.0, -1.0, 0.0)
    y_axis: tuple[float, float, float] = (1.0, 0.0, 0.0)
    scale: float = METRES_PER_UNIT
    _axes: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        axes = np.array([self.x_axis, self.y_axis], dtype=float)
        if not np.allclose(axes @ axes.T, np.eye(2)):
            raise ValueError("x_axis and y_axis must be orthonormal")
        if not self.scale > 0:
            raise ValueError(f"scale must be positive, got {self.scale}")
        object.__setattr__(self, "_axes", axes)

    @property
    def normal(self) -> np.ndarray:
        return np.cross(self._axes[0], self._axes[1])

    def to_world(self, p: np.ndarray) -> np.ndarray:
        """Task points ``(..., 2)`` (dataset units) to world points ``(..., 3)`` (m) in the plane."""
        return np.asarray(self.origin) + self.scale * (np.asarray(p, dtype=float) @ self._axes)

    def to_task(self, w: Sequence[float]) -> np.ndarray:
        """World points ``(..., 3)`` to task coordinates ``(..., 2)``; the out-of-plane part is dropped."""
        return (self._axes @ (np.asarray(w, dtype=float) - self.origin).T).T / self.scale

    def vel_to_task(self, v: Sequence[float]) -> np.ndarray:
        """World velocities (m/s) to task velocities (dataset units/s)."""
        return (self._axes @ np.asarray(v, dtype=float).T).T / self.scale


class LasaDrawTask:
    """One LASA shape: its training demonstrations, the goal, the start states.

    Parameters
    ----------
    shape : one of :data:`rds_gym.data.lasa.NAMES`.
    demos : indices (0..6) of the training demonstrations; default all 7.
    n_points : sub-sample each demonstration to this many points (``Demonstration.subsample``);
        default keeps all 1000.
    """

    def __init__(self, shape: str, demos: Sequence[int] | None = None, n_points: int | None = None) -> None:
        motion = lasa.load(shape)  # raises ValueError naming the valid shapes
        self.shape = shape
        all_demos = list(motion.demos)
        if n_points is not None:
            all_demos = [d.subsample(int(n_points)) for d in all_demos]
        self.all_demos: list[Demonstration] = all_demos
        idx = list(range(len(all_demos))) if demos is None else [int(i) for i in demos]
        if not idx or any(not 0 <= i < len(all_demos) for i in idx) or len(set(idx)) != len(idx):
            raise ValueError(f"demos must be distinct indices in [0, {len(all_demos) - 1}], got {demos!r}")
        self.train_indices = tuple(idx)
        self.demonstrations: list[Demonstration] = [all_demos[i] for i in idx]
        self.goal = np.zeros(2)
        self.workspace = WORKSPACE.copy()

    @property
    def max_duration(self) -> float:
        return max(d.duration for d in self.demonstrations)

    @property
    def min_duration(self) -> float:
        return min(d.duration for d in self.demonstrations)

    def choose(self, demo: int | None, rng: np.random.Generator) -> int:
        """Index (0..6) of the episode's demonstration: ``demo``, or drawn from the training set if None."""
        if demo is None:
            return self.train_indices[int(rng.integers(len(self.train_indices)))]
        demo = int(demo)
        if not 0 <= demo < len(self.all_demos):
            raise ValueError(f"demo must be in [0, {len(self.all_demos) - 1}], got {demo}")
        return demo

    def start(self, demo: Demonstration, noise: float, rng: np.random.Generator) -> np.ndarray:
        """The demonstration's first point plus uniform noise in ``[-noise, noise]`` per axis, in the box."""
        p = demo.pos[0].copy()
        if noise > 0:
            p += rng.uniform(-noise, noise, size=2)
        return self.clamp(p)

    def clamp(self, p: np.ndarray) -> np.ndarray:
        return np.clip(p, self.workspace[:, 0], self.workspace[:, 1])
