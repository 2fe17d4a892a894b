"""The one integrator: :func:`rollout` of any motion generator (or DS) from a batch of starts.

RK4 in ``x``; the generator's own state is advanced by half steps between the RK4 stages, so a clock
or phase that does not depend on ``x`` (RDS, DMP) is evaluated exactly where RK4 needs it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.generators.base import as_generator
from rds_gym.validation import ResourceLimitError

__all__ = [
    "Rollout",
    "rollout",
    "rollout_refined",
    "RolloutMixin",
    "DivergenceError",
    "StepSizeError",
    "MAX_STEPS",
    "MAX_BYTES",
    "DIVERGENCE_FACTOR",
    "RK4_STABILITY_LIMIT",
]

MAX_STEPS = 10_000_000
"""Default cap on ``duration / dt``: above it :func:`rollout` refuses (pass ``max_steps`` to lift it)."""

MAX_BYTES = 4 * 1024**3
"""Default cap (4 GiB) on the memory a rollout's result may need at its full length (see :func:`rollout`)."""

DIVERGENCE_FACTOR = 1e3
"""A trajectory has diverged once ``|x - goal|`` exceeds this many times its scale (see :func:`rollout`)."""

RK4_STABILITY_LIMIT = 2.6
"""RK4 applied to ``x' = lambda x`` is stable while ``|R(lambda dt)| <= 1``, ``R(z) = 1 + z + z^2/2 + z^3/6
+ z^4/24``; the boundary of that region lies at ``|z| = 2.785`` on the negative real axis, 2.83 on the
imaginary axis and no closer than 2.6157 (at ``arg z`` about 122 degrees) in the left half-plane. Below
``|lambda| dt = 2.6`` every stable mode is integrated stably."""

_UNSTABLE_STEPS = 3  # consecutive steps beyond the limit and moving away from the goal before refusing
_BYTES_PER_STEP = 560  # measured (tracemalloc) overhead of one stored step: list entries, array headers


class DivergenceError(FloatingPointError):
    """The integration left every reasonable bound (or produced NaN/inf); a smaller ``dt`` usually helps."""


class StepSizeError(DivergenceError):
    """``dt`` is beyond RK4's stability limit for the generator's local dynamics: the numerical
    trajectory grows while the true one need not, so the result would be meaningless.

    Attributes: ``dt``, ``rate`` (the estimated local rate ``|dv/dx|``, 1/s) and ``max_stable_dt``
    (``RK4_STABILITY_LIMIT / rate``).
    """

    def __init__(self, message: str, dt: float, rate: float) -> None:
        super().__init__(message)
        self.dt = dt
        self.rate = rate
        self.max_stable_dt = RK4_STABILITY_LIMIT / rate

    def __reduce__(self) -> tuple[type[StepSizeError], tuple[str, float, float]]:
        # Rebuilt from all three arguments, so the error crosses a process pool intact.
        return (type(self), (str(self), self.dt, self.rate))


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
    max_bytes: int = MAX_BYTES,
    divergence_factor: float = DIVERGENCE_FACTOR,
) -> Rollout:
    """Integrate ``generator`` (a :class:`~rds_gym.generators.base.MotionGenerator` or a DS) from ``x0``.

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
    max_steps : refuse (:class:`~rds_gym.validation.ResourceLimitError`, a ``ValueError``) when
        ``duration / dt`` exceeds it (default :data:`MAX_STEPS`, 10⁷), or is not finite.
    max_bytes : refuse (``ResourceLimitError``) when the result at its full length would need more
        memory than this (default :data:`MAX_BYTES`, 4 GiB; about ``16 N d + 560`` bytes per step
        while integrating, twice the arrays once they are stacked).
    divergence_factor : raise :class:`DivergenceError` once some ``|x - goal|`` exceeds
        ``divergence_factor × max(|x0 - goal|, |goal|, 1)``, or on NaN/inf.

    Raises
    ------
    StepSizeError
        (a :class:`DivergenceError`) when ``dt`` is beyond RK4's stability limit: for 3 consecutive
        steps the local rate ``|dv/dx|``, estimated from two RK4 stages at the same generator state,
        times ``dt`` exceeds :data:`RK4_STABILITY_LIMIT` while the trajectory moves away from the
        goal. Such a run grows geometrically (``LinearDS(3)`` at ``dt = 1``: ×1.375 per step) and
        can stay inside ``divergence_factor`` for its whole length, so it is refused as soon as seen.
        For a linear DS with a normal ``A`` this is exact: it is raised iff some ``|R(-dt eig A)| > 1``.
    """
    gen = as_generator(generator)
    pts, _ = validation.points(x0, gen.dim, "x0")
    dt = validation.positive("dt", dt)
    tol = validation.positive("tol", tol)
    arrival_tol = tol if arrival_tol is None else validation.positive("arrival_tol", arrival_tol)
    max_steps = validation.positive_int("max_steps", max_steps)
    max_bytes = validation.positive_int("max_bytes", max_bytes)
    divergence_factor = validation.positive("divergence_factor", divergence_factor)
    off_time = float(gen.off_time)
    if duration is None:
        if not math.isfinite(off_time + 10.0):
            raise ValueError(
                f"the generator's off_time is {off_time!r}, so the default duration (off_time + 10 s) is "
                "not finite; pass duration"
            )
        duration = off_time + 10.0
    else:
        duration = validation.positive("duration", duration)
    ratio = duration / dt
    if not ratio <= max_steps:  # also catches inf (duration 1e308 s, dt 1e-320 s)
        raise ResourceLimitError(
            f"duration {duration:g} s at dt {dt:g} s needs {ratio:.4g} steps, above max_steps={max_steps}; "
            "use a larger dt or a shorter duration, or pass a larger max_steps",
            limit_name="max_steps",
            value=ratio,
            limit=max_steps,
        )
    n_steps = max(1, math.ceil(ratio))
    n, d = pts.shape
    need = (n_steps + 1) * (16 * n * d + _BYTES_PER_STEP) + 16 * n * d * (n_steps + 1)
    if need > max_bytes:
        raise ResourceLimitError(
            f"a rollout of {n} trajectories in {d} dimensions over {n_steps} steps would need about "
            f"{need / 2**30:.3g} GiB, above max_bytes={max_bytes} ({max_bytes / 2**30:.3g} GiB); use fewer "
            "starts per call, a larger dt or a shorter duration, or pass a larger max_bytes",
            limit_name="max_bytes",
            value=need,
            limit=max_bytes,
        )
    goal = np.asarray(gen.goal, dtype=float)
    scale = np.maximum(np.linalg.norm(pts - goal, axis=1), max(float(np.linalg.norm(goal)), 1.0))
    bound = divergence_factor * scale
    floor = 1e-9 * scale  # stage separations below this are rounding, not dynamics
    unstable = np.zeros(n, dtype=int)  # consecutive steps beyond RK4's limit, moving away
    state = gen.initial_state(pts)
    x = pts.copy()
    vel = gen.velocity(x, state)
    ts, xs, vs, ss = [0.0], [x], [vel], [gen.phase(state)[0]]
    dist = np.linalg.norm(x - goal, axis=1)
    arrival = np.where(dist < arrival_tol, 0, -1)
    h = 0.5 * dt
    for k in range(n_steps):
        t1 = (k + 1) * dt  # from the index: no drift over long rollouts
        mid = gen.advance(state, h, x)
        k1 = vel
        p2 = x + h * k1
        k2 = gen.velocity(p2, mid)
        p3 = x + h * k2
        k3 = gen.velocity(p3, mid)
        state = gen.advance(mid, h, p3)
        k4 = gen.velocity(x + dt * k3, state)
        x = x + (dt / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        previous, dist = dist, np.linalg.norm(x - goal, axis=1)
        if not np.all(np.isfinite(x)):
            raise DivergenceError(f"rollout produced NaN/inf at t={t1:.4g} s; reduce dt (now {dt})")
        # Local rate |dv/dx| from stages 2 and 3: same generator state, points h (k2 - k1) apart.
        sep = np.linalg.norm(p3 - p2, axis=1)
        rate = np.linalg.norm(k3 - k2, axis=1) / np.maximum(sep, floor)
        beyond = (sep > floor) & (dt * rate > RK4_STABILITY_LIMIT) & (dist > previous)
        unstable = np.where(beyond, unstable + 1, 0)
        if np.any(unstable >= _UNSTABLE_STEPS):
            i = int(np.argmax(unstable))
            r = float(rate[i])
            raise StepSizeError(
                f"rollout diverged numerically at t={t1:.4g} s: dt={dt:g} s is beyond RK4's stability limit "
                f"for trajectory {i}, whose local rate |dv/dx| is about {r:.4g} 1/s (RK4 is stable for any "
                f"such dynamics below dt = {RK4_STABILITY_LIMIT}/{r:.4g} = {RK4_STABILITY_LIMIT / r:.3g} s, "
                f"accurate well below it); it moved away from the goal {_UNSTABLE_STEPS} steps in a row; "
                "reduce dt",
                dt,
                r,
            )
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


def rollout_refined(generator: Any, x0: np.ndarray, dt: float = 0.01, *, max_refinements: int = 4,
                    **kwargs: Any) -> Rollout:  # fmt: skip
    """:func:`rollout`, with ``dt`` divided where the model is too stiff for it.

    On :class:`StepSizeError` the step is divided by the smallest integer that brings it within half
    RK4's stability limit for the rate seen, and the same ODE is integrated again (``Rollout.t`` shows
    the step used), at most ``max_refinements`` times; then the last error propagates.
    """
    for attempt in range(max_refinements + 1):
        try:
            return rollout(generator, x0, dt, **kwargs)
        except StepSizeError as exc:
            if attempt == max_refinements:
                raise
            dt = dt / math.ceil(2.0 * dt / exc.max_stable_dt)
    raise AssertionError("unreachable")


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
