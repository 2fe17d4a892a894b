"""Drawing a LASA shape with the end effector in a horizontal plane in front of the arm.

The shape lives in a :class:`~rds_gym.envs.frame.TaskFrame` (dataset millimetres; 1 mm of data is
:data:`~rds_gym.envs.frame.METRES_PER_UNIT` = 5 mm in the world). An episode starts at the first point
of one of the shape's 7 demonstrations and is scored against that demonstration; the goal is the
dataset origin, where every LASA demonstration ends.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np

from rds_gym import validation
from rds_gym.data import lasa
from rds_gym.envs import render
from rds_gym.envs.controllers import CartesianVelocityController
from rds_gym.envs.frame import METRES_PER_UNIT, TaskFrame
from rds_gym.envs.robot import Arm, ArmModel
from rds_gym.envs.sim import Sim
from rds_gym.envs.tasks.base import ReferenceTask
from rds_gym.envs.tasks.scoring import RewardConfig

__all__ = ["DEFAULT_MAX_SPEED", "MAX_DEMO_SPEED", "METRES_PER_UNIT", "WORKSPACE", "LasaDrawTask", "TaskFrame"]

WORKSPACE = np.array([[-60.0, 60.0], [-60.0, 60.0]])
"""Task-frame box (dataset units, rows x and y) that position set-points are clamped to.

It holds every LASA demonstration (x in [-50, 48.4], y in [-44.8, 49.8]) with 10 mm to spare. Its
far corners are beyond the arm's reach; there the end effector gets as close as the IK can.
"""

MAX_DEMO_SPEED = 71.3
"""Largest speed (mm/s) over all 7 x 26 LASA single-shape demonstrations (Zshape)."""

DEFAULT_MAX_SPEED = 100.0
"""Default action scale (mm/s per axis): 1.4 x :data:`MAX_DEMO_SPEED`, enough for every demonstration."""


class LasaDrawTask(ReferenceTask):
    """One LASA shape: its 7 demonstrations (each a reference and a start), the goal, the workspace.

    Parameters
    ----------
    shape : one of :data:`rds_gym.data.lasa.NAMES`.
    demo : index (0..6) every episode uses unless ``reset(options={"demo": i})`` says otherwise;
        ``None`` draws one from ``demos`` at each reset (seeded).
    demos : indices (0..6) of the training demonstrations a reset draws from; default all 7.
    n_points : sub-sample each demonstration to this many points (>= 2, ``Demonstration.subsample``);
        default keeps all 1000.
    reward : reward weights; default :attr:`DEFAULT_REWARD`.
    frame : where the plane is in the world; default :class:`TaskFrame`'s.
    """

    name = "lasa_draw"
    units = "mm"
    DEFAULT_MAX_STEPS = 700
    """17.5 s: twice the longest LASA demonstration (8.72 s, Snake)."""
    DEFAULT_MAX_SPEED = DEFAULT_MAX_SPEED
    DEFAULT_REWARD = RewardConfig(
        area_scale=100.0, success_bonus=10.0, distance_penalty=0.1, goal_tolerance=1.0
    )
    render_goal = True
    BASE_POSITIONS: ClassVar[Mapping[str, tuple[float, float, float]]] = MappingProxyType(
        {
            "panda": (0.0, 0.0, 0.0),
            # The flange has no tool: a 0.35 m pedestal, 5 cm forward, lets it reach every LASA demo.
            "kuka_iiwa": (0.05, 0.0, 0.35),
        }
    )
    """World position (m) of each arm's base, where it reaches the whole task frame (by arm name)."""
    PERTURBATIONS: ClassVar[Mapping[str, Mapping[str, Any]]] = MappingProxyType(
        {
            "noise": {"start_noise": 3.0},
            "push": {
                "perturbation": {"kind": "push", "start": 1.0, "duration": 0.5, "velocity": (40.0, -40.0)}
            },
            "hold": {"perturbation": {"kind": "hold", "start": 1.0, "duration": 1.0}},
        }
    )
    """Evaluation perturbations in mm: 3 mm uniform start noise per axis, a 0.5 s push of 40 mm/s per
    axis at 1 s, the arm held for 1 s from 1 s."""
    shape: str
    frame: TaskFrame

    def __init__(
        self,
        shape: str = "GShape",
        demo: int | None = None,
        demos: Sequence[int] | None = None,
        n_points: int | None = None,
        reward: RewardConfig = DEFAULT_REWARD,
        frame: TaskFrame | None = None,
    ) -> None:
        self.shape = validation.choice("shape", shape, lasa.NAMES)
        all_demos = list(lasa.load(shape).demos)
        if n_points is not None:
            n = validation.positive_int("n_points", n_points, minimum=2)  # one point has no duration
            if n > all_demos[0].n_samples:
                raise ValueError(f"n_points must be <= {all_demos[0].n_samples}, got {n_points!r}")
            all_demos = [d.subsample(n) for d in all_demos]
        self.frame = TaskFrame() if frame is None else frame
        self.workspace = WORKSPACE.copy()
        super().__init__(
            goal=np.zeros(2),
            demonstrations=all_demos,
            references=all_demos,
            starts=np.array([d.pos[0] for d in all_demos]),
            train_indices=self._train_indices(demos, len(all_demos)),
            default_index=demo,
            reward=reward,
            bounds=self.workspace,
        )

    @staticmethod
    def _train_indices(demos: Sequence[int] | None, n: int) -> tuple[int, ...]:
        if demos is None:
            return tuple(range(n))
        if isinstance(demos, (str, bytes)) or not isinstance(demos, Sequence):
            raise TypeError(f"demos must be a sequence of indices or None, got {demos!r}")
        idx = tuple(validation.non_negative_int("demos", i) for i in demos)
        if not idx or any(i >= n for i in idx) or len(set(idx)) != len(idx):
            raise ValueError(f"demos must be distinct indices in [0, {n - 1}], got {demos!r}")
        return idx

    def base_position(self, model: ArmModel) -> tuple[float, float, float]:
        """The arm's base in :attr:`BASE_POSITIONS`; an arm without an entry raises ``ValueError``."""
        if model.name not in self.BASE_POSITIONS:
            raise ValueError(
                f"LasaDrawTask has no base position for robot {model.name!r}: add it to "
                f"LasaDrawTask.BASE_POSITIONS (known: {', '.join(self.BASE_POSITIONS)})"
            )
        return self.BASE_POSITIONS[model.name]

    def make_controller(
        self, arm: Arm, max_speed: float, control_dt: float, perturbation: Any
    ) -> CartesianVelocityController:
        return CartesianVelocityController(
            arm, self.frame, self.workspace, max_speed, control_dt, perturbation
        )

    def camera(self, width: int, height: int) -> render.Camera:
        """A top view of the workspace, dataset ``+y`` up in the picture."""
        target = self.frame.to_world(self.workspace.mean(axis=1))
        up = np.asarray(self.frame.y_axis)
        return render.Camera.look_at(target + 1.25 * self.frame.normal, target, up, width, height, fov=30)

    def build_scene(self, sim: Sim) -> None:
        """A pale board under the workspace (drawn only: no collision shape, no mass)."""
        ws = self.workspace
        half = 0.5 * (ws[:, 1] - ws[:, 0]) * self.frame.scale
        centre = self.frame.to_world(ws.mean(axis=1))
        sim.add_visual_box(
            (half[1], half[0], 0.001), centre - np.array([0, 0, 0.004]), (0.96, 0.96, 0.93, 1.0)
        )
