"""Scoring against a reference, shared by every task: the executed path versus the reference in time.

The executed path is compared, step by step, with a reference re-sampled in time at the control
period (after its end: its last point), using :func:`rds_gym.metrics.segment_areas` (the code base's
one swept-error-area implementation), so an episode's summed area reward is exactly
``-swept_error_area(path, aligned_reference, resample=None) / area_scale``.

An episode can only succeed once the reference has ended (:attr:`ReferenceScore.n_reference_steps`),
so the aligned reference an episode is scored against always contains the *whole* reference: a motion
that reaches the goal early waits there and pays, step by step, for the part of the reference it
skipped. After the reference has ended, a step that ends outside the goal tolerance costs
``distance_penalty * distance_to_goal * control_dt`` (a rate, so the reward is the same function of
the state at every step and bootstrapping through a truncation is consistent).
"""

from __future__ import annotations

import math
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


def reference_steps(demo: Demonstration, control_dt: float) -> int:
    """Control steps until ``demo`` has ended: the smallest ``k`` with ``k * control_dt >= duration``.

    (1 ns of slack, so a duration that is a whole number of steps is that number.)
    """
    return max(0, math.ceil((float(demo.t[-1]) - float(demo.t[0])) / control_dt - 1e-9))


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the reward (see the environments' *Rewards* sections).

    Attributes
    ----------
    area_scale : the per-step area is divided by this (units², > 0).
    success_bonus : added on the successful (terminating) step (>= 0): the first step, at or after the
        end of the reference, that ends within ``goal_tolerance`` of the goal.
    distance_penalty : per task unit of distance to the goal and per second (>= 0): after the reference
        has ended, every step ending outside the tolerance subtracts
        ``distance_penalty * distance_to_goal * control_dt``.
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
        self._ref: list[list[float]] = [[0.0] * self.goal.size]
        self._last: list[float] = [0.0] * self.goal.size
        self._goal: list[float] = self.goal.tolist()
        self.control_dt = 1.0
        self.n_reference_steps = 0
        """Steps until the reference has ended: the first ``k`` with ``k * control_dt >= duration``."""

    def begin(self, start: np.ndarray, reference: Demonstration, control_dt: float, max_steps: int) -> None:
        """Start an episode at ``start``; ``reference`` is what the path is compared with."""
        self.reference = aligned_reference(reference, control_dt, max_steps)
        self.demo_pos = reference.pos
        self.path = np.empty_like(self.reference)
        self.path[0] = start
        self.k = 0
        self.control_dt = control_dt
        self.n_reference_steps = reference_steps(reference, control_dt)
        # plain floats for the per-step arithmetic (d <= 7 numbers: cheaper than numpy calls)
        self._ref = self.reference.tolist()
        self._last = self.path[0].tolist()
        self._goal = self.goal.tolist()

    def record(self, position: np.ndarray) -> tuple[float, float, bool]:
        """Append the position reached by one more step: ``(area, distance_to_goal, within)``.

        ``area`` is the tetragon area between the step's segment ``[p_k, p_k+1]`` and the reference
        segment ``[r_k, r_k+1]``; ``within``: the position is within the goal tolerance.
        """
        k = self.k + 1
        if k >= len(self.path):
            raise RuntimeError(f"the episode has {len(self.path) - 1} steps; call begin() for a new one")
        self.path[k] = position
        self.k = k
        p = position.tolist()
        ref = self._ref
        area = metrics.tetragon_area(self._last, p, ref[k], ref[k - 1])
        self._last = p
        dist = math.sqrt(sum([(pi - gi) * (pi - gi) for pi, gi in zip(p, self._goal, strict=True)]))
        return area, dist, dist <= self.config.goal_tolerance

    @property
    def reference_ended(self) -> bool:
        """Whether the reference has ended by the current step (``k >= n_reference_steps``)."""
        return self.k >= self.n_reference_steps

    def step_reward(self, area: float, dist: float, success: bool) -> float:
        """``-area / area_scale + success_bonus [success]
        - distance_penalty * dist * control_dt [reference ended, not within the tolerance]``."""
        c = self.config
        r = -area / c.area_scale
        if success:
            r += c.success_bonus
        elif self.k >= self.n_reference_steps and dist > c.goal_tolerance:
            r -= c.distance_penalty * dist * self.control_dt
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
