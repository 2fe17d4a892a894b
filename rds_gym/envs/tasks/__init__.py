"""Tasks: what the arm should do, the reference it is scored against, the reward and success.

A task knows nothing about PyBullet: it works in its own units (dataset millimetres for LASA drawing,
radians for joint reshaping). :class:`ReferenceScore` is the scoring both tasks share: the executed path
is compared, step by step, with a reference re-sampled in time at the control period, using
:func:`rds_gym.metrics.segment_areas` (the code base's one swept-error-area implementation), so an
episode's summed area reward is exactly ``-swept_error_area(path, aligned_reference, resample=None) /
area_scale``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rds_gym import metrics
from rds_gym.data.demonstration import Demonstration


def aligned_reference(demo: Demonstration, control_dt: float, n_steps: int) -> np.ndarray:
    """The demonstration's positions at ``demo.t[0] + k * control_dt`` for ``k = 0..n_steps``.

    Linear interpolation between samples; after the demonstration ends the reference stays at its
    last point. Shape ``(n_steps + 1, d)``.
    """
    if not control_dt > 0:
        raise ValueError(f"control_dt must be positive, got {control_dt}")
    t = demo.t[0] + np.arange(n_steps + 1) * control_dt
    return np.stack([np.interp(t, demo.t, demo.pos[:, i]) for i in range(demo.dim)], axis=1)


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward (see the environments' *Rewards* sections).

    Attributes
    ----------
    area_scale : the per-step area is divided by this (units²).
    success_bonus : added on the step that reaches the goal tolerance.
    distance_penalty : on truncation, ``distance_penalty * distance_to_goal`` is subtracted.
    goal_tolerance : success radius around the goal (task units).
    """

    area_scale: float
    success_bonus: float
    distance_penalty: float
    goal_tolerance: float

    def __post_init__(self) -> None:
        for name in ("area_scale", "goal_tolerance"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a positive number, got {v}")
        for name in ("success_bonus", "distance_penalty"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be a non-negative number, got {v}")


class ReferenceScore:
    """Records one episode's executed path and scores it against an aligned reference.

    Call :meth:`begin` at reset and :meth:`record` after every control step.
    """

    def __init__(self, goal: np.ndarray, reward: RewardConfig) -> None:
        self.goal = np.asarray(goal, dtype=float)
        self.config = reward
        self.reference = np.zeros((1, self.goal.size))
        self.path = np.zeros((1, self.goal.size))
        self.demo_pos = np.zeros((2, self.goal.size))
        self.k = 0
        self.max_steps = 0

    def begin(self, start: np.ndarray, reference: Demonstration, control_dt: float, max_steps: int) -> None:
        """Start an episode at ``start``; ``reference`` is what the path is compared with."""
        self.max_steps = int(max_steps)
        self.reference = aligned_reference(reference, control_dt, self.max_steps)
        self.demo_pos = reference.pos
        self.path = np.empty_like(self.reference)
        self.path[0] = start
        self.k = 0

    def record(self, position: np.ndarray) -> tuple[float, float, bool]:
        """Append the position reached by one more step: ``(area, distance_to_goal, reached)``.

        ``area`` is the tetragon area between the step's segment ``[p_k, p_k+1]`` and the reference
        segment ``[r_k, r_k+1]``. Past ``max_steps`` the reference stays at its end.
        """
        k = self.k + 1
        if k >= len(self.path):  # stepping past the time limit: keep going, reference held
            self.path = np.concatenate([self.path, self.path[-1:]])
            self.reference = np.concatenate([self.reference, self.reference[-1:]])
        self.path[k] = position
        self.k = k
        area = float(metrics.segment_areas(self.path[k - 1 : k + 1], self.reference[k - 1 : k + 1])[0])
        d = position - self.goal
        dist = float(np.sqrt(np.dot(d, d)))
        return area, dist, dist <= self.config.goal_tolerance

    def step_reward(self, area: float, dist: float, success: bool, truncated: bool) -> float:
        """``-area / area_scale + success_bonus [success] - distance_penalty * dist [truncated]``."""
        c = self.config
        r = -area / c.area_scale
        if success:
            r += c.success_bonus
        elif truncated:
            r -= c.distance_penalty * dist
        return r

    def executed_path(self) -> np.ndarray:
        """The positions ``p_0..p_k`` so far (a copy)."""
        return self.path[: self.k + 1].copy()

    def aligned(self) -> np.ndarray:
        """The reference points ``r_0..r_k`` matching :meth:`executed_path` (a copy)."""
        return self.reference[: self.k + 1].copy()

    def sea(self) -> float:
        """The paper's SEA of the executed path against the reference demonstration (path re-sampling)."""
        return metrics.swept_error_area(self.path[: self.k + 1], self.demo_pos, resample="path")
