"""The paper's synthetic demonstrations: the joint-space line (Sec. V-C) and the spurious case (Sec. V-D)."""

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
