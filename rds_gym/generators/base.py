"""Motion generators: what produces motion and carries an internal state (a clock, a phase, ...).

A :class:`~rds_gym.ds.DynamicalSystem` is autonomous: ``xdot = f(x)``. RDS is not (its clock ``s``
switches ``u`` off after ``t_f``), nor is a DMP (its phase). Both implement :class:`MotionGenerator`:

* ``initial_state(x0)`` -- the internal state of ``N`` independent instances started at ``x0`` ``(N, d)``;
  one row per instance, ``(N, k)`` floats (``k = 0`` for a generator without state);
* ``velocity(x, state)`` -- ``(N, d)`` velocities of the ``N`` instances at positions ``x``;
* ``advance(state, dt, x)`` -- the state ``dt`` seconds later (``x``: the positions at the start of
  the step, for generators whose state is coupled to the position); never mutates its input;
* ``phase(state)`` -- ``(N,)`` a scalar summary for plots and reports (RDS: the clock ``s``);
* ``off_time`` -- the time after which the generator's target is its plain base system (RDS: ``t_f``,
  when the clock's target ``s_hat`` switches to 0; ``s`` itself then decays at rate ``alpha``, see
  :meth:`rds_gym.generators.clock.Clock.decayed_by`; a DMP: its duration ``tau``; a DS: 0).

The state is explicit, so one generator object drives any number of vectorised environments (an agent
keeps one row per environment and resets rows on ``episode_start``) and the integrator
(:func:`rds_gym.generators.integrate.rollout`) needs nothing method-specific. Generators are pure functions of
``(x, state)``: the same call gives the same answer.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from rds_gym import persistence, validation
from rds_gym.ds.base import DS_ATTRIBUTES, DynamicalSystem, declares

__all__ = [
    "MotionGenerator",
    "GENERATOR_ATTRIBUTES",
    "DSGenerator",
    "as_generator",
    "is_dynamical_system",
    "is_motion_generator",
]


@runtime_checkable
class MotionGenerator(Protocol):
    """A batch of independent motion instances with explicit per-instance state (see module docs)."""

    @property
    def goal(self) -> np.ndarray: ...

    @property
    def dim(self) -> int: ...

    @property
    def off_time(self) -> float: ...

    def initial_state(self, x0: np.ndarray) -> np.ndarray: ...

    def velocity(self, x: np.ndarray, state: np.ndarray) -> np.ndarray: ...

    def advance(self, state: np.ndarray, dt: float, x: np.ndarray | None = None) -> np.ndarray: ...

    def phase(self, state: np.ndarray) -> np.ndarray: ...


GENERATOR_ATTRIBUTES = ("goal", "dim", "off_time", "initial_state", "velocity", "advance", "phase")
"""What makes an object a :class:`MotionGenerator` (looked up statically by ``declares``)."""


def is_motion_generator(obj: Any) -> bool:
    """True if ``obj``'s class declares the :class:`MotionGenerator` protocol (fitted or not)."""
    return declares(obj, GENERATOR_ATTRIBUTES)


def is_dynamical_system(obj: Any) -> bool:
    """True for an autonomous DS (declares ``goal``, ``dim``, ``__call__``) that is not a motion generator,
    fitted or not (decided by what the class declares, the same on every Python version)."""
    return declares(obj, DS_ATTRIBUTES) and not is_motion_generator(obj)


@persistence.register("DSGenerator")
class DSGenerator:
    """A :class:`~rds_gym.ds.DynamicalSystem` seen as a stateless motion generator (``k = 0``)."""

    def __init__(self, ds: DynamicalSystem) -> None:
        if not is_dynamical_system(ds):
            raise TypeError(
                f"DSGenerator wraps a DynamicalSystem (callable with goal and dim), got {type(ds).__name__}"
            )
        self.ds = ds

    @property
    def goal(self) -> np.ndarray:
        return np.asarray(self.ds.goal, dtype=float)

    @property
    def dim(self) -> int:
        return int(self.ds.dim)

    @property
    def off_time(self) -> float:
        return 0.0

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        pts, _ = validation.points(x0, self.dim, "x0")
        return np.zeros((pts.shape[0], 0))

    def velocity(self, x: np.ndarray, state: np.ndarray | None = None) -> np.ndarray:
        pts, single = validation.points(x, self.dim)
        v = np.asarray(self.ds(pts), dtype=float)
        return v[0] if single else v

    def advance(self, state: np.ndarray, dt: float, x: np.ndarray | None = None) -> np.ndarray:
        return np.asarray(state, dtype=float)

    def phase(self, state: np.ndarray) -> np.ndarray:
        return np.ones(np.shape(state)[0])

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        cfg, arrays = persistence.pack(self.ds, "ds")
        return {"ds": cfg}, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> DSGenerator:
        return cls(persistence.unpack(config["ds"], arrays, "ds"))

    def __repr__(self) -> str:
        return f"DSGenerator({self.ds!r})"


def as_generator(obj: Any) -> MotionGenerator:
    """``obj`` itself if it is a :class:`MotionGenerator`, a :class:`DSGenerator` if it is a DS."""
    if is_motion_generator(obj):
        return obj
    if is_dynamical_system(obj):
        return DSGenerator(obj)
    raise TypeError(
        f"{type(obj).__name__} is neither a MotionGenerator (initial_state / velocity / advance) nor a "
        "DynamicalSystem (callable with goal and dim)"
    )
