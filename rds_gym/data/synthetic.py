"""The paper's synthetic demonstrations: the joint-space line (Sec. V-C) and the spurious case (Sec. V-D),
and the whole reshaped joint-space motions of the ``JointReshape`` task (:func:`via_line_demonstration`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rds_gym.data.demonstration import Demonstration

HIGHDIM_START_DEG = np.array([35.0, 55.0, 15.0, -65.0, -15.0, 50.0])
HIGHDIM_GOAL_DEG = np.array([-60.0, 30.0, 30.0, -70.0, 25.0, 85.0])
TWENTY_DEG = float(np.deg2rad(20.0))


def linear_ds_trajectory(start: np.ndarray, goal: np.ndarray, gain: float, t: np.ndarray) -> np.ndarray:
    """Closed-form solution of ``xdot = gain (goal - x)``: ``goal + (start - goal) exp(-gain t)``."""
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    if start.shape != goal.shape or start.ndim != 1:
        raise ValueError(f"start and goal must be equal-length vectors, got {start.shape}, {goal.shape}")
    if not gain > 0:
        raise ValueError(f"gain must be positive, got {gain}")
    t = np.asarray(t, dtype=float).reshape(-1, 1)
    return goal + (start - goal) * np.exp(-gain * t)


def offset_line_demonstration(
    start: np.ndarray,
    goal: np.ndarray,
    gain: float = 3.0,
    t_window: tuple[float, float] = (0.25, 1.25),
    offset: float | np.ndarray = TWENTY_DEG,
    n_points: int = 100,
) -> Demonstration:
    """The demonstration of paper Sec. V-C, in any dimension.

    Along the original motion ``xdot = gain (goal - x)`` from ``start``, take the state at
    ``t_window[0]``; the demonstration is ``n_points`` samples of the straight line from that state
    to that state + ``offset`` (per coordinate), traversed at constant speed over ``t_window``.
    The paper uses 6 joints, angles in radians here, +20 deg and 100 points on [0.25, 1.25] s.
    """
    t0, t1 = map(float, t_window)
    if not 0 <= t0 < t1:
        raise ValueError(f"t_window must satisfy 0 <= t0 < t1, got {t_window}")
    if n_points < 2:
        raise ValueError(f"n_points must be >= 2, got {n_points}")
    x0 = linear_ds_trajectory(start, goal, gain, np.array([t0]))[0]
    offset = np.broadcast_to(np.asarray(offset, dtype=float), x0.shape)
    t = np.linspace(t0, t1, n_points)
    frac = ((t - t0) / (t1 - t0))[:, None]
    pos = x0 + frac * offset
    vel = np.broadcast_to(offset / (t1 - t0), pos.shape).copy()
    return Demonstration(pos=pos, vel=vel, t=t)


def highdim_demonstration(n_points: int = 100) -> Demonstration:
    """Paper Sec. V-C: 6 joints, from the paper's start/goal (radians), +20 deg lines on [0.25, 1.25] s."""
    return offset_line_demonstration(
        np.deg2rad(HIGHDIM_START_DEG), np.deg2rad(HIGHDIM_GOAL_DEG), n_points=n_points
    )


def spurious_demonstration(
    end: Sequence[float] | np.ndarray = (0.6, 0.6), duration: float = 1.0, n_points: int = 100
) -> Demonstration:
    """Paper Sec. V-D: a straight line from the goal ``[0, 0]`` out to ``end``, pushing away from the goal."""
    end = np.asarray(end, dtype=float)
    if end.ndim != 1:
        raise ValueError(f"end must be a vector, got shape {end.shape}")
    if not duration > 0:
        raise ValueError(f"duration must be positive, got {duration}")
    t = np.linspace(0.0, duration, n_points)
    pos = (t / duration)[:, None] * end
    vel = np.broadcast_to(end / duration, pos.shape).copy()
    return Demonstration(pos=pos, vel=vel, t=t)


def smoothstep(t: np.ndarray, t_a: float, t_b: float) -> tuple[np.ndarray, np.ndarray]:
    """``σ = 3u² - 2u³`` with ``u = (t - t_a) / (t_b - t_a)`` clipped to [0, 1], and ``dσ/dt``."""
    w = float(t_b) - float(t_a)
    if not w > 0:
        raise ValueError(f"smoothstep needs t_a < t_b, got {t_a}, {t_b}")
    u = np.clip((np.asarray(t, dtype=float) - t_a) / w, 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u), 6.0 * u * (1.0 - u) / w


def via_line_motion(
    start: np.ndarray,
    goal: np.ndarray,
    gain: float,
    t_window: tuple[float, float],
    offset: float | np.ndarray,
    t: np.ndarray,
    handover: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities at times ``t`` of the paper's reshaped motion (Sec. V-C), whole.

    Three pieces: the linear DS ``xdot = gain (goal - x)`` from ``start`` until ``t0``; the
    demonstrated straight line ``L(t)`` from that state ``h`` to the corner ``h + offset`` at constant
    speed over ``t_window = (t0, t1)``; the linear DS ``D(t)`` from the corner (``D(t1) = h + offset``)
    to the goal. With ``t0 = 0`` the motion leaves ``start`` on the line itself. The line hands over
    to the DS smoothly: on ``[t1 - handover / 2, t1 + handover / 2]`` the position is
    ``(1 - σ) L + σ D`` with :func:`smoothstep` ``σ``, so the velocity is continuous there
    (``handover`` defaults to ``1 / gain``, the base system's time constant). At ``t0 > 0`` the velocity
    jumps from the DS onto the line, as the paper's demonstration starts.
    """
    start = np.asarray(start, dtype=float)
    goal = np.asarray(goal, dtype=float)
    t0, t1 = map(float, t_window)
    if not 0 <= t0 < t1:
        raise ValueError(f"t_window must satisfy 0 <= t0 < t1, got {t_window}")
    tau = 1.0 / float(gain) if handover is None else float(handover)
    if not 0 < tau < t1 - t0:
        raise ValueError(f"handover must be in (0, t1 - t0) = (0, {t1 - t0:g}) s, got {tau}")
    offset = np.broadcast_to(np.asarray(offset, dtype=float), start.shape)
    t = np.asarray(t, dtype=float)
    h = linear_ds_trajectory(start, goal, gain, np.array([t0]))[0]
    corner = h + offset
    speed = offset / (t1 - t0)
    line = h + (t - t0)[:, None] * speed  # L(t), also past t1
    ds = goal + (corner - goal) * np.exp(-gain * (t - t1))[:, None]  # D(t), also before t1
    sigma, dsigma = smoothstep(t, t1 - 0.5 * tau, t1 + 0.5 * tau)
    sig, dsig = sigma[:, None], dsigma[:, None]
    pos = (1.0 - sig) * line + sig * ds
    vel = (1.0 - sig) * speed + sig * gain * (goal - ds) + dsig * (ds - line)
    head = t < t0
    pos[head] = linear_ds_trajectory(start, goal, gain, t[head])
    vel[head] = gain * (goal - pos[head])
    return pos, vel


def via_line_demonstration(
    start: np.ndarray,
    goal: np.ndarray,
    gain: float = 3.0,
    t_window: tuple[float, float] = (0.0, 1.0),
    offset: float | np.ndarray = TWENTY_DEG,
    duration: float = 3.5,
    n_points: int = 100,
    resolution: float = 2.5e-4,
) -> Demonstration:
    """:func:`via_line_motion` on ``[0, duration]``, sampled at ``n_points`` times spread **evenly along
    its path** (equal arc length between consecutive samples, first and last sample at ``0`` and
    ``duration``), with the exact positions and velocities at those times.

    The paper's SEA re-samples a reproduction evenly along its arc length and pairs its points with
    the demonstration's samples in order; a demonstration sampled evenly in arc length is the one a
    perfect tracing scores 0 against. The sample times come from the arc length of the motion
    evaluated every ``resolution`` seconds (linear interpolation of time against arc length), so the
    spacing is equal to within the motion's travel over one ``resolution``.
    """
    start = np.asarray(start, dtype=float)
    if not duration > float(t_window[1]):
        raise ValueError(f"duration must exceed t_window[1] = {t_window[1]}, got {duration}")
    if n_points < 2:
        raise ValueError(f"n_points must be >= 2, got {n_points}")
    if not resolution > 0:
        raise ValueError(f"resolution must be positive, got {resolution}")
    fine_t = np.linspace(0.0, duration, int(np.ceil(duration / resolution)) + 1)
    fine, _ = via_line_motion(start, goal, gain, t_window, offset, fine_t)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(fine, axis=0), axis=1))])
    if not np.all(np.diff(arc) > 0):
        raise ValueError("the motion stands still at some instant: it cannot be sampled along its path")
    t = np.interp(np.linspace(0.0, arc[-1], n_points), arc, fine_t)
    t[0], t[-1] = 0.0, duration
    pos, vel = via_line_motion(start, goal, gain, t_window, offset, t)
    return Demonstration(pos=pos, vel=vel, t=t)
