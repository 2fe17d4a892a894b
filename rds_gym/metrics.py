"""Reproduction-error metrics: pure functions on arrays, used by experiments, rewards and benchmarks.

This module is the single home of the swept error area (SEA): environments build their rewards from
:func:`segment_areas`, so an episode's summed area reward equals :func:`swept_error_area` of its path.
It is also the single home of the **stall** (:func:`stalls`, :func:`stalled` and the ``STALL_*``
constants): the bench (:mod:`rds_gym.bench.evaluate`) and ``rds-gym reproduce stall`` both call it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import Any, Literal

import numpy as np

from rds_gym import validation

Resample = Literal["path", "time"] | None


def _path(name: str, x: np.ndarray, min_len: int = 1) -> np.ndarray:
    x = validation.finite_array(name, getattr(x, "pos", x))
    if x.ndim != 2:
        raise ValueError(f"{name} must be a (T, d) array of positions, got shape {x.shape}")
    if x.shape[0] < min_len:
        raise ValueError(f"{name} needs at least {min_len} samples, got {x.shape[0]}")
    return x


@lru_cache(maxsize=16)
def _pairs(d: int) -> tuple[np.ndarray, np.ndarray]:
    # Cached: segment_areas runs in every env.step.
    return np.triu_indices(d, k=1)


def _triangle_areas(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    # |u ∧ v|² as a sum of squared 2x2 minors: valid in any dimension and free of the cancellation
    # that |u|²|v|² - (u·v)² suffers for nearly collinear edges.
    u, v = q - p, r - p
    d = u.shape[-1]
    if d == 1:
        return np.zeros(u.shape[:-1])
    i, j = _pairs(d)
    minors = u[..., i] * v[..., j] - u[..., j] * v[..., i]
    return 0.5 * np.sqrt(np.einsum("...k,...k->...", minors, minors))


def segment_areas(reproduction: np.ndarray, demonstration: np.ndarray) -> np.ndarray:
    """Areas of the tetragons ``(x_e^t, x_e^{t+1}, x_d^{t+1}, x_d^t)`` for ``t = 1..T-1``.

    Each tetragon is split along its diagonal ``x_e^t -- x_d^{t+1}`` into two triangles, which
    gives the polygon area for convex tetragons and works in any dimension. Inputs are ``(T, d)``
    arrays of the same shape (already aligned); the result has shape ``(T-1,)``.
    """
    xe = _path("reproduction", reproduction, 2)
    xd = _path("demonstration", demonstration, 2)
    if xe.shape != xd.shape:
        raise ValueError(f"aligned paths must have equal shapes, got {xe.shape} and {xd.shape}")
    a, b, c, d = xe[:-1], xe[1:], xd[1:], xd[:-1]
    return _triangle_areas(a, b, c) + _triangle_areas(a, c, d)


def tetragon_area(a: Sequence[float], b: Sequence[float], c: Sequence[float], d: Sequence[float]) -> float:
    """The area of one tetragon ``(a, b, c, d)`` = ``(x_e^t, x_e^{t+1}, x_d^{t+1}, x_d^t)`` of
    :func:`segment_areas`, for points given as plain float sequences of any (equal) length.

    The same split along the diagonal ``a -- c`` and the same sum of squared 2x2 minors as
    :func:`segment_areas` (so it agrees with it to rounding), computed without numpy: the per-step
    reward of the environments calls it once per step, where numpy's call overhead would dominate.
    The two task dimensions (2 and 7) are written out term by term (several times faster than loops;
    the same operations in the same order, so the same bits). Inputs are not validated (the caller
    owns finite, equal-length points).
    """
    n = len(a)
    tri = _triangle_area_2 if n == 2 else _triangle_area_7 if n == 7 else _triangle_area
    return tri(a, b, c) + tri(a, c, d)


def _triangle_area(p: Sequence[float], q: Sequence[float], r: Sequence[float]) -> float:
    """Half the norm of ``u ^ v`` (``u = q - p``, ``v = r - p``): the root of the summed squared minors
    ``u_i v_j - u_j v_i`` over ``i < j`` in lexicographic order."""
    u = [qi - pi for qi, pi in zip(q, p, strict=True)]
    v = [ri - pi for ri, pi in zip(r, p, strict=True)]
    n = len(u)
    if n == 2:
        return 0.5 * abs(u[0] * v[1] - u[1] * v[0])
    s = 0.0
    for i in range(n - 1):
        ui, vi = u[i], v[i]
        for j in range(i + 1, n):
            m = ui * v[j] - u[j] * vi
            s += m * m
    return 0.5 * math.sqrt(s)


def _triangle_area_2(p: Sequence[float], q: Sequence[float], r: Sequence[float]) -> float:
    """:func:`_triangle_area` of 2-D points."""
    p0, p1 = p
    q0, q1 = q
    r0, r1 = r
    return 0.5 * abs((q0 - p0) * (r1 - p1) - (q1 - p1) * (r0 - p0))


def _triangle_area_7(p: Sequence[float], q: Sequence[float], r: Sequence[float]) -> float:
    """:func:`_triangle_area` of 7-D points, the 21 minors written out in the loop's order."""
    p0, p1, p2, p3, p4, p5, p6 = p
    q0, q1, q2, q3, q4, q5, q6 = q
    r0, r1, r2, r3, r4, r5, r6 = r
    u0, u1, u2, u3, u4, u5, u6 = q0 - p0, q1 - p1, q2 - p2, q3 - p3, q4 - p4, q5 - p5, q6 - p6
    v0, v1, v2, v3, v4, v5, v6 = r0 - p0, r1 - p1, r2 - p2, r3 - p3, r4 - p4, r5 - p5, r6 - p6
    m = u0 * v1 - u1 * v0
    s = m * m
    m = u0 * v2 - u2 * v0
    s += m * m
    m = u0 * v3 - u3 * v0
    s += m * m
    m = u0 * v4 - u4 * v0
    s += m * m
    m = u0 * v5 - u5 * v0
    s += m * m
    m = u0 * v6 - u6 * v0
    s += m * m
    m = u1 * v2 - u2 * v1
    s += m * m
    m = u1 * v3 - u3 * v1
    s += m * m
    m = u1 * v4 - u4 * v1
    s += m * m
    m = u1 * v5 - u5 * v1
    s += m * m
    m = u1 * v6 - u6 * v1
    s += m * m
    m = u2 * v3 - u3 * v2
    s += m * m
    m = u2 * v4 - u4 * v2
    s += m * m
    m = u2 * v5 - u5 * v2
    s += m * m
    m = u2 * v6 - u6 * v2
    s += m * m
    m = u3 * v4 - u4 * v3
    s += m * m
    m = u3 * v5 - u5 * v3
    s += m * m
    m = u3 * v6 - u6 * v3
    s += m * m
    m = u4 * v5 - u5 * v4
    s += m * m
    m = u4 * v6 - u6 * v4
    s += m * m
    m = u5 * v6 - u6 * v5
    s += m * m
    return 0.5 * math.sqrt(s)


MAX_RESAMPLE_POINTS = 1_000_000
"""Largest ``n_points`` the re-sampling functions accept (16 MB per 2-D path)."""


def _n_points(n_points: int) -> int:
    n = validation.positive_int("n_points", n_points)
    if n > MAX_RESAMPLE_POINTS:
        raise ValueError(f"n_points={n} is above the limit MAX_RESAMPLE_POINTS={MAX_RESAMPLE_POINTS}")
    return n


def resample_path(x: np.ndarray, n_points: int) -> np.ndarray:
    """Re-sample a path to ``n_points`` points equidistant along its arc length."""
    x = _path("path", x)
    n_points = _n_points(n_points)
    seg = np.linalg.norm(np.diff(x, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] == 0.0:
        return np.repeat(x[:1], n_points, axis=0)
    keep = np.concatenate([[True], seg > 0])  # interp needs increasing abscissae
    s, x = s[keep], x[keep]
    target = np.linspace(0.0, s[-1], n_points)
    return np.stack([np.interp(target, s, x[:, i]) for i in range(x.shape[1])], axis=1)


def resample_time(x: np.ndarray, n_points: int) -> np.ndarray:
    """Re-sample a path to ``n_points`` points equidistant in time (sample index)."""
    x = _path("path", x)
    n_points = _n_points(n_points)
    src = np.linspace(0.0, 1.0, x.shape[0])
    target = np.linspace(0.0, 1.0, n_points)
    return np.stack([np.interp(target, src, x[:, i]) for i in range(x.shape[1])], axis=1)


def swept_error_area(reproduction: Any, demonstration: Any, resample: Resample = "path") -> float:
    """Swept error area (SEA) between a reproduced and a demonstrated path (paper Sec. V-A).

    ``SEA = sum_t A(x_e^t, x_e^{t+1}, x_d^t, x_d^{t+1})`` after the reproduction is re-sampled to
    the demonstration's ``T_d`` points. ``resample="path"`` (default) re-samples equidistantly along
    the reproduction's arc length, as the paper states, and gives numbers close to the paper's;
    ``"time"`` re-samples uniformly in time; ``None`` takes the two paths as already aligned.

    Either argument may be an array ``(T, d)`` or an object with a ``pos`` attribute. Units are
    those of the positions squared (mm² for LASA).
    """
    xd = _path("demonstration", demonstration, 2)
    xe = _path("reproduction", reproduction, 1)
    if xe.shape[1] != xd.shape[1]:
        raise ValueError(f"dimension mismatch: reproduction d={xe.shape[1]}, demonstration d={xd.shape[1]}")
    if resample == "path":
        xe = resample_path(xe, xd.shape[0])
    elif resample == "time":
        xe = resample_time(xe, xd.shape[0])
    elif resample is not None:
        raise ValueError(f"resample must be 'path', 'time' or None, got {resample!r}")
    return float(np.sum(segment_areas(xe, xd)))


def shape_error(reproduction: Any, demonstration: Any, n_points: int | None = None) -> float:
    """A floor-free SEA: both paths re-sampled equidistantly along their arc length, then swept.

    The paper's SEA re-samples only the reproduction, so a demonstration scored against its own
    time-sampled copy is not 0 (median 31 mm² over LASA at 100 samples); this one is 0 for any
    reproduction that traces the demonstrated path, however it is timed. ``n_points`` defaults to
    the demonstration's sample count.
    """
    xd = _path("demonstration", demonstration, 2)
    xe = _path("reproduction", reproduction, 1)
    if xe.shape[1] != xd.shape[1]:
        raise ValueError(f"dimension mismatch: reproduction d={xe.shape[1]}, demonstration d={xd.shape[1]}")
    n = xd.shape[0] if n_points is None else _n_points(n_points)
    return float(np.sum(segment_areas(resample_path(xe, n), resample_path(xd, n))))


def velocity_rmse(predicted_vel: np.ndarray, demonstrated_vel: np.ndarray) -> float:
    """``V_rmse = sqrt(mean_t |xdot_d^t - f(x_d^t)|^2)`` on the training positions (paper Sec. V-A)."""
    p = _path("predicted_vel", predicted_vel)
    d = _path("demonstrated_vel", demonstrated_vel)
    if p.shape != d.shape:
        raise ValueError(f"velocity shapes differ: {p.shape} and {d.shape}")
    return float(np.sqrt(np.mean(np.sum((d - p) ** 2, axis=1))))


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Dynamic-time-warping distance (sum of Euclidean costs along the optimal warping path)."""
    a = _path("a", a)
    b = _path("b", b)
    if a.shape[1] != b.shape[1]:
        raise ValueError(f"dimension mismatch: {a.shape[1]} and {b.shape[1]}")
    n, m = len(a), len(b)
    cost = np.linalg.norm(a[:, None, :] - b[None, :, :], axis=2)
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    # Sweep anti-diagonals: every cell on one depends only on the two before it.
    for k in range(2, n + m + 1):
        i = np.arange(max(1, k - m), min(n, k - 1) + 1)
        j = k - i
        best = np.minimum(np.minimum(acc[i - 1, j], acc[i, j - 1]), acc[i - 1, j - 1])
        acc[i, j] = cost[i - 1, j - 1] + best
    return float(acc[n, m])


def distance_to_goal(x: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """Euclidean distance of each row of ``x`` (``(..., d)``) to ``goal`` (``(d,)``)."""
    x = np.asarray(x, dtype=float)
    goal = np.asarray(goal, dtype=float)
    if x.shape[-1] != goal.shape[-1]:
        raise ValueError(f"dimension mismatch: x has d={x.shape[-1]}, goal has d={goal.shape[-1]}")
    return np.linalg.norm(x - goal, axis=-1)


def convergence_time(t: np.ndarray, path: np.ndarray, goal: np.ndarray, tol: float) -> float:
    """First time after which the path stays within ``tol`` of ``goal``; ``inf`` if it never does."""
    if not tol > 0:
        raise ValueError(f"tol must be positive, got {tol}")
    dist = distance_to_goal(_path("path", path), goal)
    t = np.asarray(t, dtype=float)
    if t.shape != dist.shape:
        raise ValueError(f"t has shape {t.shape}, path has {dist.shape[0]} samples")
    outside = np.nonzero(dist > tol)[0]
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else float("inf")


def summary(values: Any) -> tuple[float, float, float]:
    """Median, 10 % and 90 % quantiles: the paper's ``M_e / Q10 / Q90`` of a list of errors."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size == 0:
        raise ValueError("summary of an empty list")
    return float(np.median(v)), float(np.quantile(v, 0.1)), float(np.quantile(v, 0.9))


def stall_intervals(
    t: np.ndarray,
    path: np.ndarray,
    vel: np.ndarray,
    goal: np.ndarray,
    speed_tol: float,
    distance_tol: float,
    min_duration: float = 0.1,
) -> list[tuple[float, float, np.ndarray]]:
    """Intervals where the velocity vanishes away from the goal: the paper's detection of a spurious
    attractor (Sec. V-D), the instrument of ``rds-gym reproduce spurious``
    (:mod:`rds_gym.experiments.spurious`) and of the tests of that analytic case.

    This is **not** rds-gym's stall measure (that is :func:`stalls` / :func:`stalled`, used by the bench
    and by ``rds-gym reproduce stall``): it takes an explicit speed tolerance in the model's own units
    and the velocities at the samples, so it times the rest at the attractor to the sample.

    Returns ``(t_start, t_end, mean position)`` for every run of samples with ``|xdot| < speed_tol``
    and distance to the goal ``> distance_tol`` lasting at least ``min_duration`` seconds.
    """
    if not (speed_tol > 0 and distance_tol > 0):
        raise ValueError("speed_tol and distance_tol must be positive")
    x = _path("path", path)
    v = _path("vel", vel)
    t = np.asarray(t, dtype=float)
    if not (len(t) == len(x) == len(v)):
        raise ValueError(f"t, path and vel lengths differ: {len(t)}, {len(x)}, {len(v)}")
    still = (np.linalg.norm(v, axis=1) < speed_tol) & (distance_to_goal(x, goal) > distance_tol)
    edges = np.diff(np.concatenate([[0], still.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0] - 1
    return [
        (float(t[a]), float(t[b]), x[a : b + 1].mean(axis=0))
        for a, b in zip(starts, ends, strict=True)
        if t[b] - t[a] >= min_duration
    ]


STALL_SECONDS = 1.0
"""A stall lasts at least this long (40 control steps of the environments: far beyond a controller's lag
of a few steps, well short of the clock's switch-off time ``t_f`` that ends RDS's stalls)."""

STALL_SPEED_FRACTION = 0.05
"""Moving less than this fraction of the reference's mean path speed (over :data:`STALL_SECONDS`) is
standing still (LASA: about 2 mm/s, so less than about 2 mm in the second)."""

STALL_RADIUS_FACTOR = 5.0
"""A stall counts only farther than this many goal tolerances from the goal (a DS slows down to the goal)."""


def path_speed(path: Any, t: np.ndarray | None = None) -> float:
    """Mean path speed of a path: its length over its duration (``t``, or ``path.t`` of a demonstration)."""
    times = np.asarray(getattr(path, "t", None) if t is None else t, dtype=float)
    x = _path("path", path, 2)
    if times.shape != (x.shape[0],):
        raise ValueError(f"path_speed needs one time per sample ({x.shape[0]}), got shape {times.shape}")
    duration = float(times[-1] - times[0])
    if not duration > 0:
        raise ValueError(f"the path must last a positive time, got {duration}")
    return float(np.linalg.norm(np.diff(x, axis=0), axis=1).sum()) / duration


def _stall_windows(
    t: np.ndarray,
    path: np.ndarray,
    goal: np.ndarray,
    reference_speed: float,
    goal_tolerance: float,
    seconds: float,
    fraction: float,
    radius_factor: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The positions and the first and last sample index of every stalled window (see :func:`stalls`)."""
    x = _path("path", path)
    t = validation.finite_array("t", t)
    if t.shape != (x.shape[0],):
        raise ValueError(f"t must have one time per sample ({x.shape[0]}), got shape {t.shape}")
    if not np.all(np.diff(t) > 0):
        raise ValueError("t must increase strictly")
    window = validation.positive("seconds", seconds)
    speed = validation.positive("reference_speed", reference_speed)
    max_moved = validation.positive("fraction", fraction) * speed * window
    tolerance = validation.positive("goal_tolerance", goal_tolerance)
    radius = validation.positive("radius_factor", radius_factor) * tolerance
    far = distance_to_goal(x, goal) > radius
    n = x.shape[0]
    if n < 2:
        empty = np.zeros(0, dtype=int)
        return x, empty, empty
    # Each sample stands for the times nearer to it than to its neighbours (the last one for half its
    # last step beyond it); a window from sample i ends at the sample standing for t_i + seconds, at
    # least one step later. Uniform t = k dt: the window is max(1, round(seconds / dt)) steps.
    upper = np.append(0.5 * (t[1:] + t[:-1]), t[-1] + 0.5 * (t[-1] - t[-2]))
    first = np.arange(n)
    last = np.maximum(np.searchsorted(upper, t + window, side="right"), first + 1)
    fits = last < n  # the window ends within the path
    first, last = first[fits], last[fits]
    near = np.concatenate([[0], np.cumsum(~far)])  # a running count of samples near the goal
    wholly_far = near[last + 1] - near[first] == 0
    moved = np.linalg.norm(x[last] - x[first], axis=1)
    stalled = wholly_far & (moved < max_moved)
    return x, first[stalled], last[stalled]


def stalls(
    t: np.ndarray,
    path: np.ndarray,
    goal: np.ndarray,
    reference_speed: float,
    goal_tolerance: float,
    seconds: float = STALL_SECONDS,
    fraction: float = STALL_SPEED_FRACTION,
    radius_factor: float = STALL_RADIUS_FACTOR,
) -> list[tuple[float, float, np.ndarray]]:
    """The stalls of a motion: rds-gym's one stall measure (the bench, :mod:`rds_gym.bench.evaluate`, and
    ``rds-gym reproduce stall``).

    A window of ``seconds`` **stalls** if it lies wholly farther than ``radius_factor × goal_tolerance``
    from the goal and the motion's displacement over it is below ``fraction × reference_speed ×
    seconds`` (``reference_speed``: the reference's mean path speed, :func:`path_speed`): the motion has
    stopped short of the goal -- RDS waiting in a spurious equilibrium of ``f + u`` until its clock
    switches ``u`` off. ``t`` are the sample times (strictly increasing, not necessarily uniform): a
    window runs from a sample to the sample nearest to ``seconds`` later (found by ``searchsorted`` on
    the midpoints between samples; at least one step; uniform ``t = k dt``: ``max(1, round(seconds /
    dt))`` steps), and only windows that end within the path count.

    Returns ``(t_start, t_end, mean position)`` for each maximal time interval covered by stalled
    windows (overlapping or touching windows are one stall), in time order.
    """
    x, first, last = _stall_windows(
        t, path, goal, reference_speed, goal_tolerance, seconds, fraction, radius_factor
    )
    if first.size == 0:
        return []
    t = np.asarray(t, dtype=float)
    # ``last`` never decreases with ``first``: a new stall starts where a window starts after the last ended
    new = np.concatenate([[True], first[1:] > last[:-1]])
    starts = first[new]
    ends = last[np.append(np.nonzero(new)[0][1:] - 1, first.size - 1)]
    return [(float(t[a]), float(t[b]), x[a : b + 1].mean(axis=0)) for a, b in zip(starts, ends, strict=True)]


def stalled(
    t: np.ndarray,
    path: np.ndarray,
    goal: np.ndarray,
    reference_speed: float,
    goal_tolerance: float,
    seconds: float = STALL_SECONDS,
    fraction: float = STALL_SPEED_FRACTION,
    radius_factor: float = STALL_RADIUS_FACTOR,
) -> bool:
    """Whether the motion stalls anywhere away from the goal (:func:`stalls`, same arguments)."""
    _, first, _ = _stall_windows(
        t, path, goal, reference_speed, goal_tolerance, seconds, fraction, radius_factor
    )
    return bool(first.size)
