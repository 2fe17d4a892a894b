"""The CLF of CLF-DM (Khansari-Zadeh & Billard, RAS 2014): a *weighted sum of asymmetric quadratic
functions* (WSAQF) and its parametrisation by Cholesky factors::

    V(x) = x~^T P^0 x~ + sum_{l=1..k} beta^l(x~) (x~^T P^l (x~ - mu^l))^2,
    beta^l(x~) = 1 if x~^T P^l (x~ - mu^l) >= 0 else 0,        x~ = (x - goal) / scale.

``P^l = L_l L_l^T + EPS_PD I`` with lower-triangular ``L_l`` of log-parametrised diagonal, so ``P^l > 0``
holds by construction; ``L_0[0, 0] = 1`` is fixed because CLF-DM's objective is invariant to the scale of
``V``. Learning it from demonstrations: :mod:`rds_gym.ds.wsaqf_learning`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from rds_gym import persistence, validation

__all__ = [
    "WSAQF",
    "CLFFitReport",
    "EPS_PD",
    "wsaqf_parameter_count",
    "wsaqf_from_parameters",
    "split_parameters",
    "tril",
]


@dataclass
class CLFFitReport:
    """What :func:`learn_wsaqf` did: one entry per restart, the chosen one, the data's violations."""

    objective: float
    violation_fraction: float
    n_points: int
    elapsed_s: float
    restarts: list[dict] = field(default_factory=list)
    converged: bool = True
    chosen: int = 0
    """Index of the restart kept (into ``restarts``)."""

    def as_dict(self) -> dict:
        return {
            "objective": self.objective,
            "violation_fraction": self.violation_fraction,
            "n_points": self.n_points,
            "elapsed_s": self.elapsed_s,
            "restarts": self.restarts,
            "converged": self.converged,
            "chosen": self.chosen,
        }

    @classmethod
    def from_dict(cls, d: dict) -> CLFFitReport:
        return cls(**d)


def _mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a @ b`` by numpy's own loops (``np.einsum``, which calls no BLAS without ``optimize``).

    The CLF's matrices are ``(N, d) x (d, d)``; BLAS' kernels for them round differently from one CPU
    (``OPENBLAS_CORETYPE``) to another, and L-BFGS-B turns a last-bit difference in the objective into
    another local optimum. numpy's loops sum in one fixed order on every machine.
    """
    return np.einsum("ij,jk->ik", a, b)


def _check_pd(name: str, P: np.ndarray) -> None:
    if not np.allclose(P, P.T, rtol=1e-10, atol=1e-12 * max(1.0, float(np.abs(P).max()))):
        raise ValueError(f"{name} must be symmetric")
    try:
        np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        raise ValueError(f"{name} must be positive definite") from None


@persistence.register("WSAQF")
class WSAQF:
    """A weighted sum of asymmetric quadratic functions, the CLF of CLF-DM (see module docs).

    ``V(x) = z^T P^0 z + sum_l beta^l(z) (z^T P^l (z - mu^l))^2`` with ``z = (x - goal) / scale``.
    Positive definite and radially unbounded (``V >= z^T P^0 z``), ``C^1`` (each asymmetric term
    vanishes with its gradient where ``beta^l`` switches), and ``grad V != 0`` off the goal.

    Parameters
    ----------
    P0 : ``(d, d)`` symmetric positive definite.
    P : ``(k, d, d)`` symmetric positive definite matrices (``k = 0``: a quadratic ``V``).
    mu : ``(k, d)`` centres of the asymmetric terms (in ``z`` coordinates).
    goal : ``(d,)`` the minimum of ``V``.
    scale : positive length dividing ``x - goal`` (learning uses the data's largest distance from
        the goal, which keeps the optimisation well conditioned).
    """

    def __init__(
        self, P0: np.ndarray, P: np.ndarray, mu: np.ndarray, goal: np.ndarray, scale: float = 1.0
    ) -> None:
        goal_arr = validation.finite_array("goal", goal, ndim=1)
        d = goal_arr.size
        if d == 0:
            raise ValueError("goal must be a non-empty vector")
        P0_arr = validation.finite_array("P0", P0)
        if P0_arr.shape != (d, d):
            raise ValueError(f"P0 must have shape ({d}, {d}), got {P0_arr.shape}")
        _check_pd("P0", P0_arr)
        P_arr = validation.finite_array("P", P)
        if P_arr.size == 0:
            P_arr = np.zeros((0, d, d))
        if P_arr.ndim != 3 or P_arr.shape[1:] != (d, d):
            raise ValueError(f"P must have shape (k, {d}, {d}), got {P_arr.shape}")
        for i, Pl in enumerate(P_arr):
            _check_pd(f"P[{i}]", Pl)
        mu_arr = validation.finite_array("mu", mu)
        if mu_arr.size == 0:
            mu_arr = np.zeros((0, d))
        if mu_arr.shape != (P_arr.shape[0], d):
            raise ValueError(f"mu must have shape ({P_arr.shape[0]}, {d}), got {mu_arr.shape}")
        self._P0 = 0.5 * (P0_arr + P0_arr.T)
        self._P = 0.5 * (P_arr + np.transpose(P_arr, (0, 2, 1)))
        self._mu = mu_arr.copy()
        self._goal = goal_arr.copy()
        self.scale = validation.positive("scale", scale)
        self.fit_report_: CLFFitReport | None = None

    @classmethod
    def quadratic(cls, P0: np.ndarray, goal: np.ndarray, scale: float = 1.0) -> WSAQF:
        """``V = z^T P0 z`` (no asymmetric terms, ``k = 0``)."""
        d = np.size(goal)
        return cls(P0, np.zeros((0, d, d)), np.zeros((0, d)), goal, scale)

    @property
    def P0(self) -> np.ndarray:
        return self._P0.copy()

    @property
    def P(self) -> np.ndarray:
        return self._P.copy()

    @property
    def mu(self) -> np.ndarray:
        return self._mu.copy()

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    @property
    def dim(self) -> int:
        return int(self._goal.size)

    @property
    def n_components(self) -> int:
        return int(self._P.shape[0])

    def _value_grad_z(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        V = np.einsum("ni,ij,nj->n", z, self._P0, z)
        g = 2.0 * _mm(z, self._P0)
        for Pl, mul in zip(self._P, self._mu, strict=True):
            Pz = _mm(z, Pl)
            h = np.einsum("ni,ni->n", z, Pz) - np.einsum("ni,i->n", Pz, mul)
            on = h >= 0.0
            V += np.where(on, h * h, 0.0)
            g += np.where(on, 2.0 * h, 0.0)[:, None] * (2.0 * Pz - np.einsum("ij,j->i", Pl, mul))
        return V, g

    def value(self, x: np.ndarray) -> np.ndarray:
        """``V(x)``: ``(N,)`` for ``(N, d)`` points, a float for one ``(d,)`` point."""
        pts, single = validation.points(x, self.dim)
        V, _ = self._value_grad_z((pts - self._goal) / self.scale)
        return V[0] if single else V

    def gradient(self, x: np.ndarray) -> np.ndarray:
        """``grad_x V(x)``: ``(N, d)`` for ``(N, d)`` points, ``(d,)`` for one point."""
        pts, single = validation.points(x, self.dim)
        g = self._gradient(pts)
        return g[0] if single else g

    def _gradient(self, pts: np.ndarray) -> np.ndarray:
        _, g = self._value_grad_z((pts - self._goal) / self.scale)
        return g / self.scale

    __call__ = value

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        config: dict[str, Any] = {"scale": self.scale}
        if self.fit_report_ is not None:
            config["fit_report"] = self.fit_report_.as_dict()
        return config, {"P0": self._P0, "P": self._P, "mu": self._mu, "goal": self._goal}

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> WSAQF:
        clf = cls(arrays["P0"], arrays["P"], arrays["mu"], arrays["goal"], config["scale"])
        if "fit_report" in config:
            clf.fit_report_ = CLFFitReport.from_dict(config["fit_report"])
        return clf

    def __repr__(self) -> str:
        return f"WSAQF(k={self.n_components}, dim={self.dim}, scale={self.scale:g})"


def wsaqf_parameter_count(dim: int, n_components: int) -> int:
    """Length of the parameter vector of :func:`wsaqf_objective`: ``L_0`` (its ``[0, 0]`` fixed),
    ``k`` Cholesky factors and ``k`` centres."""
    m = dim * (dim + 1) // 2
    return (m - 1) + n_components * (m + dim)


@lru_cache(maxsize=16)
def tril(d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # cached: the objective runs thousands of times per fit
    rows, cols = np.tril_indices(d)
    return rows, cols, rows == cols


def _lower(raw: np.ndarray, d: int) -> np.ndarray:
    rows, cols, diag = tril(d)
    L = np.zeros((d, d))
    vals = np.array(raw, dtype=float)
    vals[diag] = np.exp(vals[diag])
    L[rows, cols] = vals
    return L


EPS_PD = 1e-6
"""``P^l = L_l L_l^T + EPS_PD I`` (scaled coordinates): strictly positive definite even when a
factor's log-diagonal runs off to -inf."""


def split_parameters(theta: np.ndarray, d: int, k: int) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    m = d * (d + 1) // 2
    L0 = _lower(np.concatenate([[0.0], theta[: m - 1]]), d)  # tril order starts at [0, 0]
    off = m - 1
    Ls = [_lower(theta[off + i * m : off + (i + 1) * m], d) for i in range(k)]
    mu = theta[off + k * m :].reshape(k, d)
    return L0, Ls, mu


def wsaqf_from_parameters(
    theta: np.ndarray, dim: int, n_components: int, goal: np.ndarray, scale: float = 1.0
) -> WSAQF:
    """The :class:`WSAQF` of a parameter vector (``P^l = L_l L_l^T``, log-diagonal ``L_l``)."""
    theta = validation.finite_array("theta", theta, ndim=1)
    n = wsaqf_parameter_count(dim, n_components)
    if theta.size != n:
        raise ValueError(f"theta must have {n} entries for dim={dim}, k={n_components}, got {theta.size}")
    L0, Ls, mu = split_parameters(theta, dim, n_components)
    eye = EPS_PD * np.eye(dim)
    P = np.stack([_mm(L, L.T) + eye for L in Ls]) if Ls else np.zeros((0, dim, dim))
    return WSAQF(_mm(L0, L0.T) + eye, P, mu, goal, scale)
