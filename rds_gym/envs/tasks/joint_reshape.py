"""Joint-space point-to-point reshaping: the paper's high-dimensional experiment (Sec. V-C) on 7 joints.

The design
----------
*What is reshaped.* The base system is the paper's linear DS ``qdot = gain (q_goal - q)`` (gain 3).
From any start it moves along the **straight line** to the goal in joint space. The paper reshapes
it with 100 data on a straight line of +20 deg per joint traversed over [0.25, 1.25] s from the base
motion's state at 0.25 s.

*The demonstrations* (:func:`rds_gym.data.synthetic.via_line_demonstration`) are whole
point-to-point motions built from the paper's pieces: the paper's line, +20 deg on every joint at
constant speed for 1 s, then the base system from the line's end (the *corner*) to the goal. What
RDS must learn is ``u = qdot_d - f(q_d)``: the line's velocity minus the base system's on the line,
and nothing on the last leg (the base system's own motion, so no data asks ``u`` for anything near
the goal: the paper's locality). Three things differ from the paper's figure, each for a stated
reason:

1. *The line starts with the motion* (:data:`T_WINDOW` = (0, 1) s, not (0.25, 1.25) s). A task that
   measures reshaping must score the two agents that do not reshape, standing still and the base
   system, alike. With the line begun 0.25 s in, the motion first runs 53 % of the way along the
   base system's straight line: the base system gets that part free while standing still is charged
   for it (the fan from the start over it); on these defaults, off the arm, zero action scores 2.0
   times the base system. Begun at the start, the line is radial from the start, so the fan that
   standing still sweeps and the area between the straight line and the demonstrated path are the
   same triangle (start, corner, goal): the two floors score alike by geometry (within the corner's
   rounding, below).
2. *The line hands over to the base system smoothly*: over one time constant of the base system
   (``1 / gain`` = 0.33 s) the position blends from the line into the base motion
   (:func:`rds_gym.data.synthetic.via_line_motion`), so the demonstrated velocity is continuous, as
   an arm's is. A velocity step at the corner is a step in ``u`` that the GP cannot represent; with
   it, Linear+RDS overshot at the corner from the held-out starts (SEA 0.7-1.1 rad², 3-5 times the
   base system's).
3. *The default start and goal* (:data:`START_GOAL_DEG`) put the corner well away from the straight
   line: ``goal - start = (20, 0, 20, 0, 20, 0, 10)`` deg, so the corner-to-goal leg is
   ``(0, -20, 0, -20, 0, -20, -10)`` deg; line 0.92 rad, last leg 0.63 rad, straight line 0.63 rad,
   the corner 0.64 rad from the straight line. Every reference stays well inside the joint limits and
   below 1.2 rad/s per joint (``max_speed`` 2 rad/s; the paper's own start and goal are 6-D and
   95 deg apart on one joint, too fast for the base system on an arm).

*The starts.* Seven motions to the one goal from seven starts, as LASA has seven demonstrations of a
shape: demonstrations 0-2 (the training ones, :data:`rds_gym.protocol.TRAIN_DEMOS`) start on a
circle around the configured ``start`` at 0, 120 and 240 deg, the held-out 3-5 between them at 60,
180 and 300 deg, and 6 at the configured start itself (the centre). The circle's plane is orthogonal
to both the straight line and the line's offset (:func:`start_plane`), so the starts differ in a
direction neither the base system nor the demonstrated skill singles out. Its radius
(:func:`start_spread`, 0.076 rad) is the root-mean-square displacement of the ``"noise"`` condition
(uniform ±0.05 rad per joint): a held-out start is as far from the nearest training start as the
benchmark's start noise moves a start. (Radii of 0.5, 0.25, 0.1 and 0.03 × |offset| were simulated
off the arm before this rule was chosen: at the unfinished earlier radius |offset| / 2 = 0.46 rad the
held-out starts lie beyond the GP's reach and Linear+RDS scores the base system's SEA there; LASA's
own spread, a held-out start's nearest training start at a median 2 % of the path length, would make
the held-out motions copies of the training ones.)

*What is scored.* Each start's reference is its own motion (as in LASA), stored with samples
**spread evenly along its path** (:data:`REFERENCE_POINTS` of them; the agents learn from the
:data:`DEMONSTRATION_POINTS`-sample version, the paper's 100 data). The paper's SEA re-samples the
executed path evenly along its arc length and pairs the points with the reference's samples in order;
a reference sampled evenly in time pairs a fast start with a long dwell at the goal and scores even a
perfect tracing far above 0 (the earlier design's floor was 0.82 rad² of its 0.85-0.94 rad² range).
Sampled along the path, a perfect tracing scores about 0.

*The success tolerance* (:data:`GOAL_TOLERANCE`, 0.27 rad) is what the arm holds under the
exploration noise a learned agent starts with here, not a number chosen against a score: the base
system holding the goal after the reference has ended, every action perturbed by i.i.d. Gaussian noise
of std :data:`TOLERANCE_NOISE_STD` (``exp(-1)``: ``log_std_init = -1`` of this package's PPO
configuration for this environment) and clipped to the action box as the environment clips; the
95th percentile of the distance to the goal over 5 × 2000 steps, rounded up to 0.01 rad. (At
stable-baselines3's default ``log_std_init = 0``, std 1, the same percentile is 0.61 rad, as far as
standing at the start: no tolerance there tells success from standing still.)

The bench's secondary measures scale with the tolerance and were set for LASA's 1 mm: *loose*
success (within 5 tolerances, 1.35 rad here) and the stall radius (5 tolerances) cover this whole task,
so on JointReshape they say nothing (standing still is a loose success).

*Measured* (``python benchmarks/joint_reference.py``, which re-measures the tolerance too, written to
``results/joint/reference.md``): SEA over the seven clean starts, rad², zero action 0.219, base
system 0.210, Linear+RDS (fitted on 0-2) 0.0078 on the seen starts and 0.065 on the held-out ones,
the tracker of the scored demonstration 0.0054; success 0 / 1 / 1 / 1. Angles are radians everywhere.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from rds_gym import validation
from rds_gym.data.synthetic import TWENTY_DEG, via_line_demonstration
from rds_gym.envs import render
from rds_gym.envs.controllers import JointVelocityController
from rds_gym.envs.robot import Arm, ArmModel, arm_model
from rds_gym.envs.tasks.base import ReferenceTask
from rds_gym.envs.tasks.scoring import RewardConfig
from rds_gym.protocol import TRAIN_DEMOS

DEFAULT_MAX_SPEED = 2.0
"""Default action scale (rad/s per joint): above the references' peak joint speed (1.14 rad/s) and the
base system's (1.05 rad/s at the start), below the Panda's smallest joint velocity limit (2.175 rad/s)."""

LIMIT_MARGIN = np.deg2rad(2.0)
"""How far (rad) every reference point must stay inside the joint limits."""

TOLERANCE_NOISE_STD = float(np.exp(-1.0))
"""The action noise std (action units) the success tolerance is measured under: ``log_std_init = -1``,
the initial exploration of this package's PPO configuration for this environment (see the notes)."""

GOAL_TOLERANCE = 0.27
"""Success radius (rad, Euclidean over the joints): the 95th percentile of the base system's distance to
the goal under action noise of std :data:`TOLERANCE_NOISE_STD`, rounded up (see the module notes)."""

TRACKER_GAIN = 0.25
"""The fraction of the one-step correction ``(r_{k+1} - q) / dt`` the scripted tracker
(:class:`rds_gym.agents.references.TrackerAgent`) commands here. The joint arm reaches a new set-point
over about one control step (the base joint first moves back, then overshoots and rings for ~4
steps), so the loop is an integrator with a one-step delay, ``e_{k+1} = e_k - γ e_{k-1}``; the
deadbeat ``γ = 1`` oscillates without end on this arm, and ``γ = 1/4`` is the largest gain with real
roots (critical damping of ``z² - z + γ``)."""

START_NOISE = 0.05
"""Half-width (rad per joint) of the uniform start noise of the ``"noise"`` evaluation condition; it
also sets how far apart the demonstrations start (:func:`start_spread`)."""

T_WINDOW: tuple[float, float] = (0.0, 1.0)
"""When the demonstrated line is traversed (s): the paper's 1 s line, begun at the start of the motion
instead of 0.25 s into it (see the module notes)."""

START_RING_DEG: tuple[float, ...] = (0.0, 120.0, 240.0, 60.0, 180.0, 300.0)
"""Angles (deg) on the circle of starts of demonstrations 0-5 (0-2: training, 3-5: between them);
demonstration 6 starts at the centre."""

DEMONSTRATION_POINTS = 100
"""Samples of each demonstration an agent learns from (the paper's 100 data)."""

REFERENCE_POINTS = 1000
"""Samples of each scored reference (evenly along its path; the SEA's 100-point sub-sample of it is
evenly spread too, and the reward's time-aligned reference interpolates it finely)."""


START_GOAL_DEG: Mapping[str, tuple[tuple[float, ...], tuple[float, ...]]] = MappingProxyType(
    {
        "panda": (
            (-35.0, 35.0, -40.0, -80.0, 0.0, 130.0, 50.0),
            (-15.0, 35.0, -20.0, -80.0, 20.0, 130.0, 60.0),
        ),
        "kuka_iiwa": (
            (-35.0, 65.0, -40.0, -40.0, 0.0, 70.0, 50.0),
            (-15.0, 65.0, -20.0, -40.0, 20.0, 70.0, 60.0),
        ),
    }
)
"""Default centre start and goal (deg) per arm name: well inside the joint limits, every reference
(line and circle of starts included) too (see the module notes)."""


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


def start_plane(chord: np.ndarray, offset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two orthonormal directions orthogonal to ``chord`` (goal - start) and to ``offset`` (the
    demonstrated line), spread over all the joints: Gram-Schmidt on ``chord, offset, a, b`` with the sign
    patterns ``a = (+1, -1, +1, -1, ...)`` and ``b = (+1, +1, -1, -1, +1, +1, ...)``. ``ValueError``
    if the four are linearly dependent (``offset`` parallel to ``chord``, or fewer than 4 joints)."""
    n = chord.size
    j = np.arange(n)
    seeds = [chord, offset, np.where(j % 2 == 0, 1.0, -1.0), np.where(j % 4 < 2, 1.0, -1.0)]
    basis: list[np.ndarray] = []
    for v in seeds:
        w = np.asarray(v, dtype=float).copy()
        for b in basis:
            w -= (w @ b) * b
        norm = float(np.linalg.norm(w))
        if norm <= 1e-9 * max(1.0, float(np.linalg.norm(v))):
            raise ValueError(
                "the circle of starts needs goal - start, the line's offset and the sign patterns "
                f"(+1, -1, ...), (+1, +1, -1, -1, ...) linearly independent ({n} joints)"
            )
        basis.append(w / norm)
    return basis[2], basis[3]


def ring_starts(start: np.ndarray, goal: np.ndarray, offset: np.ndarray, radius: float) -> np.ndarray:
    """The seven starts ``(7, n)``: on the circle of ``radius`` (rad) around ``start`` in
    :func:`start_plane` at :data:`START_RING_DEG`, then ``start`` itself."""
    radius = validation.positive("radius", radius)
    p, q = start_plane(goal - start, offset)
    phi = np.deg2rad(np.asarray(START_RING_DEG))
    ring = start + radius * (np.cos(phi)[:, None] * p + np.sin(phi)[:, None] * q)
    return np.vstack([ring, start[None]])


def start_spread(n_joints: int, start_noise: float = START_NOISE) -> float:
    """The circle of starts' radius (rad): the root-mean-square displacement
    ``start_noise · sqrt(n / 3)`` of a start perturbed by uniform noise in ``[-start_noise, start_noise]``
    on each of ``n`` joints (the ``"noise"`` condition, :data:`START_NOISE`)."""
    return float(start_noise) * float(np.sqrt(n_joints / 3.0))


class JointReshapeTask(ReferenceTask):
    """Goal, starts, demonstrations and references of one joint-space reshaping problem.

    Parameters
    ----------
    start, goal : the centre start and the goal (rad), shape ``(n,)``; :meth:`attach` checks ``n``
        against the arm.
    gain : DS gain of ``qdot = gain (goal - q)``.
    t_window : time interval (s) of the demonstrated line; default :data:`T_WINDOW`.
    offset : the line's displacement (rad; scalar or ``(n,)``; not parallel to goal - start).
    tail : the motions last ``t_window[1] + tail`` seconds.
    n_points : samples of each demonstration.
    reward : reward weights; default :attr:`DEFAULT_REWARD`.
    """

    name = "joint_reshape"
    units = "rad"
    DEFAULT_MAX_STEPS = 300
    """7.5 s: more than twice the 3.5 s references."""
    DEFAULT_MAX_SPEED = DEFAULT_MAX_SPEED
    DEFAULT_REWARD = RewardConfig(
        area_scale=0.01, success_bonus=10.0, distance_penalty=10.0, goal_tolerance=GOAL_TOLERANCE
    )
    START_GOAL_DEG = START_GOAL_DEG
    PERTURBATIONS: ClassVar[Mapping[str, Mapping[str, Any]]] = MappingProxyType(
        {
            "noise": {"start_noise": START_NOISE},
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
        t_window: tuple[float, float] = T_WINDOW,
        offset: float | Sequence[float] = TWENTY_DEG,
        tail: float = 2.5,
        n_points: int = DEMONSTRATION_POINTS,
        reward: RewardConfig = DEFAULT_REWARD,
    ) -> None:
        self.start = validation.finite_array("start", start, ndim=1)
        n = self.start.size
        goal_q = validation.vector("goal", goal, n)
        self.gain = self.ds_gain = validation.positive("gain", gain)
        tail = validation.positive("tail", tail)
        if not (isinstance(t_window, Sequence) and len(t_window) == 2):
            raise TypeError(f"t_window must be (t0, t1) in seconds, got {t_window!r}")
        t_window = (
            validation.non_negative("t_window[0]", t_window[0]),
            validation.real("t_window[1]", t_window[1]),
        )
        if not t_window[1] - t_window[0] > 1.0 / self.gain:
            raise ValueError(
                f"t_window must last longer than the hand-over 1 / gain = {1.0 / self.gain:g} s, "
                f"got {t_window!r}"
            )
        offset_arr = validation.finite_array("offset", offset)
        if offset_arr.shape not in ((), (n,)):
            raise ValueError(f"offset must be a number or {n} numbers (rad), got shape {offset_arr.shape}")
        self.offset = np.broadcast_to(offset_arr, (n,)).astype(float)
        n_points = validation.positive_int("n_points", n_points, minimum=2)
        starts = ring_starts(self.start, goal_q, self.offset, start_spread(n))
        duration = t_window[1] + tail

        def motion(s: np.ndarray, points: int) -> Any:
            return via_line_demonstration(s, goal_q, self.gain, t_window, self.offset, duration, points)

        super().__init__(
            goal=goal_q,
            demonstrations=[motion(s, n_points) for s in starts],
            references=[motion(s, max(n_points, REFERENCE_POINTS)) for s in starts],
            starts=starts,
            train_indices=TRAIN_DEMOS,
            default_index=None,
            reward=reward,
        )

    @property
    def duration(self) -> float:
        """Length of the references (s; they all last ``t_window[1] + tail``)."""
        return self.references[0].duration

    def attach(self, arm: Arm) -> None:
        """Take the arm's joint limits as bounds; every reference must stay :data:`LIMIT_MARGIN` inside."""
        if self.dim != arm.dof:
            raise ValueError(f"start and goal must have {arm.dof} joint angles (rad), got {self.dim}")
        pos = np.concatenate([r.pos for r in self.references])
        lo, hi = arm.lower + LIMIT_MARGIN, arm.upper - LIMIT_MARGIN
        bad = np.nonzero(np.any((pos < lo) | (pos > hi), axis=0))[0]
        if bad.size:
            raise ValueError(
                f"a reference leaves the joint limits (with {np.rad2deg(LIMIT_MARGIN):.0f} deg margin) "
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
        return render.Camera.orbit((0.4, -0.3, 0.3), 1.9, 120.0, -35.0, width, height)
