"""Learning SEDS (Khansari-Zadeh & Billard, IEEE T-RO 2011, Sec. V): the parametrisation that satisfies
the stability constraints by construction, the two objectives with their analytic gradients, and the EM
initial guess, and the optimisation itself (:func:`optimise`: EM, projection, L-BFGS-B, the best of the
restarts; :func:`model_arrays` maps its result back to the user's units), which
:meth:`rds_gym.ds.seds.SEDS.fit` runs (see :mod:`rds_gym.ds.seds`).

All in normalised units (positions relative to the goal over their RMS, velocities over theirs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import minimize  # type: ignore[import-untyped]

__all__ = [
    "Layout",
    "Optimised",
    "model_arrays",
    "optimise",
    "Unpacked",
    "unpack",
    "seds_objective",
    "fit_gmm",
    "initial_theta",
    "logsumexp",
    "LOG_2PI",
    "GMM_REG",
]

LOG_2PI = math.log(2.0 * math.pi)
LOGDIAG_BOUND = 20.0  # |log| of a Cholesky diagonal entry, normalised units: keeps exp() finite
GMM_REG = 1e-6  # added to EM covariances (normalised units), as scikit-learn's reg_covar


# --------------------------------------------------------------------------------------------------
# The parametrisation: a flat vector theta <-> mixture parameters that satisfy the constraints.
# --------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Layout:
    """Positions of each parameter group in the flat vector ``theta``."""

    K: int
    d: int
    velocity_noise: bool  # the likelihood objective also has Q_k's precision factor R_k

    @property
    def n_tri(self) -> int:
        return self.d * (self.d + 1) // 2

    @property
    def n_skew(self) -> int:
        return self.d * (self.d - 1) // 2

    @property
    def sizes(self) -> tuple[int, ...]:
        K, d = self.K, self.d
        s = (K, K * d, K * self.n_tri, K * self.n_tri, K * self.n_skew)
        return s + ((K * self.n_tri,) if self.velocity_noise else ())

    @property
    def size(self) -> int:
        return sum(self.sizes)

    def split(self, theta: np.ndarray) -> list[np.ndarray]:
        return np.split(theta, np.cumsum(self.sizes)[:-1])

    def tri(self) -> tuple[np.ndarray, np.ndarray]:
        return np.tril_indices(self.d)

    def diag_mask(self) -> np.ndarray:
        r, c = self.tri()
        return r == c

    def lower(self, flat: np.ndarray, log_diag: bool) -> np.ndarray:
        """``(K, n_tri)`` lower-triangle entries -> ``(K, d, d)`` (diagonal exponentiated if ``log_diag``)."""
        r, c = self.tri()
        vals = flat.reshape(self.K, self.n_tri)
        if log_diag:
            vals = np.where(self.diag_mask(), np.exp(vals), vals)
        out = np.zeros((self.K, self.d, self.d))
        out[:, r, c] = vals
        return out

    def strict_lower(self, flat: np.ndarray) -> np.ndarray:
        r, c = np.tril_indices(self.d, -1)
        out = np.zeros((self.K, self.d, self.d))
        out[:, r, c] = flat.reshape(self.K, self.n_skew)
        return out

    def bounds(self) -> list[tuple[float | None, float | None]]:
        """Only the log-diagonal entries are bounded (loosely, against overflow)."""
        free: tuple[float | None, float | None] = (None, None)
        logd: tuple[float | None, float | None] = (-LOGDIAG_BOUND, LOGDIAG_BOUND)
        tri = [logd if m else free for m in self.diag_mask()]
        out = [free] * (self.K + self.K * self.d) + tri * self.K
        out += [free] * (self.K * self.n_tri + self.K * self.n_skew)
        if self.velocity_noise:
            out += tri * self.K
        return out


def stable_matrices(L: np.ndarray, S: np.ndarray, eps: float) -> np.ndarray:
    """``A_k = -(L_k L_k^T + eps I) + (S_k - S_k^T)``: every ``A_k + A_k^T <= -2 eps I``."""
    d = L.shape[-1]
    return -(L @ np.swapaxes(L, 1, 2) + eps * np.eye(d)) + (S - np.swapaxes(S, 1, 2))


@dataclass
class Unpacked:
    log_pi: np.ndarray  # (K,)
    mu: np.ndarray  # (K, d)
    P: np.ndarray  # (K, d, d) lower: Sigma^{-1} = P P^T
    L: np.ndarray  # (K, d, d) lower
    A: np.ndarray  # (K, d, d)
    R: np.ndarray | None  # (K, d, d) lower: Q^{-1} = R R^T (likelihood only)
    logdet_P: np.ndarray  # (K,) sum log diag P
    logdet_R: np.ndarray | None


def unpack(theta: np.ndarray, lay: Layout, eps: float) -> Unpacked:
    parts = lay.split(theta)
    alpha, mu, p, lt, st = parts[:5]
    log_pi = alpha - logsumexp(alpha)
    mask = lay.diag_mask()
    P = lay.lower(p, log_diag=True)
    L = lay.lower(lt, log_diag=False)
    A = stable_matrices(L, lay.strict_lower(st), eps)
    R = lay.lower(parts[5], log_diag=True) if lay.velocity_noise else None
    logdet_R = parts[5].reshape(lay.K, lay.n_tri)[:, mask].sum(1) if lay.velocity_noise else None
    return Unpacked(
        log_pi=log_pi,
        mu=mu.reshape(lay.K, lay.d),
        P=P,
        L=L,
        A=A,
        R=R,
        logdet_P=p.reshape(lay.K, lay.n_tri)[:, mask].sum(1),
        logdet_R=logdet_R,
    )


def logsumexp(a: np.ndarray, axis: int | None = None) -> np.ndarray:
    m = np.max(a, axis=axis, keepdims=True)
    out = m + np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True))
    return np.squeeze(out, axis=axis) if axis is not None else out.reshape(())


def seds_objective(
    theta: np.ndarray, lay: Layout, z: np.ndarray, v: np.ndarray, objective: str, eps: float
) -> tuple[float, np.ndarray]:
    """The objective ``J(theta)`` in normalised units and its exact gradient.

    ``z`` are positions relative to the goal, ``v`` velocities (both normalised), ``(N, d)``.
    The gradient runs through ``g_kn = dJ / d ell_kn``, ``ell_kn`` the log joint weight of
    component ``k`` at point ``n``; every parameter group's gradient follows from ``g`` by the
    chain rule (derivations in the comments).
    """
    p = unpack(theta, lay, eps)
    N, d = z.shape
    e = z[:, None, :] - p.mu[None]  # (N, K, d)
    u = np.einsum("nki,kij->nkj", e, p.P)  # P^T e: Mahalanobis = |u|^2
    log_nx = -0.5 * np.sum(u * u, axis=2) + p.logdet_P - 0.5 * d * LOG_2PI  # (N, K)
    y = np.einsum("kij,nj->nki", p.A, z)  # each expert's velocity A_k z_n
    if objective == "mse":
        ell = p.log_pi + log_nx
        h = np.exp(ell - logsumexp(ell, axis=1)[:, None])  # responsibilities h_k(x_n)
        f = np.einsum("nk,nki->ni", h, y)
        r = f - v
        J = 0.5 * float(np.sum(r * r)) / N
        # dJ/dA_k = 1/N sum_n h_kn r_n z_n^T; d f_n / d ell_kn = h_kn (y_kn - f_n)
        gA = np.einsum("nk,ni,nj->kij", h, r, z) / N
        g = h * np.einsum("ni,nki->nk", r, y - f[:, None, :]) / N
        gR = None
    else:
        assert p.R is not None and p.logdet_R is not None
        w = v[:, None, :] - y  # velocity residual of each expert
        q = np.einsum("nki,kij->nkj", w, p.R)
        log_nv = -0.5 * np.sum(q * q, axis=2) + p.logdet_R - 0.5 * d * LOG_2PI
        ell = p.log_pi + log_nx + log_nv
        lse = logsumexp(ell, axis=1)
        J = -float(np.mean(lse))
        g = -np.exp(ell - lse[:, None]) / N  # minus the posteriors gamma_kn, over N
        # d log N(v | A z, Q) / dA = Q^{-1} w z^T = (R q) z^T;  d/dR = -w q^T (+1/R_ii on the diagonal)
        Rq = np.einsum("kij,nkj->nki", p.R, q)
        gA = np.einsum("nk,nki,nj->kij", g, Rq, z)
        gR = -np.einsum("nk,nki,nkj->kij", g, w, q)
    G = g.sum(axis=0)  # dJ / d log pi_k
    # softmax: d log pi_k / d alpha_j = delta_kj - pi_j
    g_alpha = G - np.exp(p.log_pi) * G.sum()
    # d log N(z | mu, Sigma) / d mu = Sigma^{-1} e = P u;  / dP = -e u^T (+1/P_ii on the diagonal)
    g_mu = np.einsum("kij,kj->ki", p.P, np.einsum("nk,nkj->kj", g, u))
    gP = -np.einsum("nk,nki,nkj->kij", g, e, u)
    # A = -(L L^T + eps I) + (S - S^T): dJ/dL = -(G_A + G_A^T) L, dJ/dS_ij = G_A_ij - G_A_ji
    gsym = gA + np.swapaxes(gA, 1, 2)
    gL = -gsym @ p.L
    gS = gA - np.swapaxes(gA, 1, 2)
    r_, c_ = lay.tri()
    mask = lay.diag_mask()

    def log_diag_grad(gM: np.ndarray, M: np.ndarray) -> np.ndarray:
        # chain rule through M_ii = exp(theta_i), plus the log-determinant's +1 per component
        vals = gM[:, r_, c_]
        vals[:, mask] = vals[:, mask] * M[:, r_[mask], c_[mask]] + G[:, None]
        return vals.reshape(-1)

    sr, sc = np.tril_indices(d, -1)
    grads = [
        g_alpha,
        g_mu.reshape(-1),
        log_diag_grad(gP, p.P),
        gL[:, r_, c_].reshape(-1),
        gS[:, sr, sc].reshape(-1),
    ]
    if gR is not None:
        assert p.R is not None
        grads.append(log_diag_grad(gR, p.R))
    return J, np.concatenate(grads)


# --------------------------------------------------------------------------------------------------
# Initial guess: EM for a GMM over [x; xdot] (k-means++ seeding), projected onto the constraints.
# --------------------------------------------------------------------------------------------------
def kmeans(X: np.ndarray, K: int, rng: np.random.Generator, n_iter: int = 30) -> np.ndarray:
    """Hard labels from k-means++ seeding and a few Lloyd iterations."""
    N = X.shape[0]
    centers = np.empty((K, X.shape[1]))
    centers[0] = X[rng.integers(N)]
    d2 = np.sum((X - centers[0]) ** 2, axis=1)
    for k in range(1, K):
        total = d2.sum()
        idx = int(rng.choice(N, p=d2 / total)) if total > 0 else int(rng.integers(N))
        centers[k] = X[idx]
        d2 = np.minimum(d2, np.sum((X - centers[k]) ** 2, axis=1))
    labels = np.zeros(N, dtype=int)
    for _ in range(n_iter):
        dist = np.sum((X[:, None, :] - centers[None]) ** 2, axis=2)
        new = np.argmin(dist, axis=1)
        for k in range(K):
            members = X[new == k]
            if len(members):
                centers[k] = members.mean(axis=0)
        if np.array_equal(new, labels):
            break
        labels = new
    return labels


def gaussian_log_density(X: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """``(N, K)`` log N(X_n | means_k, covs_k)."""
    C = np.linalg.cholesky(covs)
    sol = np.einsum("kij,nkj->nki", np.linalg.inv(C), X[:, None, :] - means[None])  # C^{-1} (x - mu)
    logdet = 2.0 * np.sum(np.log(np.diagonal(C, axis1=1, axis2=2)), axis=1)
    return -0.5 * (np.sum(sol * sol, axis=2) + logdet + X.shape[1] * LOG_2PI)


def fit_gmm(
    X: np.ndarray, K: int, rng: np.random.Generator, max_iter: int = 200, tol: float = 1e-6
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """EM for a full-covariance GMM; returns ``(weights (K,), means (K, D), covariances (K, D, D))``."""
    N, D = X.shape
    resp = np.zeros((N, K))
    resp[np.arange(N), kmeans(X, K, rng)] = 1.0
    prev = -np.inf
    weights = means = covs = np.empty(0)
    for _ in range(max_iter):
        Nk = resp.sum(axis=0) + 10 * np.finfo(float).eps
        weights = Nk / Nk.sum()
        means = (resp.T @ X) / Nk[:, None]
        diff = X[:, None, :] - means[None]
        covs = np.einsum("nk,nki,nkj->kij", resp, diff, diff) / Nk[:, None, None] + GMM_REG * np.eye(D)
        log_w = np.log(weights) + gaussian_log_density(X, means, covs)
        lse = logsumexp(log_w, axis=1)
        resp = np.exp(log_w - lse[:, None])
        ll = float(np.mean(lse))
        if abs(ll - prev) < tol:
            break
        prev = ll
    return weights, means, covs


def initial_theta(
    weights: np.ndarray, means: np.ndarray, covs: np.ndarray, lay: Layout, eps: float
) -> np.ndarray:
    """Flat parameters from a joint GMM over normalised ``[z; v]``, each regression matrix projected.

    ``A_k^0 = Sigma_k^{vz} (Sigma_k^z)^{-1}`` keeps its skew part; the eigenvalues of its symmetric
    part are clipped to ``<= -2 eps`` (the nearest such matrix in the Frobenius norm), which gives
    ``L_k L_k^T = -sym - eps I >= eps I`` for a Cholesky factor.
    """
    d = lay.d
    r, c = lay.tri()
    mask = lay.diag_mask()
    sr, sc = np.tril_indices(d, -1)
    p_flat, l_flat, s_flat, r_flat = [], [], [], []
    for k in range(lay.K):
        Sx = covs[k, :d, :d]
        Svx = covs[k, d:, :d]
        A0 = np.linalg.solve(Sx.T, Svx.T).T
        sym = 0.5 * (A0 + A0.T)
        lam, U = np.linalg.eigh(sym)
        sym_c = (U * np.minimum(lam, -2.0 * eps)) @ U.T
        L = np.linalg.cholesky(-sym_c - eps * np.eye(d))
        skew = 0.5 * (A0 - A0.T)
        P = np.linalg.cholesky(np.linalg.inv(Sx))
        pv = P[r, c].copy()
        pv[mask] = np.log(pv[mask])
        p_flat.append(pv)
        l_flat.append(L[r, c])
        s_flat.append(skew[sr, sc])
        if lay.velocity_noise:
            Q = covs[k, d:, d:] - Svx @ np.linalg.solve(Sx, Svx.T)
            Q = 0.5 * (Q + Q.T) + GMM_REG * np.eye(d)
            Rm = np.linalg.cholesky(np.linalg.inv(Q))
            rv = Rm[r, c].copy()
            rv[mask] = np.log(rv[mask])
            r_flat.append(rv)
    parts = [np.log(weights), means[:, :d].reshape(-1), np.concatenate(p_flat)]
    parts += [np.concatenate(l_flat), np.concatenate(s_flat) if s_flat else np.empty(0)]
    if lay.velocity_noise:
        parts.append(np.concatenate(r_flat))
    theta = np.concatenate(parts)
    lo, hi = (
        np.array([np.nan if b is None else b for b in col], dtype=float)
        for col in zip(*lay.bounds(), strict=True)
    )
    return np.clip(theta, np.where(np.isnan(lo), -np.inf, lo), np.where(np.isnan(hi), np.inf, hi))


# -- the optimisation ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Optimised:
    """The outcome of :func:`optimise`: the best restart's normalised parameters ``theta``, its start
    ``theta0``, their objectives and the optimiser's report, and what maps them back to the user's
    units (:func:`model_arrays`): the layout, the margin, the goal, the scales and the normalised data."""

    theta: np.ndarray
    theta0: np.ndarray
    objective: float
    initial_objective: float
    n_iter: int
    converged: bool
    message: str
    lay: Layout
    eps: float
    goal: np.ndarray
    s_x: float
    s_v: float
    z: np.ndarray
    v: np.ndarray


def optimise(
    X: np.ndarray,
    V: np.ndarray,
    *,
    n_components: int,
    objective: str,
    goal: np.ndarray | None,
    n_restarts: int,
    max_iter: int,
    tol: float,
    stability_margin: float,
    random_state: int | None,
) -> Optimised:
    """Fit SEDS's parameters to positions ``X`` and velocities ``V`` (checked parameters of
    :class:`~rds_gym.ds.seds.SEDS`): in normalised units, ``n_restarts`` times EM over ``[z; v]``
    (seeded from ``random_state``), projection onto the stability constraints, L-BFGS-B on the
    objective; the restart with the lowest objective. ``RuntimeError`` if every restart ended with
    a non-finite objective."""
    N, d = X.shape
    K = n_components
    if N < 2 * K:
        raise ValueError(
            f"n_components={K} needs at least {2 * K} samples (two per component), "
            f"the demonstrations have {N}"
        )
    goal = np.zeros(d) if goal is None else goal
    if goal.shape != (d,):
        raise ValueError(f"goal must have shape ({d},) like the demonstrations, got {goal.shape}")
    s_x = float(np.sqrt(np.mean((X - goal) ** 2)))
    s_v = float(np.sqrt(np.mean(V**2)))
    if not (s_x > 0 and s_v > 0):
        raise ValueError("the demonstrations do not move (all positions at the goal or all velocities zero)")
    z, v = (X - goal) / s_x, V / s_v
    eps = stability_margin
    lay = Layout(K, d, velocity_noise=objective == "likelihood")
    seeds = np.random.SeedSequence(random_state).spawn(n_restarts)
    best: tuple[float, Any, np.ndarray, float] | None = None
    for seed in seeds:
        rng = np.random.default_rng(seed)
        weights, means, covs = fit_gmm(np.hstack([z, v]), K, rng)
        theta0 = initial_theta(weights, means, covs, lay, eps)
        J0, _ = seds_objective(theta0, lay, z, v, objective, eps)
        res = minimize(
            seds_objective,
            theta0,
            args=(lay, z, v, objective, eps),
            jac=True,
            method="L-BFGS-B",
            bounds=lay.bounds(),
            options={"maxiter": max_iter, "ftol": tol, "gtol": tol},
        )
        if not (np.isfinite(res.fun) and np.all(np.isfinite(res.x))):
            continue
        if best is None or res.fun < best[0]:
            best = (float(res.fun), res, theta0, J0)
    if best is None:
        raise RuntimeError(
            f"SEDS optimisation failed: every one of the {n_restarts} restarts gave a non-finite "
            "objective; check the demonstrations' scale"
        )
    J, res, theta0, J0 = best
    return Optimised(
        theta=res.x, theta0=theta0, objective=J, initial_objective=float(J0), n_iter=int(res.nit),
        converged=bool(res.success), message=str(res.message), lay=lay, eps=eps, goal=goal, s_x=s_x,
        s_v=s_v, z=z, v=v,
    )  # fmt: skip


def model_arrays(theta: np.ndarray, fit: Optimised) -> dict[str, np.ndarray]:
    """The model of normalised parameters ``theta`` (of ``fit``'s layout) in the user's units: the
    arguments ``priors``, ``means``, ``covariances``, ``A``, ``velocity_covariances`` of a SEDS model."""
    p = unpack(theta, fit.lay, fit.eps)
    d, z, v, s_x, s_v = fit.lay.d, fit.z, fit.v, fit.s_x, fit.s_v
    # Sigma = (P P^T)^{-1}, from the triangular inverse (no explicit inverse of P P^T)
    Pinv = np.linalg.inv(p.P)
    cov_n = np.swapaxes(Pinv, 1, 2) @ Pinv
    if p.R is not None:
        Rinv = np.linalg.inv(p.R)
        Q_n = np.swapaxes(Rinv, 1, 2) @ Rinv
    else:
        # responsibility-weighted residual covariance of the fitted (MSE) model
        e = z[:, None, :] - p.mu[None]
        u = np.einsum("nki,kij->nkj", e, p.P)
        ell = p.log_pi - 0.5 * np.sum(u * u, axis=2) + p.logdet_P
        h = np.exp(ell - logsumexp(ell, axis=1)[:, None])
        y = np.einsum("kij,nj->nki", p.A, z)
        w = v[:, None, :] - y
        Q_n = np.einsum("nk,nki,nkj->kij", h, w, w) / (h.sum(0)[:, None, None] + 1e-12)
        Q_n = Q_n + GMM_REG * np.eye(d)
    return {
        "priors": np.exp(p.log_pi),
        "means": fit.goal + s_x * p.mu,
        "covariances": s_x**2 * cov_n,
        "A": (s_v / s_x) * p.A,
        "velocity_covariances": s_v**2 * Q_n,
    }
