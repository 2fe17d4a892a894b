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
Angles are radians everywhere.

The default start and goal differ by at most 35 deg per joint, so the DS's peak joint speed,
``gain * 35 deg`` = 1.83 rad/s, is below the Panda's smallest velocity limit (2.175 rad/s).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rds_gym.data.demonstration import Demonstration
from rds_gym.data.synthetic import TWENTY_DEG, linear_ds_trajectory, offset_line_demonstration

DEFAULT_START_GOAL_DEG: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = {
    "panda": ((20.0, 10.0, 10.0, -110.0, -10.0, 110.0, 30.0), (-15.0, 35.0, -20.0, -80.0, 20.0, 130.0, 60.0)),
    "kuka_iiwa": (
        (20.0, 40.0, 10.0, -70.0, -10.0, 50.0, 30.0),
        (-15.0, 65.0, -20.0, -40.0, 20.0, 70.0, 60.0),
    ),
}
"""Per arm: start and goal configurations (deg) well inside the joint limits, lines included."""

DEFAULT_MAX_SPEED = 2.0
"""Default action scale (rad/s per joint): above the reference's peak speed (1.83 rad/s), below the
Panda's smallest joint velocity limit (2.175 rad/s)."""

LIMIT_MARGIN = np.deg2rad(2.0)
"""How far (rad) every reference point must stay inside the joint limits."""


class JointReshapeTask:
    """Start, goal, demonstration and reference of one joint-space reshaping problem.

    Parameters
    ----------
    start, goal : configurations (rad), shape ``(n,)``.
    lower, upper : joint limits (rad); every reference point must be :data:`LIMIT_MARGIN` inside.
    gain : DS gain of ``qdot = gain (goal - q)``.
    t_window : time interval of the demonstrated line (s).
    offset : added to every joint along the line (rad; scalar or ``(n,)``).
    tail : duration (s) of the final DS segment of the reference.
    n_points : samples of the demonstration.
    reference_dt : sampling period (s) of the DS parts of the reference.
    """

    def __init__(
        self,
        start: Sequence[float],
        goal: Sequence[float],
        lower: np.ndarray,
        upper: np.ndarray,
        gain: float = 3.0,
        t_window: tuple[float, float] = (0.25, 1.25),
        offset: float | Sequence[float] = TWENTY_DEG,
        tail: float = 2.5,
        n_points: int = 100,
        reference_dt: float = 0.0025,
    ) -> None:
        self.start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        n = lower.size
        for name, q in (("start", self.start), ("goal", self.goal)):
            if q.shape != (n,) or not np.all(np.isfinite(q)):
                raise ValueError(f"{name} must be {n} finite joint angles (rad), got {q!r}")
        if not (np.isfinite(gain) and gain > 0):
            raise ValueError(f"gain must be positive, got {gain}")
        if not (np.isfinite(tail) and tail > 0):
            raise ValueError(f"tail must be positive, got {tail}")
        self.gain = float(gain)
        line = offset_line_demonstration(self.start, self.goal, self.gain, t_window, offset, n_points)
        self.demonstrations: list[Demonstration] = [line]
        t0, t1 = float(line.t[0]), float(line.t[-1])
        if not (np.isfinite(reference_dt) and reference_dt > 0):
            raise ValueError(f"reference_dt must be positive, got {reference_dt}")
        t_head = np.linspace(0.0, t0, int(round(t0 / reference_dt)), endpoint=False)
        t_tail = np.linspace(0.0, tail, max(1, int(round(tail / reference_dt))) + 1)[1:]
        head = linear_ds_trajectory(self.start, self.goal, self.gain, t_head)
        rest = linear_ds_trajectory(line.pos[-1], self.goal, self.gain, t_tail)
        pos = np.concatenate([head, line.pos, rest])
        vel = np.concatenate([self.gain * (self.goal - head), line.vel, self.gain * (self.goal - rest)])
        self.reference = Demonstration(pos=pos, vel=vel, t=np.concatenate([t_head, line.t, t1 + t_tail]))
        """The whole point-to-point reference (DS, line, DS) as a demonstration."""
        lo, hi = lower + LIMIT_MARGIN, upper - LIMIT_MARGIN
        bad = np.nonzero(np.any((pos < lo) | (pos > hi), axis=0))[0]
        if bad.size:
            raise ValueError(
                f"the reference leaves the joint limits (with {np.rad2deg(LIMIT_MARGIN):.0f} deg margin) "
                f"on joints {bad.tolist()}: choose another start, goal or offset"
            )
        self.lower, self.upper = lower, upper

    @property
    def duration(self) -> float:
        """Length of the reference (s)."""
        return self.reference.duration

    def start_state(self, noise: float, rng: np.random.Generator) -> np.ndarray:
        """``start`` plus uniform noise in ``[-noise, noise]`` rad per joint, clipped into the limits."""
        q = self.start.copy()
        if noise > 0:
            q += rng.uniform(-noise, noise, size=q.size)
        return np.clip(q, self.lower, self.upper)


def default_start_goal(robot: str) -> tuple[np.ndarray, np.ndarray]:
    """The default start and goal (rad) for an arm name in :data:`DEFAULT_START_GOAL_DEG`."""
    s, g = DEFAULT_START_GOAL_DEG[robot]
    return np.deg2rad(s), np.deg2rad(g)
