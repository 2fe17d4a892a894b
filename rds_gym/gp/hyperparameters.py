"""ML-II hyper-parameter fitting of the GP: limits, start points, the optimiser's result, warnings.

:func:`maximum_likelihood_kernel` is what :meth:`rds_gym.gp.GaussianProcess.optimize_hyperparameters`
runs before it fits: the checks of the options and the data's scale, the start points (the current
hyper-parameters clipped into the bounds, then random log-uniform ones), L-BFGS-B on the log
marginal likelihood (:mod:`rds_gym.gp.likelihood`), and the warnings: slow optimisations
(:class:`SlowOptimizationWarning`) and optima that sit at a default bound
(:class:`HyperparameterBoundWarning`).
"""

from __future__ import annotations

import logging
import math
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from rds_gym import validation
from rds_gym.gp.data import FloatArray, validate_xy
from rds_gym.gp.kernel import (
    DEFAULT_BOUNDS,
    HYPERPARAMETER_NAMES,
    SquaredExponential,
    check_bounds,
    check_coordinate_scale,
    sq_dists,
)
from rds_gym.gp.likelihood import LikelihoodObjective, OptimizationProgress, maximize_log_marginal_likelihood

__all__ = [
    "HyperparameterBoundWarning",
    "MAX_OPTIMIZE_POINTS",
    "SlowOptimizationWarning",
    "WARN_OPTIMIZE_POINTS",
    "maximum_likelihood_kernel",
]

_log = logging.getLogger("rds_gym.gp")

# ML-II costs O(n^3) time and ~4 n^2 doubles per likelihood evaluation, and an optimisation with
# 4 starts takes ~80-120 evaluations (LASA data). Measured with single-threaded BLAS on the project's
# 2-core machine: 0.016 s per evaluation at n = 500, 0.083 s at 1000, 0.50 s at 2000; n^3 gives ~20 s
# at 7000 (the reported 17 min, 1.6 GB). Above MAX it is refused, from WARN on it is announced.
MAX_OPTIMIZE_POINTS = 2000
WARN_OPTIMIZE_POINTS = 1000


class SlowOptimizationWarning(UserWarning):
    """Hyper-parameter optimisation on this many points will take long (see ``max_optimize_points``)."""


class HyperparameterBoundWarning(UserWarning):
    """The optimised value of a hyper-parameter sits at one of its bounds, so the bound, not the data,
    chose it: typically the data's units are far from those the bounds assume (see ``bounds``)."""


# A bound is active when the optimum is within this distance of it in log space (0.1 % of the value):
# L-BFGS-B projects onto an active bound, so a pinned parameter lands on it or within rounding.
_AT_BOUND_LOG_TOL = 1e-3


def _warn_at_bounds(
    theta: FloatArray,
    log_b: FloatArray,
    bounds: tuple[tuple[float, float], ...],
    X: FloatArray,
    Y: FloatArray,
) -> None:
    """One :class:`HyperparameterBoundWarning` per hyper-parameter that ends at a default bound.

    Only the defaults (:data:`~rds_gym.gp.kernel.DEFAULT_BOUNDS`) are an assumption about the data's
    units; bounds a caller chose for the data (as RDS does for the length, relative to the data's
    extent) are intent, and an optimum there is what they asked for. The noise variance's lower
    bound is a numerical floor that noise-free data (smooth demonstrations) legitimately reach: not
    warned about (at tiny units the signal variance reaches its lower bound too, and is).
    """
    extent = float(np.ptp(X, axis=0).max()) if X.shape[0] > 1 else 0.0
    scale = {
        "signal_variance": f"the targets' variance is {float(np.var(Y)):.3g}",
        "squared_length_scale": f"the inputs' largest extent squared is {extent**2:.3g}",
        "noise_variance": f"the targets' variance is {float(np.var(Y)):.3g}",
    }
    for i, name in enumerate(HYPERPARAMETER_NAMES):
        if tuple(bounds[i]) != tuple(DEFAULT_BOUNDS[i]):
            continue
        for side, j in (("lower", 0), ("upper", 1)):
            if name == "noise_variance" and side == "lower":
                continue  # noise-free data (smooth demonstrations) legitimately prefer the floor
            if abs(float(theta[i] - log_b[i, j])) <= _AT_BOUND_LOG_TOL:
                lo, hi = math.exp(log_b[i, 0]), math.exp(log_b[i, 1])
                warnings.warn(
                    f"optimize_hyperparameters: {name} = {math.exp(theta[i]):.4g} is at its {side} bound "
                    f"(bounds ({lo:.3g}, {hi:.3g})) and {scale[name]}: the bound, not the data, chose it. "
                    "Rescale the data (its units) or pass wider bounds=.",
                    HyperparameterBoundWarning,
                    stacklevel=4,
                )


def maximum_likelihood_kernel(
    kernel0: SquaredExponential,
    jitter: float,
    X: ArrayLike,
    Y: ArrayLike,
    n_restarts: int = 3,
    bounds: Any = None,
    random_state: Any = None,
    *,
    max_optimize_points: int = MAX_OPTIMIZE_POINTS,
    warn_optimize_points: int = WARN_OPTIMIZE_POINTS,
    callback: Callable[[OptimizationProgress], None] | None = None,
) -> tuple[SquaredExponential, FloatArray, FloatArray, bool]:
    """The kernel maximising the log marginal likelihood of ``(X, Y)`` (ML-II), and the data checked.

    L-BFGS-B in log space with the analytic gradient, started from the current
    hyper-parameters (clipped into the bounds) and from ``n_restarts`` points drawn
    log-uniformly within the bounds; the best optimum found is kept.

    Parameters
    ----------
    kernel0 : the current kernel (its hyper-parameters are the first start).
    jitter : the diagonal jitter of every likelihood evaluation.
    X : array_like of shape (n, d)
    Y : array_like of shape (n, m) or (n,)
    n_restarts : int, default 3
        Number of additional random starts.
    bounds : None or 3 (low, high) pairs, default None
        Bounds for ``(signal_variance, squared_length_scale, noise_variance)`` (not logged).
        ``None`` is :data:`~rds_gym.gp.kernel.DEFAULT_BOUNDS`, ``((1e-4, 1e8), (1e-4, 1e8),
        (1e-6, 1e6))``: wide enough for data in metres as well as millimetres and mm/s.
    random_state : None, int, numpy.random.Generator or SeedSequence
        Seeds ``numpy.random.default_rng`` for the restarts; deterministic for a fixed seed.
    max_optimize_points : int, default 2000 (:data:`MAX_OPTIMIZE_POINTS`)
        Refuse (``ValueError``) to optimise on more points: every likelihood evaluation costs
        ``O(n^3)`` time and about ``4 n^2`` doubles (7000 points: ~20 s each, 1.6 GB, ~17 min in
        all). Optimise on a sub-sample instead (e.g. ``X[::4], Y[::4]``), then
        :meth:`fit` on all points with the result; or raise the limit.
    warn_optimize_points : int, default 1000 (:data:`WARN_OPTIMIZE_POINTS`)
        From this many points on, a :class:`SlowOptimizationWarning` with the measured cost of
        one evaluation is issued, and each finished start is logged (logger ``rds_gym.gp``,
        level INFO).
    callback : callable, optional
        ``callback(progress)`` with an :class:`~rds_gym.gp.likelihood.OptimizationProgress`
        after every L-BFGS-B iteration (e.g. to print progress or to stop by raising).

    Warns
    -----
    HyperparameterBoundWarning
        For each hyper-parameter whose optimum lies at one of its default bounds (within 0.1 %),
        naming the parameter, the bound and the data's scale: at extreme units (data in 1e-8 or
        1e3 of the defaults' scale) the bounds decide, not the likelihood. Bounds you pass for a
        parameter are taken as intended and not warned about, nor is the noise variance's lower
        bound (a numerical floor that noise-free data legitimately reach).

    Returns
    -------
    kernel : SquaredExponential
        The optimum, with ``bounds``.
    X2, Y2, y_1d : the data as checked float arrays (``Y2`` 2-D) and whether ``Y`` was 1-D.

    Raises
    ------
    ValueError
        On invalid data, bounds or options, more than ``max_optimize_points`` points, or
        coordinates / targets so large that the likelihood overflows.
    numpy.linalg.LinAlgError
        If the likelihood cannot be evaluated at any start point.
    """
    jitter = validation.non_negative("jitter", jitter)
    n_restarts = validation.non_negative_int("n_restarts", n_restarts)
    max_points = validation.positive_int("max_optimize_points", max_optimize_points)
    warn_points = validation.positive_int("warn_optimize_points", warn_optimize_points)
    if callback is not None and not callable(callback):
        raise TypeError(f"callback must be callable or None, got {callback!r}")
    X2, Y2, y_1d = validate_xy(X, Y)
    n = X2.shape[0]
    if n > max_points:
        raise ValueError(
            f"optimize_hyperparameters on {n} points exceeds max_optimize_points={max_points}: "
            f"each likelihood evaluation costs O(n^3) time and ~{32 * n * n / 1e9:.1f} GB here "
            "(7000 points take ~17 min). Optimise on a sub-sample, e.g. "
            f"gp.optimize_hyperparameters(X[::{math.ceil(n / max_points)}], "
            f"Y[::{math.ceil(n / max_points)}]) and then gp.fit(X, Y), or pass "
            f"max_optimize_points={n} to wait."
        )
    # Data scale before bounds: bounds derived from extreme data overflow too, and the data
    # are the cause to name.
    D = sq_dists(X2, X2)  # hyper-parameter independent: computed once; raises on overflow
    b = check_bounds(bounds)
    Xc = X2 - X2.mean(axis=0)  # the fit after optimising must not overflow at the smallest l
    check_coordinate_scale(float(np.einsum("ij,ij->i", Xc, Xc).max()), b[1][0], Xc)
    if not math.isfinite(float(np.einsum("ij,ij->", Y2, Y2))):
        raise ValueError(
            f"Y values are too large (|Y| up to {np.abs(Y2).max():.3g}): the likelihood's quadratic "
            "term overflows float64; scale Y"
        )
    log_b = np.log(np.asarray(b, dtype=np.float64))
    rng = np.random.default_rng(random_state)
    starts = [np.clip(kernel0.theta, log_b[:, 0], log_b[:, 1])]
    starts += [rng.uniform(log_b[:, 0], log_b[:, 1]) for _ in range(n_restarts)]
    objective = LikelihoodObjective(D, Y2, jitter)
    slow = n >= warn_points
    if slow:
        objective(starts[0])  # remembered: L-BFGS-B's first evaluation is this one
        t = objective.last_seconds
        warnings.warn(
            f"optimize_hyperparameters on {n} points (warn_optimize_points={warn_points}): one "
            f"likelihood evaluation took {t:.2g} s and each of the {n_restarts + 1} L-BFGS-B starts "
            f"typically needs 10-40, so expect about {10 * t * (n_restarts + 1):.0f}-"
            f"{40 * t * (n_restarts + 1):.0f} s. Optimise on a sub-sample (e.g. every 2nd point) "
            "and fit() on all, or pass callback= to follow progress.",
            SlowOptimizationWarning,
            stacklevel=3,
        )

    result = maximize_log_marginal_likelihood(objective, starts, log_b, callback, _log if slow else None)
    if not math.isfinite(result.log_marginal_likelihood):
        raise np.linalg.LinAlgError(
            "log marginal likelihood could not be evaluated at any start point: K + (noise_variance "
            f"+ jitter) I is numerically singular everywhere tried (bounds {b}); raise the lower "
            "bound of noise_variance or remove duplicate points"
        )
    _warn_at_bounds(result.theta, log_b, b, X2, Y2)
    return SquaredExponential.from_theta(result.theta, b), X2, Y2, y_1d
