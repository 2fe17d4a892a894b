"""The one integrator: :func:`rollout` of any motion generator (or DS) from a batch of starts.

RK4 in ``x``; the generator's own state is advanced by half steps between the RK4 stages, so a clock
or phase that does not depend on ``x`` (RDS, DMP) is evaluated exactly where RK4 needs it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.generators.base import as_generator

__all__ = ["Rollout", "rollout", "RolloutMixin", "DivergenceError", "MAX_STEPS", "DIVERGENCE_FACTOR"]

MAX_STEPS = 10_000_000
"""Default cap on ``duration / dt``: above it :func:`rollout` refuses (pass ``max_steps`` to lift it)."""

DIVERGENCE_FACTOR = 1e3
"""A trajectory has diverged once ``|x - goal|`` exceeds this many times its scale (see :func:`rollout`)."""


class DivergenceError(FloatingPointError):
    """The integration left every reasonable bound (or produced NaN/inf); a smaller ``dt`` usually helps."""


@dataclass(frozen=True)
class Rollout:
    """An integrated trajectory batch: ``t`` ``(T,)``, ``x``/``xdot`` ``(N, T, d)``, phase ``s`` ``(T,)``.

    Attributes
    ----------
    s : the generator's phase over time (RDS: the clock ``s``); all instances start together.
    converged : ``(N,)`` whether each trajectory ended within ``tol`` of the goal.
    arrival_index : ``(N,)`` first sample within ``arrival_tol`` of the goal, ``-1`` if never.
    """

    t: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    s: np.ndarray
    converged: np.ndarray
    arrival_index: np.ndarray

    def until_arrival(self, i: int) -> np.ndarray:
        """Trajectory ``i`` up to and including its first arrival (the whole of it if it never arrived)."""
        k = int(self.arrival_index[i])
        return self.x[i] if k < 0 else self.x[i, : k + 1]


def rollout(
    generator: Any,
    x0: np.ndarray,
    dt: float = 0.01,
    duration: float | None = None,
    *,
    tol: float = 1e-3,
    arrival_tol: float | None = None,
    stop_at_arrival: bool = False,
    max_steps: int = MAX_STEPS,
    divergence_factor: float = DIVERGENCE_FACTOR,
) -> Rollout:
    """Integrate ``generator`` (a :class:`~rds_gym.generators.MotionGenerator` or a DS) from ``x0``.

    Parameters
    ----------
    x0 : ``(N, d)`` or ``(d,)`` start points; each row is an independent instance.
    dt : integration step (s).
    duration : time limit (s); default the generator's ``off_time + 10 s``.
    tol : the run ends early once every trajectory is within ``tol`` of the goal and either the
        generator is past its ``off_time`` or every velocity is below ``tol`` (so a trajectory passing
        the goal while RDS's input is still on is not cut short).
    arrival_tol : radius for ``arrival_index`` (default ``tol``).
    stop_at_arrival : end as soon as every trajectory has arrived within ``arrival_tol`` (as the
        authors' MATLAB loop does); independent of ``off_time``.
    max_steps : refuse (``ValueError``) when ``ceil(duration / dt)`` exceeds it (default 10⁷:
        about 1.6 GB per 10 two-dimensional trajectories).
    divergence_factor : raise :class:`DivergenceError` once some ``|x - goal|`` exceeds
        ``divergence_factor × max(|x0 - goal|, |goal|, 1)``, or on NaN/inf.
    """
    gen = as_generator(generator)
    pts, _ = validation.points(x0, gen.dim, "x0")
    dt = validation.positive("dt", dt)
    tol = validation.positive("tol", tol)
    arrival_tol = tol if arrival_tol is None else validation.positive("arrival_tol", arrival_tol)
    max_steps = validation.positive_int("max_steps", max_steps)
    divergence_factor = validation.positive("divergence_factor", divergence_factor)
    off_time = float(gen.off_time)
    duration = off_time + 10.0 if duration is None else validation.positive("duration", duration)
    n_steps = int(np.ceil(duration / dt))
    if n_steps > max_steps:
        raise ValueError(
            f"duration {duration} s at dt {dt} s needs {n_steps} steps, above max_steps={max_steps}; "
            "use a larger dt or pass max_steps"
        )
    goal = np.asarray(gen.goal, dtype=float)
    scale = np.maximum(np.linalg.norm(pts - goal, axis=1), max(float(np.linalg.norm(goal)), 1.0))
    bound = divergence_factor * scale
    state = gen.initial_state(pts)
    x = pts.copy()
    vel = gen.velocity(x, state)
    ts, xs, vs, ss = [0.0], [x], [vel], [gen.phase(state)[0]]
    arrival = np.where(np.linalg.norm(x - goal, axis=1) < arrival_tol, 0, -1)
    h = 0.5 * dt
    for k in range(n_steps):
        t1 = (k + 1) * dt  # from the index: no drift over long rollouts
        mid = gen.advance(state, h, x)
        k1 = vel
        k2 = gen.velocity(x + h * k1, mid)
        k3 = gen.velocity(x + h * k2, mid)
        state = gen.advance(mid, h, x + h * k2)
        k4 = gen.velocity(x + dt * k3, state)
        x = x + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        dist = np.linalg.norm(x - goal, axis=1)
        if not np.all(np.isfinite(x)):
            raise DivergenceError(f"rollout produced NaN/inf at t={t1:.4g} s; reduce dt (now {dt})")
        if np.any(dist > bound):
            i = int(np.argmax(dist / bound))
            raise DivergenceError(
                f"rollout diverged at t={t1:.4g} s: trajectory {i} is {dist[i]:.3g} from the goal, more than "
                f"{divergence_factor:g}x its scale {scale[i]:.3g}; reduce dt (now {dt})"
            )
        vel = gen.velocity(x, state)
        ts.append(t1)
        xs.append(x)
        vs.append(vel)
        ss.append(gen.phase(state)[0])
        newly = (arrival < 0) & (dist < arrival_tol)
        arrival[newly] = k + 1
        if stop_at_arrival and np.all(arrival >= 0):
            break
        if np.all(dist < tol) and (t1 > off_time or np.all(np.linalg.norm(vel, axis=1) < tol)):
            break
    x_arr = np.stack(xs, axis=1)
    converged = np.linalg.norm(x_arr[:, -1] - goal, axis=1) < tol
    return Rollout(
        t=np.asarray(ts),
        x=x_arr,
        xdot=np.stack(vs, axis=1),
        s=np.asarray(ss, dtype=float),
        converged=converged,
        arrival_index=arrival,
    )


class RolloutMixin:
    """Gives a motion generator ``self.rollout(x0, dt, duration, tol, **kw)``: :func:`rollout` on itself."""

    def rollout(
        self,
        x0: np.ndarray,
        dt: float = 0.01,
        duration: float | None = None,
        tol: float = 1e-3,
        **kwargs: Any,
    ) -> Rollout:
        """Integrate a batch of instances from ``x0`` with :func:`rollout`; ``duration`` defaults to the
        generator's ``off_time + 10 s``; see :func:`rollout` for ``tol`` and the other options."""
        return rollout(self, x0, dt=dt, duration=duration, tol=tol, **kwargs)
