"""Joint-space point-to-point reshaping: the paper's high-dimensional experiment (Sec. V-C) on 7 joints.

The original motion is the linear DS ``qdot = gain (q_goal - q)`` from ``q_start``. The demonstration
(``rds_gym.data.synthetic.offset_line_demonstration``) is a straight line from the DS state at
``t_window[0]`` to that state + ``offset`` (+20 deg per joint by default), traversed at constant speed
over ``t_window`` = [0.25, 1.25] s. The *reference* the arm is scored against is a whole point-to-point
motion built from these pieces:

1. ``0 <= t < t0``: the original DS from ``q_start``;
2. ``t0 <= t <= t1``: the demonstrated line (the demonstration itself);
3. ``t1 < t <= t1 + tail``: the original DS again, from the line's end to ``q_goal``.

After ``tail`` (2.5 s) the DS is within ``exp(-gain * tail)`` (5.5e-4 at gain 3) of its remaining distance
to the goal, i.e. within about 1e-3 rad of ``q_goal``; the reference then stays at its last point.
Angles are radians everywhere. The default start and goal of each arm are in :data:`START_GOAL_DEG`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from rds_gym import validation
from rds_gym.data.demonstration import Demonstration
from rds_gym.data.synthetic import TWENTY_DEG, linear_ds_trajectory, offset_line_demonstration
from rds_gym.envs import render
from rds_gym.envs.controllers import JointVelocityController
from rds_gym.envs.robot import Arm, ArmModel, arm_model
from rds_gym.envs.tasks.base import ReferenceTask
from rds_gym.envs.tasks.scoring import RewardConfig

DEFAULT_MAX_SPEED = 2.0
"""Default action scale (rad/s per joint): above the reference's peak speed (1.83 rad/s), below the
Panda's smallest joint velocity limit (2.175 rad/s)."""

LIMIT_MARGIN = np.deg2rad(2.0)
"""How far (rad) every reference point must stay inside the joint limits."""


START_GOAL_DEG: Mapping[str, tuple[tuple[float, ...], tuple[float, ...]]] = MappingProxyType(
    {
        "panda": (
            (20.0, 10.0, 10.0, -110.0, -10.0, 110.0, 30.0),
            (-15.0, 35.0, -20.0, -80.0, 20.0, 130.0, 60.0),
        ),
        "kuka_iiwa": (
            (20.0, 40.0, 10.0, -70.0, -10.0, 50.0, 30.0),
            (-15.0, 65.0, -20.0, -40.0, 20.0, 70.0, 60.0),
        ),
    }
)
"""Default start and goal (deg) per arm name: well inside the joint limits, the reference (with its
+20 deg line) included, at most 35 deg apart per joint (so the reference's peak speed, 3/s x 35 deg =
1.83 rad/s, is below the joint speed limits)."""


def default_start_goal(robot: str | ArmModel) -> tuple[np.ndarray, np.ndarray]:
    """The default start and goal (rad) of an arm (:data:`START_GOAL_DEG`); an arm without an entry
    raises ``ValueError`` (pass ``start`` and ``goal``, or add it)."""
    model = arm_model(robot)
    if model.name not in START_GOAL_DEG:
        raise ValueError(
            f"JointReshapeTask has no default start and goal for robot {model.name!r}: pass start= and "
            f"goal= (rad) or add it to START_GOAL_DEG (known: {', '.join(START_GOAL_DEG)})"
        )
    start, goal = START_GOAL_DEG[model.name]
    return np.deg2rad(start), np.deg2rad(goal)


class JointReshapeTask(ReferenceTask):
    """Start, goal, demonstration and reference of one joint-space reshaping problem.

    Parameters
    ----------
    start, goal : configurations (rad), shape ``(n,)``; :meth:`attach` checks ``n`` against the arm.
    gain : DS gain of ``qdot = gain (goal - q)``.
    t_window : time interval of the demonstrated line (s).
    offset : added to every joint along the line (rad; scalar or ``(n,)``).
    tail : duration (s) of the final DS segment of the reference.
    n_points : samples of the demonstration.
    reference_dt : sampling period (s) of the DS parts of the reference.
    reward : reward weights; default :attr:`DEFAULT_REWARD`.
    """

    name = "joint_reshape"
    units = "rad"
    DEFAULT_MAX_STEPS = 300
    """7.5 s: twice the 3.75 s reference."""
    DEFAULT_MAX_SPEED = DEFAULT_MAX_SPEED
    DEFAULT_REWARD = RewardConfig(
        area_scale=0.01, success_bonus=10.0, distance_penalty=10.0, goal_tolerance=0.01
    )
    START_GOAL_DEG = START_GOAL_DEG
    PERTURBATIONS: ClassVar[Mapping[str, Mapping[str, Any]]] = MappingProxyType(
        {
            "noise": {"start_noise": 0.05},
            "push": {"perturbation": {"kind": "push", "start": 0.5, "duration": 0.3, "velocity": (0.8,) * 7}},
            "hold": {"perturbation": {"kind": "hold", "start": 0.5, "duration": 0.5}},
        }
    )
    """Evaluation perturbations in rad: 0.05 rad uniform start noise per joint, a 0.3 s push of
    0.8 rad/s per joint at 0.5 s, the arm held for 0.5 s from 0.5 s."""

    def __init__(
        self,
        start: npt.ArrayLike,
        goal: npt.ArrayLike,
        gain: float = 3.0,
        t_window: tuple[float, float] = (0.25, 1.25),
        offset: float | Sequence[float] = TWENTY_DEG,
        tail: float = 2.5,
        n_points: int = 100,
        reference_dt: float = 0.0025,
        reward: RewardConfig = DEFAULT_REWARD,
    ) -> None:
        self.start = validation.finite_array("start", start, ndim=1)
        n = self.start.size
        goal_q = validation.vector("goal", goal, n)
        self.gain = self.ds_gain = validation.positive("gain", gain)
        tail = validation.positive("tail", tail)
        reference_dt = validation.positive("reference_dt", reference_dt)
        if not (isinstance(t_window, Sequence) and len(t_window) == 2):
            raise TypeError(f"t_window must be (t0, t1) in seconds, got {t_window!r}")
        t_window = (
            validation.non_negative("t_window[0]", t_window[0]),
            validation.real("t_window[1]", t_window[1]),
        )
        offset_arr = validation.finite_array("offset", offset)
        if offset_arr.shape not in ((), (n,)):
            raise ValueError(f"offset must be a number or {n} numbers (rad), got shape {offset_arr.shape}")
        n_points = validation.positive_int("n_points", n_points, minimum=2)
        line = offset_line_demonstration(self.start, goal_q, self.gain, t_window, offset_arr, n_points)
        t0, t1 = float(line.t[0]), float(line.t[-1])
        t_head = np.linspace(0.0, t0, int(round(t0 / reference_dt)), endpoint=False)
        t_tail = np.linspace(0.0, tail, max(1, int(round(tail / reference_dt))) + 1)[1:]
        head = linear_ds_trajectory(self.start, goal_q, self.gain, t_head)
        rest = linear_ds_trajectory(line.pos[-1], goal_q, self.gain, t_tail)
        pos = np.concatenate([head, line.pos, rest])
        vel = np.concatenate([self.gain * (goal_q - head), line.vel, self.gain * (goal_q - rest)])
        reference = Demonstration(pos=pos, vel=vel, t=np.concatenate([t_head, line.t, t1 + t_tail]))
        super().__init__(
            goal=goal_q,
            demonstrations=[line],
            references=[reference],
            starts=self.start[None],
            train_indices=(0,),
            default_index=0,
            reward=reward,
        )

    @property
    def duration(self) -> float:
        """Length of the reference (s)."""
        return self.references[0].duration

    def attach(self, arm: Arm) -> None:
        """Take the arm's joint limits as bounds; the reference must stay :data:`LIMIT_MARGIN` inside."""
        if self.dim != arm.dof:
            raise ValueError(f"start and goal must have {arm.dof} joint angles (rad), got {self.dim}")
        pos = self.references[0].pos
        lo, hi = arm.lower + LIMIT_MARGIN, arm.upper - LIMIT_MARGIN
        bad = np.nonzero(np.any((pos < lo) | (pos > hi), axis=0))[0]
        if bad.size:
            raise ValueError(
                f"the reference leaves the joint limits (with {np.rad2deg(LIMIT_MARGIN):.0f} deg margin) "
                f"on joints {bad.tolist()}: choose another start, goal or offset"
            )
        self.bounds = np.stack([arm.lower, arm.upper], axis=1)

    def make_controller(
        self, arm: Arm, max_speed: float, control_dt: float, perturbation: Any
    ) -> JointVelocityController:
        assert self.bounds is not None, "attach() sets the bounds"
        return JointVelocityController(arm, self.bounds, max_speed, control_dt, perturbation)

    def camera(self, width: int, height: int) -> render.Camera:
        """The arm seen from the front left, a little from above."""
        return render.Camera.orbit((0.35, 0.0, 0.3), 1.9, 120.0, -35.0, width, height)
