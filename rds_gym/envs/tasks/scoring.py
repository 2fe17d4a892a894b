"""Scoring against a reference, shared by every task: the executed path versus the reference in time.

The executed path is compared, step by step, with a reference re-sampled in time at the control
period, using :func:`rds_gym.metrics.segment_areas` (the code base's one swept-error-area
implementation), so an episode's summed area reward is exactly
``-swept_error_area(path, aligned_reference, resample=None) / area_scale``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rds_gym import metrics, validation
from rds_gym.data.demonstration import Demonstration


def aligned_reference(demo: Demonstration, control_dt: float, n_steps: int) -> np.ndarray:
    """The demonstration's positions at ``demo.t[0] + k * control_dt`` for ``k = 0..n_steps``.

    Linear interpolation between samples; after the demonstration ends the reference stays at its
    last point. Shape ``(n_steps + 1, d)``.
    """
    control_dt = validation.positive("control_dt", control_dt)
    t = demo.t[0] + np.arange(validation.non_negative_int("n_steps", n_steps) + 1) * control_dt
    return np.stack([np.interp(t, demo.t, demo.pos[:, i]) for i in range(demo.dim)], axis=1)


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward (see the environments' *Rewards* sections).

    Attributes
    ----------
    area_scale : the per-step area is divided by this (units², > 0).
    success_bonus : added on the step that reaches the goal tolerance (>= 0).
    distance_penalty : on truncation, ``distance_penalty * distance_to_goal`` is subtracted (>= 0).
    goal_tolerance : success radius around the goal (task units, > 0).
    """

    area_scale: float
    success_bonus: float
    distance_penalty: float
    goal_tolerance: float

    def __post_init__(self) -> None:
        for name, check in (
            ("area_scale", validation.positive),
            ("success_bonus", validation.non_negative),
            ("distance_penalty", validation.non_negative),
            ("goal_tolerance", validation.positive),
        ):
            object.__setattr__(self, name, check(name, getattr(self, name)))


class ReferenceScore:
    """Records one episode's executed path and scores it against an aligned reference.

    Call :meth:`begin` at reset and :meth:`record` after every control step, at most ``max_steps`` times.
    """

    def __init__(self, goal: np.ndarray, reward: RewardConfig) -> None:
        self.goal = np.asarray(goal, dtype=float)
        self.config = reward
        self.reference = np.zeros((1, self.goal.size))
        self.path = np.zeros((1, self.goal.size))
        self.demo_pos = np.zeros((2, self.goal.size))
        self.k = 0

    def begin(self, start: np.ndarray, reference: Demonstration, control_dt: float, max_steps: int) -> None:
        """Start an episode at ``start``; ``reference`` is what the path is compared with."""
        self.reference = aligned_reference(reference, control_dt, max_steps)
        self.demo_pos = reference.pos
        self.path = np.empty_like(self.reference)
        self.path[0] = start
        self.k = 0

    def record(self, position: np.ndarray) -> tuple[float, float, bool]:
        """Append the position reached by one more step: ``(area, distance_to_goal, reached)``.

        ``area`` is the tetragon area between the step's segment ``[p_k, p_k+1]`` and the reference
        segment ``[r_k, r_k+1]``.
        """
        k = self.k + 1
        if k >= len(self.path):
            raise RuntimeError(f"the episode has {len(self.path) - 1} steps; call begin() for a new one")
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
