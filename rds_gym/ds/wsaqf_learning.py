"""Learning the WSAQF CLF from demonstrations: CLF-DM's objective, its analytic gradient, L-BFGS-B
with restarts (:func:`learn_wsaqf`).

With the cosine between the gradient and the demonstrated velocity
``psi_n = grad V(x_n)^T xdot_n / (|grad V(x_n)| |xdot_n|)``,

    min_theta  J = 1/N sum_n [ (1 + w)/2 sign(psi_n) psi_n^2 + (1 - w)/2 psi_n^2 ]   s.t. P^l > 0,

i.e. ``psi^2`` for every demonstrated point along which ``V`` would grow and ``-w psi^2`` (a small
reward) for the others. ``P^l > 0`` holds by construction (:mod:`rds_gym.ds.wsaqf`), so an
unconstrained quasi-Newton method with the analytic gradient (scipy's L-BFGS-B) solves the problem.
Positions are normalised by the largest distance of the data from the goal (``scale``), which
changes neither the ``psi_n`` nor the learned field, only the conditioning; the parameters are kept
in a box (:data:`LOG_DIAG_BOUND`, :data:`OFF_DIAG_BOUND`, :data:`CENTRE_BOUND`). Restarts from
several initial guesses; one that reports no convergence is not used, and if none converges
:class:`CLFConvergenceError` lists what each one did. ``J`` is only piecewise smooth (its gradient jumps
where a point crosses a switching surface of ``beta^l``), so a line-search stop at which no
steepest-descent step lowers ``J`` by more than :data:`LINE_SEARCH_ACCEPT` counts as converged.

Repeatability. The initial guesses are seeded (``random_state``), the restart kept is chosen with a
relative tie tolerance and then by restart index (:func:`choose_restart`), and the objective and the
parameters' matrices are computed by numpy's own loops, not BLAS (``wsaqf._mm``), so the objective is
the same to the bit under every OpenBLAS kernel. scipy's L-BFGS-B itself calls BLAS (``ddot``,
``daxpy`` on the parameter vector), whose kernels round differently (``OPENBLAS_CORETYPE=Haswell`` vs
``Sandybridge``): its path, and with it the optimum a restart reaches, can still fork from one CPU to
another. One machine repeats itself bit for bit (the vectors are far below OpenBLAS' threading
threshold, so the thread count plays no part); the band a re-train moves Table III within is measured by
``rds-gym reproduce retrain`` (retrain.md).
"""

from __future__ import annotations

import math
import time
import warnings
from typing import Any

import numpy as np
from scipy.optimize import minimize

from rds_gym import validation
from rds_gym.ds.wsaqf import EPS_PD, WSAQF, CLFFitReport, _mm, split_parameters, tril, wsaqf_from_parameters
from rds_gym.learner import stack_demos

__all__ = [
    "PAPER_N_COMPONENTS",
    "DEFAULT_W",
    "CLFFitReport",
    "CLFConvergenceError",
    "learn_wsaqf",
    "wsaqf_objective",
    "clf_training_data",
    "choose_restart",
    "RESTART_TIE",
]

PAPER_N_COMPONENTS = 3
"""``k``, the number of asymmetric terms of the paper's CLF (Table II)."""
DEFAULT_W = 1e-4
"""CLF-DM's reward weight for points along which ``V`` decreases (their ``w``)."""


def wsaqf_objective(
    theta: np.ndarray, Z: np.ndarray, V_dir: np.ndarray, n_components: int, w: float = DEFAULT_W
) -> tuple[float, np.ndarray]:
    """CLF-DM's objective and its analytic gradient w.r.t. ``theta`` (see module docs).

    Parameters
    ----------
    theta : parameter vector (:func:`wsaqf_parameter_count` entries).
    Z : ``(N, d)`` positions relative to the goal, in the CLF's (scaled) coordinates, none at 0.
    V_dir : ``(N, d)`` unit demonstrated velocities.
    n_components : ``k``.
    w : weight of the reward ``-w psi^2`` for points along which ``V`` decreases.

    Returns
    -------
    ``J`` and ``dJ/dtheta``.
    """
    N, d = Z.shape
    k = n_components
    L0, Ls, mu = split_parameters(theta, d, k)
    eye = EPS_PD * np.eye(d)
    P0 = _mm(L0, L0.T) + eye
    g = 2.0 * _mm(Z, P0)
    terms = []
    for L, mul in zip(Ls, mu, strict=True):
        P = _mm(L, L.T) + eye
        Pz = _mm(Z, P)
        h = np.einsum("ni,ni->n", Z, Pz) - np.einsum("ni,i->n", Pz, mul)
        q = 2.0 * Pz - np.einsum("ij,j->i", P, mul)  # grad_z of h = P (2 z - mu)
        on = h >= 0.0
        c2 = np.where(on, 2.0 * h, 0.0)
        g += c2[:, None] * q
        terms.append((L, P, mul, q, on, c2, h))
    gn = np.sqrt(np.einsum("ni,ni->n", g, g))
    psi = np.einsum("ni,ni->n", g, V_dir) / gn
    pos = psi > 0
    J = float(np.mean(np.where(pos, psi * psi, -w * psi * psi)))
    dc = np.where(pos, 2.0 * psi, -2.0 * w * psi) / N
    # dpsi/dg = v/|g| - psi g/|g|^2; e_n = dJ/dg_n
    E = dc[:, None] * (V_dir / gn[:, None] - psi[:, None] * g / (gn * gn)[:, None])
    G0 = 2.0 * _mm(E.T, Z)  # d/dP0 of sum_n e_n . (2 P0 z_n)
    dL0 = _mm(G0 + G0.T, L0)
    grads = [_lower_grad(dL0, L0)[1:]]
    dmus = []
    for L, P, mul, q, on, c2, _h in terms:
        eq = np.einsum("ni,ni->n", E, q)
        c1 = np.where(on, 2.0 * eq, 0.0)  # d/dh of sum 2 beta h (e.q)
        # d/dP (as a free matrix) of sum_n 2 beta h (e . P (2z - mu)), h = z^T P (z - mu)
        G = _mm((Z * c1[:, None]).T, Z - mul) + _mm((E * c2[:, None]).T, 2.0 * Z - mul)
        grads.append(_lower_grad(_mm(G + G.T, L), L))
        dmus.append(-np.einsum("ij,j->i", P, np.einsum("n,ni->i", c1, Z) + np.einsum("n,ni->i", c2, E)))
    return J, np.concatenate([*grads, *dmus]) if dmus else grads[0]


def _lower_grad(dL: np.ndarray, L: np.ndarray) -> np.ndarray:
    """Gradient w.r.t. the raw lower-triangular entries (diagonal through exp)."""
    rows, cols, diag = tril(L.shape[0])
    return np.where(diag, dL[rows, cols] * L[rows, cols], dL[rows, cols])


class CLFConvergenceError(RuntimeError):
    """No restart of the CLF optimisation converged (the message lists what each one did)."""


def clf_training_data(
    demos: Any, goal: np.ndarray | None = None, scale: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """CLF-DM's data: scaled positions ``Z``, unit velocities, the goal and the scale.

    Points at the goal or at rest carry no direction and are left out; ``scale`` defaults to the
    largest distance of a demonstrated point from the goal.
    """
    X, Xd, d = stack_demos(demos, None if goal is None else np.size(goal))
    goal_arr = np.zeros(d) if goal is None else validation.vector("goal", goal, d)
    rel = X - goal_arr
    dist = np.linalg.norm(rel, axis=1)
    if scale is None:
        scale = float(dist.max())
        if scale == 0.0:
            raise ValueError("cannot learn a CLF: every demonstrated point is at the goal")
    scale = validation.positive("scale", scale)
    speed = np.linalg.norm(Xd, axis=1)
    keep = (dist > 1e-9 * scale) & (speed > 1e-9 * max(float(speed.max()), 1e-300))
    if not np.any(keep):
        raise ValueError("cannot learn a CLF: no demonstrated point is both away from the goal and moving")
    return rel[keep] / scale, Xd[keep] / speed[keep, None], goal_arr, scale


def _initial_guesses(Z: np.ndarray, k: int, n: int, rng: np.random.Generator) -> list[np.ndarray]:
    d = Z.shape[1]
    m = d * (d + 1) // 2
    radius = np.linalg.norm(Z, axis=1)
    order = np.argsort(radius, kind="stable")
    guesses = []
    for r in range(n):
        if r == 0:
            # identities, centres at points spread over the data's distances from the goal
            chol = np.zeros((k, m))
            mu = Z[order[((np.arange(k) + 1) * len(order)) // (k + 1)]] if k else np.zeros((0, d))
            l0 = np.zeros(m - 1)
        else:
            chol = rng.normal(0.0, 0.5, size=(k, m))
            mu = Z[rng.integers(0, len(Z), size=k)] * rng.uniform(0.3, 1.2, size=(k, 1))
            l0 = rng.normal(0.0, 0.5, size=m - 1)
        guesses.append(np.concatenate([l0, chol.ravel(), np.asarray(mu).ravel()]))
    return guesses


def _bounds(d: int, k: int) -> list[tuple[float, float]]:
    rows, cols, _ = tril(d)
    tri = [
        (-LOG_DIAG_BOUND, LOG_DIAG_BOUND) if i == j else (-OFF_DIAG_BOUND, OFF_DIAG_BOUND)
        for i, j in zip(rows, cols, strict=True)
    ]
    return [*tri[1:], *(tri * k), *([(-CENTRE_BOUND, CENTRE_BOUND)] * (k * d))]


# The L-BFGS-B box (scaled coordinates, |z| <= 1 on the data). CLF-DM leaves the parameters free;
# unbounded, the optimiser once drove a P^l to ~4e8 with its centre ten data radii away: a C^1 but
# extremely stiff V (its switching lines all pass through the goal), which the box rules out.
LOG_DIAG_BOUND = 4.0  # diagonal of each Cholesky factor within exp(+-4)
OFF_DIAG_BOUND = 50.0
CENTRE_BOUND = 2.0  # centres mu^l within twice the data's largest distance from the goal


LINE_SEARCH_STATUS = 2
"""scipy's L-BFGS-B status for an abnormal stop ("ABNORMAL": the line search found no acceptable step)."""

LINE_SEARCH_ACCEPT = 1e-3
"""A line-search stop is a converged restart when no step along the projected steepest-descent direction
lowers ``J`` by more than this fraction of ``|J|`` (see :func:`_steepest_descent_gain`)."""


def _steepest_descent_gain(theta: np.ndarray, bounds: list[tuple[float, float]], args: tuple) -> float:
    """The largest relative decrease of ``J`` along the projected steepest-descent direction at ``theta``.

    ``J`` is continuous but only piecewise smooth in ``theta``: its gradient jumps wherever a
    demonstrated point crosses a switching surface ``h^l = 0`` of an asymmetric term (``beta^l`` turns
    on or off). L-BFGS-B's line search then stops "ABNORMAL" at such a kink although the gradient there
    is a one-sided one of size ~1/N, not a sign of a bad fit (on LASA's Multi_Models_3, OpenBLAS'
    Haswell kernels stop restart 0 so at J = 5.2e-4 where the best other restart reaches 1.2e-3). The
    test for first-order optimality at a kink is whether any descent is left: ``J`` is evaluated at
    steps ``t`` from 1e-12 to 1 (relative to the projected gradient, projected into the box) and the
    best relative decrease ``(J - J(theta + t d)) / max(|J|, w)`` returned. Restarts are ranked by ``J``
    and the restarts' values differ by tens of per cent, so a gain below :data:`LINE_SEARCH_ACCEPT`
    (0.1 %) changes neither which restart is kept nor the learned field noticeably.
    """
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    Z, V_dir, k, w = args
    J, grad = wsaqf_objective(theta, Z, V_dir, k, w)
    d = np.clip(theta - grad, lo, hi) - theta  # the projected gradient step
    if not np.any(d):
        return 0.0
    best = J
    for t in np.logspace(-12, 0, 25):
        best = min(best, wsaqf_objective(np.clip(theta + t * d, lo, hi), Z, V_dir, k, w)[0])
    return float(max(0.0, J - best) / max(abs(J), w, 1e-300))


RESTART_TIE = 1e-6
"""Restarts whose objectives lie within this fraction of ``max(|J_min|, w)`` of the lowest are tied, and
the first of them (lowest restart index) is kept (:func:`choose_restart`)."""


def choose_restart(objectives: list[float], usable: list[bool], w: float = DEFAULT_W) -> int | None:
    """The restart :func:`learn_wsaqf` keeps: the first usable one whose objective is within
    :data:`RESTART_TIE` × ``max(|J_min|, w)`` of the lowest usable objective ``J_min``.

    Picking the plain minimum would let the last bits of ``J`` decide between restarts that reach the
    same optimum (their values differ by rounding, and the rounding differs from one BLAS kernel to
    another); with the tolerance, such ties go to the lower restart index on every machine. ``None``
    when no restart is usable (not finite, or not flagged usable).
    """
    w = validation.non_negative("w", w)
    if len(objectives) != len(usable):
        raise ValueError(f"{len(objectives)} objectives but {len(usable)} usable flags")
    ok = [i for i, (J, u) in enumerate(zip(objectives, usable, strict=True)) if u and math.isfinite(J)]
    if not ok:
        return None
    low = min(objectives[i] for i in ok)
    tie = RESTART_TIE * max(abs(low), w, 1e-300)
    return next(i for i in ok if objectives[i] <= low + tie)


def learn_wsaqf(
    demos: Any,
    n_components: int = PAPER_N_COMPONENTS,
    goal: np.ndarray | None = None,
    *,
    w: float = DEFAULT_W,
    n_restarts: int = 3,
    random_state: int | None = 0,
    max_iter: int = 1000,
    strict: bool = True,
) -> WSAQF:
    """Learn a WSAQF CLF from demonstrations (CLF-DM's objective, L-BFGS-B, analytic gradient).

    Parameters
    ----------
    demos : a demonstration or a list of them (positions and velocities).
    n_components : ``k``, the number of asymmetric terms (paper: 3); 0 learns a quadratic ``V``.
    goal : the target (default the origin).
    w : the small reward weight of the objective (CLF-DM: 1e-4).
    n_restarts : optimisations from different initial guesses (the first deterministic); the lowest
        objective among those that converged is kept, near-ties (:data:`RESTART_TIE`) going to the
        lower restart index (:func:`choose_restart`).
    random_state : seed of the random initial guesses (``None``: fresh entropy, not repeatable).
    max_iter : L-BFGS-B iteration limit per restart (1000: on Multi_Models_2 a restart converges after
        504 iterations under the BLAS-free objective; a limit that close would make a restart's
        success hinge on rounding).
    strict : if no restart converges, raise :class:`CLFConvergenceError` (default); if false, warn
        and keep the best one (its ``fit_report_.converged`` is then false).

    Returns
    -------
    The learned :class:`WSAQF`, with ``fit_report_`` (:class:`CLFFitReport`).
    """
    k = validation.non_negative_int("n_components", n_components)
    w = validation.non_negative("w", w)
    n_restarts = validation.positive_int("n_restarts", n_restarts)
    max_iter = validation.positive_int("max_iter", max_iter)
    if random_state is not None:
        random_state = validation.non_negative_int("random_state", random_state)
    if not isinstance(strict, (bool, np.bool_)):
        raise TypeError(f"strict must be a bool, got {strict!r}")
    Z, V_dir, goal_arr, scale = clf_training_data(demos, goal)
    d = Z.shape[1]
    t0 = time.perf_counter()
    rng = np.random.default_rng(random_state)
    runs: list[dict] = []
    thetas: list[np.ndarray] = []
    bounds = _bounds(d, k)
    for r, theta0 in enumerate(_initial_guesses(Z, k, n_restarts, rng)):
        res = minimize(
            wsaqf_objective,
            theta0,
            args=(Z, V_dir, k, w),
            jac=True,
            method="L-BFGS-B",
            bounds=bounds,
            options={"maxiter": max_iter, "gtol": 1e-7, "ftol": 1e-12},
        )
        finite = bool(np.all(np.isfinite(res.x))) and math.isfinite(res.fun)
        ok = finite and bool(res.success)
        message = str(res.message)
        if finite and not res.success and res.status == LINE_SEARCH_STATUS:
            gain = _steepest_descent_gain(res.x, bounds, (Z, V_dir, k, w))
            ok = gain <= LINE_SEARCH_ACCEPT
            message += f" (line search; steepest descent gains {gain:.2g} of J: {'a kink' if ok else 'not'})"
        runs.append(
            {
                "restart": r,
                "objective": float(res.fun),
                "converged": ok,
                "iterations": int(res.nit),
                "message": message,
            }
        )
        thetas.append(np.asarray(res.x, dtype=float))
    chosen = choose_restart([r["objective"] for r in runs], [r["converged"] for r in runs], w)
    converged = chosen is not None
    if not converged:
        tried = "; ".join(
            f"restart {r['restart']}: J={r['objective']:.4g} after {r['iterations']} iterations "
            f"({r['message']})"
            for r in runs
        )
        text = (
            f"the CLF optimisation (k={k}, {len(Z)} points, L-BFGS-B, max_iter={max_iter}) did not "
            f"converge in any of {n_restarts} restarts: {tried}"
        )
        chosen = choose_restart([r["objective"] for r in runs], [True] * len(runs), w)
        if strict or chosen is None:
            raise CLFConvergenceError(text + "; try more restarts, a larger max_iter or another k")
        warnings.warn(text + "; keeping the best iterate", RuntimeWarning, stacklevel=2)
    assert chosen is not None
    clf = wsaqf_from_parameters(thetas[chosen], d, k, goal_arr, scale)
    g = clf._gradient(Z * scale + goal_arr)
    violation = float(np.mean(np.einsum("ni,ni->n", g, V_dir) > 0))
    clf.fit_report_ = CLFFitReport(
        objective=runs[chosen]["objective"],
        violation_fraction=violation,
        n_points=int(len(Z)),
        elapsed_s=time.perf_counter() - t0,
        restarts=runs,
        converged=converged,
        chosen=chosen,
    )
    return clf
