"""Velocity controllers: actions in a task space become position set-points that the arm tracks.

An action ``a`` in ``[-1, 1]^d`` commands the velocity ``a * max_speed`` (task units/s). The controller
integrates it into a position set-point, clamps the set-point into the task's position bounds, and
keeps it within an anti-windup lead of the arm's actual position (four full-speed steps), so an arm that
is blocked or out of reach does not let the set-point run away. Perturbations act here too (a push adds
a velocity, a hold freezes the arm). This is written once in :class:`VelocityController`; the two
subclasses only say how a set-point reaches the arm and how the arm's state reads in task units:

- :class:`CartesianVelocityController`: task points of a :class:`~rds_gym.envs.frame.TaskFrame`, sent
  through one inverse-kinematics call per step with the end-effector orientation fixed;
- :class:`JointVelocityController`: joint angles, sent to the joint position motors directly.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.envs.frame import TaskFrame
from rds_gym.envs.robot import Arm
from rds_gym.envs.sim import Sim

Velocity = Sequence[float] | np.ndarray
"""A velocity in task units/s: a pair of floats (Cartesian) or an array (joints)."""

LEAD_STEPS = 4.0
"""Anti-windup: the set-point stays within this many full-speed control steps of the arm."""


@dataclass(frozen=True)
class Perturbation:
    """A disturbance during ``[start, start + duration)`` seconds of an episode.

    ``kind="push"`` adds ``velocity`` (task units/s) to the commanded velocity, displacing the
    set-point; ``kind="hold"`` holds the arm where it is when the interval starts, ignoring the actions.
    """

    kind: str
    start: float
    duration: float
    velocity: np.ndarray | None = None

    def active(self, t: float) -> bool:
        """Whether the perturbation acts at episode time ``t`` (s); 1 ns of slack for summed steps."""
        eps = 1e-9
        return self.start - eps <= t < self.start + self.duration - eps


_PERTURBATION_KEYS = {
    "push": ("kind", "start", "duration", "velocity"),
    "hold": ("kind", "start", "duration"),
}


def parse_perturbation(spec: Perturbation | Mapping[str, Any] | None, dim: int) -> Perturbation | None:
    """Validate a perturbation dictionary (see :class:`Perturbation`); ``None`` means no perturbation.

    ``{"kind": "push", "start": s, "duration": s, "velocity": (d numbers)}`` or
    ``{"kind": "hold", "start": s, "duration": s}``; missing or unknown keys, a negative start, a
    non-positive duration or a wrong-sized or non-finite velocity raise ``ValueError`` (``TypeError``
    for a value of the wrong kind).
    """
    if spec is None:
        return None
    if isinstance(spec, Perturbation):
        spec = {"kind": spec.kind, "start": spec.start, "duration": spec.duration} | (
            {} if spec.velocity is None else {"velocity": spec.velocity}
        )
    if not isinstance(spec, Mapping):
        raise TypeError(f"perturbation must be a dict or None, got {type(spec).__name__}")
    kind = spec.get("kind")
    if kind not in _PERTURBATION_KEYS:
        raise ValueError(f"perturbation kind must be 'push' or 'hold', got {kind!r}")
    validation.options_mapping(f"{kind} perturbation keys", spec, _PERTURBATION_KEYS[kind])
    missing = [k for k in _PERTURBATION_KEYS[kind] if k not in spec]
    if missing:
        raise ValueError(f"{kind} perturbation needs {missing}")
    start = validation.non_negative("perturbation start (s)", spec["start"])
    duration = validation.positive("perturbation duration (s)", spec["duration"])
    velocity = None
    if kind == "push":
        velocity = validation.vector("push velocity", np.ravel(spec["velocity"]), dim)
    return Perturbation(kind, start, duration, velocity)


class VelocityController:
    """Integrates velocity actions into a clamped, anti-windup position set-point; applies perturbations.

    Parameters
    ----------
    arm : the arm to drive.
    bounds : ``(d, 2)`` box (task units) the set-point is clamped to.
    max_speed : task units/s per action unit.
    control_dt : seconds per control step.
    perturbation : ``None``, a :class:`Perturbation` or a dictionary for :func:`parse_perturbation`.
    """

    max_render_points: int | None = None
    """At most about this many reference points are mapped to the world for a picture (None: all)."""

    def __init__(
        self,
        arm: Arm,
        bounds: np.ndarray,
        max_speed: float,
        control_dt: float,
        perturbation: Perturbation | Mapping[str, Any] | None = None,
    ) -> None:
        self.arm = arm
        self.bounds = np.asarray(bounds, dtype=float)
        self.dim = len(self.bounds)
        self.max_speed = validation.positive("max_speed", max_speed)
        self.control_dt = validation.positive("control_dt", control_dt)
        self.perturbation = parse_perturbation(perturbation, self.dim)
        push = (
            0.0
            if self.perturbation is None or self.perturbation.velocity is None
            else self.perturbation.velocity
        )
        lead = LEAD_STEPS * (self.max_speed + np.abs(push)) * self.control_dt
        # Plain float lists: for d <= 7 the per-step arithmetic is several times cheaper than numpy calls.
        self._lead = np.broadcast_to(lead, (self.dim,)).tolist()
        self._low, self._high = self.bounds[:, 0].tolist(), self.bounds[:, 1].tolist()
        self._setpoint: list[float] = [0.0] * self.dim
        self._x = np.zeros(self.dim)
        self._holding = False

    # -- what a subclass defines (state() keeps the position it read in self._x) -------------------
    def _place(self, start: np.ndarray) -> None:
        """Put the arm exactly, at rest, at the task position ``start``."""
        raise NotImplementedError

    def _send(self, setpoint: list[float]) -> None:
        """Command the arm towards the task-space set-point."""
        raise NotImplementedError

    def state(self) -> tuple[np.ndarray, Velocity]:
        """Read the arm: position ``(d,)`` array and velocity (task units, task units/s)."""
        raise NotImplementedError

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """World positions ``(N, 3)`` (m) of the end effector at task positions ``(N, d)`` (pictures)."""
        raise NotImplementedError

    # -- the control loop --------------------------------------------------------------------------
    def reset(self, start: np.ndarray) -> tuple[np.ndarray, Velocity]:
        """Place the arm at ``start`` at rest; the set-point starts where the arm is. Returns the state."""
        self._place(start)
        self._holding = False
        x, xdot = self.state()
        self._setpoint = x.tolist()
        return x, xdot

    def act(self, action: Sequence[float], t: float) -> None:
        """Command one control step: ``action`` (floats in ``[-1, 1]``) at episode time ``t`` (s)."""
        p = self.perturbation
        if p is not None and p.kind == "hold" and p.active(t):
            if not self._holding:  # freeze the joints where they are, once
                self._holding = True
                self.arm.command(self.arm.joint_state()[0])
            return
        x = self._x.tolist()
        if self._holding:  # released: start again from where the arm was held
            self._holding = False
            self._setpoint = x
        ms, dt = self.max_speed, self.control_dt
        v = [a * ms for a in action]
        if p is not None and p.velocity is not None and p.active(t):
            v = [vi + pi for vi, pi in zip(v, p.velocity.tolist(), strict=True)]
        # Integrate, clamp into the bounds, then keep within the anti-windup lead of the arm: the
        # clamps are min(max(y, lo), hi) written as comparisons (the same values, NaN included, without
        # the cost of four builtin calls per axis).
        setpoint = []
        bounds = zip(self._setpoint, v, self._low, self._high, x, self._lead, strict=True)
        for s, vi, lo, hi, xi, li in bounds:
            y = s + vi * dt
            y = lo if lo > y else y
            y = hi if hi < y else y
            b = xi - li
            y = b if b > y else y
            b = xi + li
            setpoint.append(b if b < y else y)
        self._setpoint = setpoint
        self._send(setpoint)

    def close(self) -> None:
        """Release what the controller holds beyond the arm (nothing here)."""


class CartesianVelocityController(VelocityController):
    """End-effector velocity in the plane of a :class:`TaskFrame` (dataset units), through IK.

    The orientation stays the arm's fixed one; a set-point out of reach gives the closest pose the IK
    finds, and the anti-windup lead keeps the set-point from running further away.
    """

    def __init__(self, arm: Arm, frame: TaskFrame, bounds: np.ndarray, *args: Any, **kwargs: Any) -> None:
        self.frame = frame
        super().__init__(arm, bounds, *args, **kwargs)

    def _place(self, start: np.ndarray) -> None:
        self.arm.reset(self.arm.solve_ik(self.frame.to_world(start)))

    def _send(self, setpoint: list[float]) -> None:
        self.arm.command(self.arm.ik_targets(self.frame.point_to_world(*setpoint)))

    def state(self) -> tuple[np.ndarray, Velocity]:
        self._x, v = self.frame.state_to_task(*self.arm.ee_state())
        return self._x, v

    def to_world(self, points: np.ndarray) -> np.ndarray:
        return self.frame.to_world(points)


class JointVelocityController(VelocityController):
    """Joint velocities (rad/s) integrated into joint position set-points (rad)."""

    max_render_points = 150  # forward kinematics of each point costs a simulation call

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._fk_sim: Sim | None = None
        self._fk_arm: Arm | None = None

    def _place(self, start: np.ndarray) -> None:
        self.arm.reset(start)

    def _send(self, setpoint: list[float]) -> None:
        self.arm.command(setpoint)

    def state(self) -> tuple[np.ndarray, Velocity]:
        self._x, qd = self.arm.joint_state()
        return self._x, qd

    def to_world(self, points: np.ndarray) -> np.ndarray:
        """End-effector positions of configurations, from a kinematics-only client (scene untouched)."""
        if self._fk_arm is None:
            self._fk_sim = Sim(gravity=(0.0, 0.0, 0.0))
            self._fk_arm = Arm(self._fk_sim, self.arm.model)
        return self._fk_arm.forward_kinematics(points)

    def close(self) -> None:
        """Disconnect the kinematics-only client, if one was started."""
        if self._fk_sim is not None:
            self._fk_sim.close()
