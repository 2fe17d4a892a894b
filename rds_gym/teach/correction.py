"""A taught path becomes a demonstration, or a clear refusal.

Both teachers go through :func:`correction_from_path`: the simulated teacher's take-over segments
(:mod:`rds_gym.teach.teacher`) and a person's stroke on the web page. A path is a ``(T, d)`` array of
positions in the task's units (LasaDraw: mm, JointReshape: rad), sampled every ``dt`` seconds; its
velocities are finite differences (``numpy.gradient``: central inside, one-sided at the ends) and its
time stamps run from ``t0`` (default 0) in steps of ``dt``.

It is refused (:class:`CorrectionError`, a ``ValueError``, with a message naming the problem) when it
is not a finite ``(T, dim)`` array of numbers, has fewer than 2 points (no velocity can be taken),
leaves the task's workspace (the spec's ``position_bounds``: LasaDraw's drawing square, JointReshape's
joint limits), has more than :data:`MAX_CORRECTION_POINTS` points, or ``dt`` / ``t0`` are not finite
(``dt`` positive, ``t0`` non-negative). Nothing is learned from a refused path.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

from rds_gym.data import Demonstration

__all__ = ["MAX_CORRECTION_POINTS", "CorrectionError", "correction_from_path"]

MAX_CORRECTION_POINTS = 2000
"""The most points one correction may have. The longest episode is 700 control steps (LasaDraw's 17.5 s
at 40 Hz), so a teacher's segment never comes near it, nor does a 30 s stroke sampled at 60 Hz (1800);
more is a flood, refused before anything is learned (an RDS update costs a GP solve growing with the
points kept)."""


class CorrectionError(ValueError):
    """A taught path that cannot become a correction (the message says why); nothing was learned."""


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise CorrectionError(f"{name} must be a real number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise CorrectionError(f"{name} must be finite, got {v}")
    return v


def correction_from_path(pos: Any, dt: float, spec: Any, t0: float = 0.0) -> Demonstration:
    """The :class:`~rds_gym.data.Demonstration` of the path ``pos`` ``(T, spec.dim)`` sampled every
    ``dt`` seconds, its time stamps ``t0 + k dt`` (``t0``: when in the episode the path starts; a
    stroke drawn on its own starts at 0); ``spec`` is the task's
    :class:`~rds_gym.envs.spec.TaskSpec` (its ``dim`` and ``position_bounds``).

    Raises :class:`CorrectionError` naming the problem (see the module docstring).
    """
    dt = _number("dt", dt)
    if dt <= 0:
        raise CorrectionError(f"dt must be positive (seconds between the path's points), got {dt}")
    t0 = _number("t0", t0)
    if t0 < 0:
        raise CorrectionError(f"t0 must be non-negative (seconds into the episode), got {t0}")
    try:
        arr = np.asarray(pos, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CorrectionError(f"the path must be a (T, d) array of numbers: {exc}") from None
    dim = int(spec.dim)
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise CorrectionError(
            f"the path must have shape (T, {dim}) (points of the task's {dim}-D space), got {arr.shape}"
        )
    n = arr.shape[0]
    if n < 2:
        raise CorrectionError(f"the path has {n} point(s): a correction needs at least 2 (its velocity)")
    if n > MAX_CORRECTION_POINTS:
        raise CorrectionError(
            f"the path has {n} points, more than the {MAX_CORRECTION_POINTS} a correction may have"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        raise CorrectionError(
            f"the path has {int(bad.any(axis=1).sum())} point(s) with non-finite values (NaN or inf), "
            f"the first at index {int(np.nonzero(bad.any(axis=1))[0][0])}"
        )
    bounds = np.asarray(spec.position_bounds, dtype=float)
    outside = (arr < bounds[:, 0]) | (arr > bounds[:, 1])
    if outside.any():
        rows = np.nonzero(outside.any(axis=1))[0]
        first = int(rows[0])
        raise CorrectionError(
            f"{rows.size} point(s) of the path lie outside the task's workspace "
            f"{bounds.tolist()} ({spec.units}); the first, index {first}, is {arr[first].tolist()}"
        )
    vel = np.gradient(arr, dt, axis=0)
    return Demonstration(pos=arr, vel=vel, t=t0 + dt * np.arange(n))
