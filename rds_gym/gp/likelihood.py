"""Log marginal likelihood of the multi-output GP and its gradient (paper Sec. III, ML-II), as functions.

The ``m`` outputs are independent GPs sharing the kernel, so the log marginal likelihood is the sum
over outputs of Rasmussen & Williams' Eq. (2.30)::

    log p(Y | X, theta) = -1/2 tr(Y^T K^{-1} Y) - m/2 log det K - n m/2 log(2 pi),
    K = K_SE(X, X) + (sigma_n^2 + jitter) I,

and its gradient w.r.t. ``theta = log([sigma_k^2, l, sigma_n^2])`` is
``1/2 tr((alpha alpha^T - m K^{-1}) dK/dtheta_j)`` with ``alpha = K^{-1} Y``. This equals
scikit-learn's ``log_marginal_likelihood`` for ``ConstantKernel(sigma_k^2) * RBF(sqrt(l)) +
WhiteKernel(sigma_n^2)`` with ``alpha=jitter``; scikit-learn's length-scale entry of the gradient is
w.r.t. ``log(sqrt(l))`` and so twice ours.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg import lapack  # type: ignore[import-untyped]
from scipy.optimize import OptimizeResult, minimize  # type: ignore[import-untyped]

from rds_gym.gp.kernel import SquaredExponential

__all__ = [
    "LikelihoodObjective",
    "OptimizationProgress",
    "OptimizationResult",
    "log_marginal_likelihood",
    "log_marginal_likelihood_from_factor",
    "maximize_log_marginal_likelihood",
]

FloatArray = NDArray[np.float64]
_LOG_2PI = math.log(2.0 * math.pi)

_dpotrf = lapack.dpotrf
_dpotri = lapack.dpotri
_dpotrs = lapack.dpotrs


def log_marginal_likelihood_from_factor(L: FloatArray, Y: FloatArray, alpha: FloatArray) -> float:
    """LML from an existing factorisation: ``L`` lower factor of ``K``, ``alpha = K^{-1} Y`` (``O(n m)``)."""
    n, m = Y.shape
    return (
        -0.5 * float(np.einsum("ij,ij->", Y, alpha))
        - m * float(np.sum(np.log(np.diagonal(L))))
        - 0.5 * n * m * _LOG_2PI
    )


def log_marginal_likelihood(
    theta: ArrayLike, sq_dists: FloatArray, Y: FloatArray, jitter: float = 0.0, eval_gradient: bool = False
) -> tuple[float, FloatArray]:
    """Log marginal likelihood summed over outputs, and its gradient w.r.t. ``theta``.

    Parameters
    ----------
    theta : array_like of shape (3,)
        ``log([signal_variance, squared_length_scale, noise_variance])``.
    sq_dists : ndarray of shape (n, n)
        Squared distances between the training inputs (:func:`rds_gym.gp.kernel.sq_dists`);
        independent of ``theta``, so an optimiser computes them once.
    Y : ndarray of shape (n, m)
        Training targets.
    jitter : float, default 0.0
        Added to the diagonal with ``sigma_n^2`` (no escalation here).
    eval_gradient : bool, default False
        Also compute the gradient (otherwise zeros are returned in its place).

    Returns
    -------
    lml : float
        ``-inf`` if ``K`` is not numerically positive definite.
    grad : ndarray of shape (3,)
        Zeros unless ``eval_gradient`` (and when ``lml`` is ``-inf``).
    """
    kernel = SquaredExponential.from_theta(theta)
    n, m = Y.shape
    Kse = kernel.se_from_sq_dists(sq_dists)
    K = Kse.copy()
    K.flat[:: n + 1] += kernel.noise_variance + jitter
    c, info = _dpotrf(K.T, lower=0, clean=1, overwrite_a=1)  # c = L^T (Fortran)
    if info != 0:
        return -np.inf, np.zeros(3)
    alpha, info = _dpotrs(c, Y, lower=0)
    if info != 0:
        return -np.inf, np.zeros(3)
    lml = (
        -0.5 * float(np.einsum("ij,ij->", Y, alpha))
        - m * float(np.sum(np.log(np.diagonal(c))))
        - 0.5 * n * m * _LOG_2PI
    )
    if not eval_gradient:
        return lml, np.zeros(3)
    # dpotri writes the upper triangle of K^{-1}; the lower one stays zero (clean=1).
    U, info = _dpotri(c, lower=0, overwrite_c=1)
    if info != 0:
        return -np.inf, np.zeros(3)

    def tr_inv(S: FloatArray) -> float:
        # tr(K^{-1} S) for symmetric S from the upper triangle only (no symmetrising).
        return 2.0 * float(np.einsum("ij,ij->", U, S)) - float(np.diagonal(U) @ np.diagonal(S))

    # dK/dtheta_j = s_j M_j: 0.5 s_j (tr(alpha alpha^T M_j) - m tr(K^{-1} M_j)), summed over outputs.
    grad = np.empty(3)
    for j, (s, M) in enumerate(kernel.gradient_from_sq_dists(sq_dists, Kse)):
        if M is None:  # identity
            grad[j] = 0.5 * s * (float(np.einsum("ij,ij->", alpha, alpha)) - m * float(np.trace(U)))
        else:
            grad[j] = 0.5 * s * (float(np.einsum("ij,ij->", alpha, M @ alpha)) - m * tr_inv(M))
    return lml, grad


class LikelihoodObjective:
    """``theta -> (-LML, -grad)`` for a minimiser, remembering the last evaluation.

    L-BFGS-B evaluates its start point first; remembering it lets a caller time one evaluation
    (to warn about a long run) without paying for it twice.

    Attributes
    ----------
    n_evaluations : int
        Likelihood evaluations done (repeats of the last point not counted).
    last_seconds : float
        Wall time of the most recent evaluation.
    """

    def __init__(self, sq_dists: FloatArray, Y: FloatArray, jitter: float) -> None:
        self.sq_dists, self.Y, self.jitter = sq_dists, Y, jitter
        self.n_evaluations = 0
        self.last_seconds = 0.0
        self._last: tuple[FloatArray, float, FloatArray] | None = None

    def __call__(self, theta: FloatArray) -> tuple[float, FloatArray]:
        if self._last is not None and np.array_equal(self._last[0], theta):
            return self._last[1], self._last[2].copy()
        t0 = time.perf_counter()
        lml, grad = log_marginal_likelihood(theta, self.sq_dists, self.Y, self.jitter, True)
        self.last_seconds = time.perf_counter() - t0
        self.n_evaluations += 1
        f, g = (np.inf, np.zeros(3)) if not np.isfinite(lml) else (-lml, -grad)
        self._last = (np.array(theta, dtype=np.float64), f, g.copy())
        return f, g


@dataclass(frozen=True)
class OptimizationProgress:
    """What a progress callback of the hyper-parameter optimisation receives, after every iteration.

    Attributes
    ----------
    start : int
        Index of the current L-BFGS-B start (0 is the current hyper-parameters).
    n_starts : int
        Number of starts in total (``n_restarts + 1``).
    iteration : int
        L-BFGS-B iterations of this start so far.
    n_evaluations : int
        Likelihood evaluations so far, over all starts (each ``O(n^3)``).
    log_marginal_likelihood : float
        At the current iterate.
    best_log_marginal_likelihood : float
        Best over the finished starts and the current iterate.
    elapsed : float
        Seconds since the optimisation began.
    """

    start: int
    n_starts: int
    iteration: int
    n_evaluations: int
    log_marginal_likelihood: float
    best_log_marginal_likelihood: float
    elapsed: float


@dataclass(frozen=True)
class OptimizationResult:
    """Best optimum found: ``theta`` (log hyper-parameters), its LML, and the evaluations spent."""

    theta: FloatArray
    log_marginal_likelihood: float
    n_evaluations: int


def maximize_log_marginal_likelihood(
    objective: LikelihoodObjective,
    starts: Sequence[FloatArray],
    log_bounds: FloatArray,
    callback: Callable[[OptimizationProgress], None] | None = None,
    log: logging.Logger | None = None,
) -> OptimizationResult:
    """L-BFGS-B with the analytic gradient from every start in ``starts``; the best optimum is kept.

    Parameters
    ----------
    objective : LikelihoodObjective
    starts : sequence of ndarray of shape (3,)
        Start points in ``theta`` space (inside ``log_bounds``).
    log_bounds : ndarray of shape (3, 2)
    callback : callable, optional
        Called with an :class:`OptimizationProgress` after every L-BFGS-B iteration.
    log : logging.Logger, optional
        Receives one INFO line per finished start (for long runs).

    Returns
    -------
    OptimizationResult
        ``log_marginal_likelihood`` is ``-inf`` if no start could be evaluated.
    """
    t0 = time.perf_counter()
    best_theta, best_f = np.asarray(starts[0], dtype=np.float64), np.inf
    for i, th0 in enumerate(starts):
        iterations = [0]

        # scipy hands the iterate (as an OptimizeResult) only to a callback whose sole parameter
        # is named intermediate_result; a factory binds this start's index and the best so far.
        def make_report(i: int, best_f: float, iterations: list[int]) -> Callable[[OptimizeResult], None]:
            def report(intermediate_result: OptimizeResult) -> None:
                iterations[0] += 1
                if callback is not None:
                    f = float(intermediate_result.fun)
                    callback(
                        OptimizationProgress(
                            start=i,
                            n_starts=len(starts),
                            iteration=iterations[0],
                            n_evaluations=objective.n_evaluations,
                            log_marginal_likelihood=-f,
                            best_log_marginal_likelihood=-min(f, best_f),
                            elapsed=time.perf_counter() - t0,
                        )
                    )

            return report

        cb = make_report(i, best_f, iterations)
        res = minimize(objective, th0, jac=True, method="L-BFGS-B", bounds=log_bounds, callback=cb)
        if res.fun < best_f:
            best_theta, best_f = np.asarray(res.x, dtype=np.float64), float(res.fun)
        if log is not None:
            log.info(
                "ML-II start %d/%d: LML %.6g after %d iterations (best %.6g); %d evaluations, %.1f s",
                i + 1, len(starts), -float(res.fun), iterations[0], -best_f, objective.n_evaluations,
                time.perf_counter() - t0,
            )  # fmt: skip
    return OptimizationResult(best_theta, -best_f, objective.n_evaluations)
