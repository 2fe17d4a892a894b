"""SEDS, the Stable Estimator of Dynamical Systems (Khansari-Zadeh & Billard, IEEE T-RO 2011).

The DS is Gaussian mixture regression with linear experts that share one equilibrium::

    xdot = f(x) = sum_k h_k(x) (A_k x + b_k),     b_k = -A_k x*,
    h_k(x) = pi_k N(x | mu_k, Sigma_k) / sum_j pi_j N(x | mu_j, Sigma_j).

If every ``A_k + A_k^T`` is negative definite, ``V(x) = |x - x*|^2`` is a Lyapunov function:
``dV/dt = sum_k h_k(x) (x - x*)^T (A_k + A_k^T) (x - x*) < 0`` for ``x != x*`` (the ``h_k`` are
positive and sum to one), so the goal ``x*`` is globally asymptotically stable (paper Sec. IV).

Learning (paper Sec. V) fits the mixture's parameters to demonstrations ``{x_n, xdot_n}`` under
those constraints. Here the constraints hold *by construction* of the parametrisation, so an
unconstrained quasi-Newton method (scipy's L-BFGS-B, analytic gradient) can be used:

* ``A_k = -(L_k L_k^T + eps I) + (S_k - S_k^T)``: symmetric part ``<= -eps I``, any skew part;
* priors ``pi = softmax(alpha)``; position covariances through the lower Cholesky factor ``P_k`` of
  the precision ``Sigma_k^{-1} = P_k P_k^T`` (log-diagonal); means free;
* for the likelihood objective also the conditional velocity covariance ``Q_k`` (precision factor).

Objectives (``objective=``):

* ``"mse"`` (default, the SEDS toolbox's default): ``J = 1/(2N) sum_n |f(x_n) - xdot_n|^2``;
* ``"likelihood"``: ``J = -1/N sum_n log sum_k pi_k N(x_n | mu_k, Sigma_k) N(xdot_n | A_k x_n + b_k, Q_k)``,
  the joint GMM over ``[x; xdot]`` whose cross-covariance is ``A_k Sigma_k`` and velocity mean
  ``A_k mu_k + b_k`` (the paper's constrained likelihood, written as marginal times conditional).

The initial guess is a GMM over ``[x; xdot]`` fitted by EM (k-means++ seeding), each regression
matrix ``Sigma_k^{xdot x} Sigma_k^{-1}`` projected onto the constraint set (its symmetric part's
eigenvalues clipped to ``<= -2 eps``). The optimiser runs in normalised units (positions relative to
the goal over their RMS, velocities over theirs: a scalar scaling each, so the constraints are the
same in both unit systems); the fitted model works in the user's units.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.ds.seds_learning import LOG_2PI, Optimised, logsumexp, model_arrays, optimise
from rds_gym.gp import NotFittedError

__all__ = ["SEDS", "SEDSConvergenceWarning", "OBJECTIVES", "NotFittedError"]

OBJECTIVES: tuple[str, ...] = ("mse", "likelihood")
"""Learning objectives of :class:`SEDS` (paper Sec. V): velocity mean-square error, or likelihood."""

_PARAMS = (
    "n_components",
    "objective",
    "goal",
    "n_restarts",
    "max_iter",
    "tol",
    "stability_margin",
    "random_state",
)


class SEDSConvergenceWarning(UserWarning):
    """The L-BFGS-B optimisation of :meth:`SEDS.fit` stopped before meeting its tolerance."""


# --------------------------------------------------------------------------------------------------
# The model
# --------------------------------------------------------------------------------------------------
@persistence.register("SEDS")
class SEDS:
    """A globally asymptotically stable DS ``xdot = sum_k h_k(x) A_k (x - x*)`` learned by SEDS.

    Parameters
    ----------
    n_components : number ``K`` of Gaussian components (default 6). A LASA shape has up to about
        three bends, each needing a few linear regions, and the SEDS toolbox's demos use 5-6
        components for such 2-D motions. Beyond that the quadratic-Lyapunov constraint, not ``K``,
        limits the fit: on the 26 LASA shapes (Table I protocol) the median training V_rmse was
        8.8 / 7.4 / 7.4 mm/s for K = 4 / 6 / 8, the SEA no better with more components.
    objective : ``"mse"`` (default, the toolbox's default: typically the more accurate velocities) or
        ``"likelihood"`` (see the module docs).
    goal : the equilibrium ``x*``; default the origin (SEDS works in the target's frame, and every
        LASA demonstration ends there). The demonstrations are not required to reach it.
    n_restarts : independent initialisations (EM seeds), the best final objective is kept (default 3).
    max_iter : L-BFGS-B iterations per restart (default 1000).
    tol : L-BFGS-B's ``ftol`` and ``gtol`` in normalised units (default 1e-5). The normalised MSE of
        the zero field is ``d / 2``: the optimiser stops once an iteration gains less than ~1e-5 of
        the data's velocity variance. (Which local optimum is reached, and so one shape's SEA, can
        move by 10-20 % with this or any other setting; the 26-shape statistics hardly do.)
    stability_margin : ``eps`` in ``A_k + A_k^T <= -2 eps I`` in normalised units, i.e.
        ``-2 eps (s_v / s_x) I`` in the user's units, ``s_x`` / ``s_v`` the RMS position (about the
        goal) / velocity of the data. Then ``|x - x*|`` shrinks at least as ``exp(-eps (s_v / s_x) t)``
        from anywhere: default 0.1, the slowest admissible contraction a tenth of the data's own
        rate ``s_v / s_x``. A margin near 0 is allowed by the theory, but the optimiser pushes
        components onto the constraint, where they then barely contract: with 1e-3, LASA
        reproductions (Table I protocol) were, depending on the local optimum reached, still
        0.3-12 mm from the goal after ten demonstration durations.
    random_state : seed (int) or ``None``; the fit is deterministic for an int.

    Attributes
    ----------
    priors_ : ``(K,)`` mixture priors ``pi_k``.
    means_ : ``(K, d)`` position means ``mu_k``.
    covariances_ : ``(K, d, d)`` position covariances ``Sigma_k``.
    A_ : ``(K, d, d)`` the experts' matrices; ``b_`` ``(K, d)`` = ``-A_k x*``.
    velocity_covariances_ : ``(K, d, d)`` conditional velocity covariances ``Q_k`` (for the
        likelihood objective the fitted ones; for ``"mse"`` the responsibility-weighted covariance of
        the fitted model's residuals), used by :meth:`to_gmm` only.
    objective_value_, initial_objective_value_ : the objective (normalised units) after / before the
        optimisation of the kept restart.
    n_iter_ : L-BFGS-B iterations of the kept restart; ``converged_`` whether it met ``tol``.
    position_scale_, velocity_scale_ : the normalisation ``s_x``, ``s_v``.
    initial_model_ : the (stable) SEDS the kept restart started from, for diagnostics; not saved.
    """

    def __init__(
        self,
        n_components: int = 6,
        objective: str = "mse",
        goal: np.ndarray | None = None,
        n_restarts: int = 3,
        max_iter: int = 1000,
        tol: float = 1e-5,
        stability_margin: float = 0.1,
        random_state: int | None = 0,
    ) -> None:
        self.n_components = n_components
        self.objective = objective
        self._goal_param = goal  # ``goal`` itself is the fitted equilibrium (DynamicalSystem protocol)
        self.n_restarts = n_restarts
        self.max_iter = max_iter
        self.tol = tol
        self.stability_margin = stability_margin
        self.random_state = random_state
        self._fitted = False
        self.initial_model_: SEDS | None = None

    # ------------------------------------------------------------------------------ parameters
    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The constructor parameters (scikit-learn style)."""
        params = {k: getattr(self, k) for k in _PARAMS if k != "goal"}
        params["goal"] = self._goal_param
        return {k: params[k] for k in _PARAMS}

    def set_params(self, **params: Any) -> SEDS:
        """Set constructor parameters; they are validated, and take effect, at the next :meth:`fit`."""
        for key, value in params.items():
            if key not in _PARAMS:
                raise ValueError(f"invalid parameter {key!r} for SEDS; valid: {list(_PARAMS)}")
            if key == "goal":
                self._goal_param = value
            else:
                setattr(self, key, value)
        return self

    def _checked_params(self) -> dict[str, Any]:
        rs = self.random_state
        if rs is not None:
            rs = validation.non_negative_int("random_state", rs)
        goal = self._goal_param
        if goal is not None:
            goal = validation.finite_array("goal", goal, ndim=1)
            if goal.size == 0:
                raise ValueError("goal must be a non-empty vector")
        return {
            "n_components": validation.positive_int("n_components", self.n_components),
            "objective": validation.choice("objective", self.objective, OBJECTIVES),
            "goal": goal,
            "n_restarts": validation.positive_int("n_restarts", self.n_restarts),
            "max_iter": validation.positive_int("max_iter", self.max_iter),
            "tol": validation.positive("tol", self.tol),
            "stability_margin": validation.positive("stability_margin", self.stability_margin),
            "random_state": rs,
        }

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items() if k != "goal")
        goal = self._goal_param
        goal_s = "None" if goal is None else repr(np.asarray(goal, dtype=float).tolist())
        return f"SEDS({args}, goal={goal_s})"

    # ------------------------------------------------------------------------------ learning
    def fit(self, demonstrations: Any) -> SEDS:
        """Learn the DS from one demonstration or a list of them (each with ``pos``, ``vel`` ``(T, d)``).

        Runs ``n_restarts`` times: EM over ``[x; xdot]`` (seeded from ``random_state``), projection
        onto the stability constraints, L-BFGS-B on the objective; keeps the restart with the lowest
        objective. Warns with :class:`SEDSConvergenceWarning` if that restart stopped before meeting
        ``tol`` (``max_iter`` reached, or the line search failed): the model is still globally stable,
        but may fit the data less well than it could. Raises ``RuntimeError`` if every restart
        ended with a non-finite objective.
        """
        prm = self._checked_params()
        X, V = _demo_arrays(demonstrations)
        res = optimise(X, V, **prm)
        if not res.converged:
            warnings.warn(
                f"SEDS: L-BFGS-B stopped before convergence on the best of {prm['n_restarts']} restart(s) "
                f"(max_iter={prm['max_iter']}, tol={prm['tol']:g}): best objective {res.objective:.4g} "
                f"(from {res.initial_objective:.4g}) after {res.n_iter} iterations, stopped with "
                f"{res.message!r}. The model is globally stable but may fit the demonstrations poorly; "
                "increase max_iter or n_restarts.",
                SEDSConvergenceWarning,
                stacklevel=2,
            )
        self._set_from_theta(res.theta, res)
        self.initial_model_ = SEDS(**self.get_params())
        self.initial_model_._set_from_theta(res.theta0, res)
        self.initial_model_.initial_model_ = None
        self.objective_value_ = res.objective
        self.initial_objective_value_ = res.initial_objective
        self.n_iter_ = res.n_iter
        self.converged_ = res.converged
        return self

    def _set_from_theta(self, theta: np.ndarray, fit: Optimised) -> None:
        """Store the model of normalised parameters ``theta`` (of ``fit``'s layout) in the user's units."""
        self._set_model(**model_arrays(theta, fit), goal=fit.goal, check_stability=True)
        self.position_scale_ = fit.s_x
        self.velocity_scale_ = fit.s_v

    def _set_model(
        self,
        priors: np.ndarray,
        means: np.ndarray,
        covariances: np.ndarray,
        A: np.ndarray,
        velocity_covariances: np.ndarray,
        goal: np.ndarray,
        check_stability: bool,
    ) -> None:
        """Validate and store a model in the user's units (shared by fit, from_gmm and from_state)."""
        priors = validation.finite_array("priors", priors, ndim=1)
        K = priors.size
        if K == 0:
            raise ValueError("a SEDS model needs at least one component")
        goal = validation.finite_array("goal", goal, ndim=1)
        d = goal.size
        if d == 0:
            raise ValueError("goal must be a non-empty vector")
        means = validation.finite_array("means", means, ndim=2)
        covariances = validation.finite_array("covariances", covariances, ndim=3)
        A = validation.finite_array("A", A, ndim=3)
        velocity_covariances = validation.finite_array("velocity_covariances", velocity_covariances, ndim=3)
        for name, arr, shape in (
            ("means", means, (K, d)),
            ("covariances", covariances, (K, d, d)),
            ("A", A, (K, d, d)),
            ("velocity_covariances", velocity_covariances, (K, d, d)),
        ):
            if arr.shape != shape:
                raise ValueError(
                    f"{name} must have shape {shape} for {K} components in {d}-D, got {arr.shape}"
                )
        if np.any(priors <= 0) or abs(priors.sum() - 1.0) > 1e-6:
            raise ValueError(f"priors must be positive and sum to 1, got {priors.tolist()}")
        chol = _cholesky_or_raise("covariances", covariances)
        _cholesky_or_raise("velocity_covariances", velocity_covariances)
        if check_stability:
            sym_max = np.linalg.eigvalsh(A + np.swapaxes(A, 1, 2)).max(axis=1)
            bad = np.nonzero(~(sym_max < 0))[0]
            if bad.size:
                k = int(bad[0])
                raise ValueError(
                    f"component {k} violates the SEDS stability condition: A_{k} + A_{k}^T must be negative "
                    f"definite, its largest eigenvalue is {sym_max[k]:.6g} (pass check_stability=False to "
                    "import it anyway, without the global-stability guarantee)"
                )
        self.priors_ = priors / priors.sum()
        self.means_ = means.copy()
        self.covariances_ = covariances.copy()
        self.A_ = A.copy()
        self.velocity_covariances_ = velocity_covariances.copy()
        self._goal = goal.copy()
        self.b_ = -np.einsum("kij,j->ki", A, goal)
        self.stability_checked_ = bool(check_stability)
        # evaluation cache: Mahalanobis |C_k^{-1}(x - mu_k)|^2 with Sigma_k = C_k C_k^T
        self._Cinv = np.linalg.inv(chol)
        self._log_norm = (
            np.log(self.priors_)
            - np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)
            - 0.5 * d * LOG_2PI
        )
        self._fitted = True

    # ------------------------------------------------------------------------------ the DS
    def _check_fitted(self) -> None:
        if not self._fitted:
            raise NotFittedError(
                "This SEDS is not fitted yet; call fit(demonstrations) or use SEDS.from_gmm(...)"
            )

    @property
    def goal(self) -> np.ndarray:
        """The equilibrium ``x*`` ``(d,)``."""
        self._check_fitted()
        return self._goal.copy()

    @property
    def dim(self) -> int:
        self._check_fitted()
        return int(self._goal.size)

    @property
    def n_components_(self) -> int:
        self._check_fitted()
        return int(self.priors_.size)

    def responsibilities(self, x: np.ndarray) -> np.ndarray:
        """``h_k(x)``: ``(N, K)`` for ``(N, d)`` positions, ``(K,)`` for one ``(d,)`` position."""
        self._check_fitted()
        pts, single = validation.points(x, self.dim)
        h = self._responsibilities(pts)[0]
        return h[0] if single else h

    def _responsibilities(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        e = pts[:, None, :] - self.means_[None]
        sol = np.einsum("kij,nkj->nki", self._Cinv, e)  # C_k^{-1} e
        ell = self._log_norm - 0.5 * np.sum(sol * sol, axis=2)
        h = np.exp(ell - logsumexp(ell, axis=1)[:, None])
        return h, sol

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """``f(x) = sum_k h_k(x) A_k (x - x*)``: ``(N, d)`` for ``(N, d)``, ``(d,)`` for ``(d,)``."""
        self._check_fitted()
        pts, single = validation.points(x, self.dim)
        h, _ = self._responsibilities(pts)
        y = np.einsum("kij,nj->nki", self.A_, pts - self._goal)
        f = np.einsum("nk,nki->ni", h, y)
        return f[0] if single else f

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        """``df/dx = sum_k h_k A_k + sum_k h_k (y_k - f) grad(log N_k)^T``, ``y_k = A_k (x - x*)``.

        ``(d, d)`` for a point, ``(N, d, d)`` for a batch (``grad h_k = h_k (grad log N_k - sum_j h_j
        grad log N_j)``, ``grad log N_k = -Sigma_k^{-1} (x - mu_k)``).
        """
        self._check_fitted()
        pts, single = validation.points(x, self.dim)
        h, sol = self._responsibilities(pts)
        grad_log = -np.einsum("kji,nkj->nki", self._Cinv, sol)  # -C^{-T} C^{-1} e
        y = np.einsum("kij,nj->nki", self.A_, pts - self._goal)
        f = np.einsum("nk,nki->ni", h, y)
        J = np.einsum("nk,kij->nij", h, self.A_) + np.einsum(
            "nk,nki,nkj->nij", h, y - f[:, None, :], grad_log
        )
        return J[0] if single else J

    # ------------------------------------------------------------------------------ GMM import / export
    @classmethod
    def from_gmm(
        cls,
        priors: np.ndarray,
        means: np.ndarray,
        covariances: np.ndarray,
        goal: np.ndarray | None = None,
        check_stability: bool = True,
    ) -> SEDS:
        """A SEDS from a GMM over ``[x; xdot]`` (the SEDS toolbox's output, transposed to rows).

        Parameters
        ----------
        priors : ``(K,)`` positive, summing to 1.
        means : ``(K, 2d)``; covariances : ``(K, 2d, 2d)``, symmetric positive definite.
        goal : the equilibrium ``x*``; default the common equilibrium the components imply
            (least squares of ``A_k x* = -b_k``; the origin for toolbox models).
        check_stability : refuse (``ValueError`` naming the component) a model whose ``A_k + A_k^T``
            is not negative definite.

        ``A_k = Sigma_k^{xdot x} (Sigma_k^x)^{-1}``, ``b_k = mu_k^xdot - A_k mu_k^x``; SEDS needs
        ``b_k = -A_k x*`` for every ``k`` (one shared equilibrium), a component that violates it is
        refused. ``Q_k = Sigma_k^xdot - A_k Sigma_k^{x xdot}`` is kept for :meth:`to_gmm`.
        """
        priors = validation.finite_array("priors", priors, ndim=1)
        means = validation.finite_array("means", means, ndim=2)
        covariances = validation.finite_array("covariances", covariances, ndim=3)
        K = priors.size
        if K == 0:
            raise ValueError("priors is empty: a GMM needs at least one component")
        D = means.shape[1]
        if means.shape[0] != K or D % 2 or D == 0:
            raise ValueError(f"means must have shape ({K}, 2d) for {K} priors, got {means.shape}")
        if covariances.shape != (K, D, D):
            raise ValueError(f"covariances must have shape ({K}, {D}, {D}), got {covariances.shape}")
        if not np.allclose(
            covariances, np.swapaxes(covariances, 1, 2), rtol=1e-8, atol=1e-12 * np.abs(covariances).max()
        ):
            raise ValueError("covariances must be symmetric")
        _cholesky_or_raise("covariances", covariances)
        if not isinstance(check_stability, (bool, np.bool_)):
            raise TypeError(f"check_stability must be a bool, got {check_stability!r}")
        d = D // 2
        Sx = covariances[:, :d, :d]
        Svx = covariances[:, d:, :d]
        A = np.swapaxes(np.linalg.solve(Sx, np.swapaxes(Svx, 1, 2)), 1, 2)  # Svx Sx^{-1} (Sx symmetric)
        b = means[:, d:] - np.einsum("kij,kj->ki", A, means[:, :d])
        if goal is None:
            goal_arr, *_ = np.linalg.lstsq(A.reshape(K * d, d), -b.reshape(-1), rcond=None)
        else:
            goal_arr = validation.vector("goal", goal, d)
        resid = np.linalg.norm(np.einsum("kij,j->ki", A, goal_arr) + b, axis=1)
        scale = np.maximum(
            np.linalg.norm(means[:, d:], axis=1),
            np.linalg.norm(A, axis=(1, 2))
            * (np.linalg.norm(means[:, :d], axis=1) + np.linalg.norm(goal_arr)),
        )
        bad = np.nonzero(resid > 1e-6 * np.maximum(scale, np.finfo(float).tiny))[0]
        if bad.size:
            k = int(bad[0])
            raise ValueError(
                f"component {k} has no equilibrium at goal {goal_arr.tolist()}: SEDS needs b_k = -A_k x* "
                f"(mu_k^xdot = A_k (mu_k^x - x*)), but |A_k x* + b_k| = {resid[k]:.3g}"
            )
        Q = covariances[:, d:, d:] - A @ np.swapaxes(Svx, 1, 2)
        Q = 0.5 * (Q + np.swapaxes(Q, 1, 2))
        model = cls(n_components=K, goal=None if goal is None else goal_arr)
        model._set_model(priors, means[:, :d], Sx, A, Q, goal_arr, bool(check_stability))
        return model

    def to_gmm(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The joint GMM over ``[x; xdot]``: priors ``(K,)``, means ``(K, 2d)``, covariances ``(K, 2d, 2d)``.

        ``mu_k^xdot = A_k (mu_k - x*)``, ``Sigma_k^{xdot x} = A_k Sigma_k``,
        ``Sigma_k^xdot = A_k Sigma_k A_k^T + Q_k``; :meth:`from_gmm` inverts it.
        """
        self._check_fitted()
        A, S = self.A_, self.covariances_
        mv = np.einsum("kij,kj->ki", A, self.means_ - self._goal)
        SvX = A @ S
        Sv = SvX @ np.swapaxes(A, 1, 2) + self.velocity_covariances_
        top = np.concatenate([S, np.swapaxes(SvX, 1, 2)], axis=2)
        bottom = np.concatenate([SvX, Sv], axis=2)
        cov = np.concatenate([top, bottom], axis=1)
        cov = 0.5 * (cov + np.swapaxes(cov, 1, 2))
        return self.priors_.copy(), np.concatenate([self.means_, mv], axis=1), cov

    # ------------------------------------------------------------------------------ persistence
    _FITTED_SCALARS = (
        "objective_value_",
        "initial_objective_value_",
        "n_iter_",
        "converged_",
        "position_scale_",
        "velocity_scale_",
    )

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """JSON config (constructor parameters, fitted scalars) and the model's arrays."""
        self._check_fitted()
        params = self.get_params()
        rs = params["random_state"]
        if rs is not None and not isinstance(rs, (int, np.integer)):
            raise TypeError(f"cannot save random_state={rs!r}: only an int or None is stored")
        goal = params["goal"]
        config: dict[str, Any] = {
            **params,
            "goal": None if goal is None else np.asarray(goal, dtype=float).tolist(),
            "random_state": None if rs is None else int(rs),
            "stability_checked": self.stability_checked_,
            "fitted": {k: _json_scalar(getattr(self, k)) for k in self._FITTED_SCALARS if hasattr(self, k)},
        }
        arrays = {
            "priors": self.priors_,
            "means": self.means_,
            "covariances": self.covariances_,
            "A": self.A_,
            "velocity_covariances": self.velocity_covariances_,
            "goal": self._goal,
        }
        return config, {k: np.array(v, dtype=float) for k, v in arrays.items()}

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> SEDS:
        """Rebuild a model written by :meth:`get_state`; inconsistent or unstable data: ``ValueError``."""
        if not isinstance(config, dict) or not isinstance(arrays, dict):
            raise ValueError("SEDS state must be a config dict and a dict of arrays")
        missing = [k for k in (*_PARAMS, "stability_checked") if k not in config]
        missing += [
            k
            for k in ("priors", "means", "covariances", "A", "velocity_covariances", "goal")
            if k not in arrays
        ]
        if missing:
            raise ValueError(f"SEDS state lacks {missing}")
        model = cls(**{k: config[k] for k in _PARAMS})
        model._checked_params()  # a tampered hyper-parameter is refused here, not at the next fit
        checked = config["stability_checked"]
        if not isinstance(checked, bool):
            raise ValueError(f"stability_checked must be a bool, got {checked!r}")
        model._set_model(
            arrays["priors"],
            arrays["means"],
            arrays["covariances"],
            arrays["A"],
            arrays["velocity_covariances"],
            arrays["goal"],
            checked,
        )
        fitted = config.get("fitted", {})
        if not isinstance(fitted, dict) or set(fitted) - set(cls._FITTED_SCALARS):
            raise ValueError(f"SEDS state has unknown fitted scalars: {fitted!r}")
        for k, val in fitted.items():
            if k in ("n_iter_",):
                setattr(model, k, validation.non_negative_int(k, val))
            elif k == "converged_":
                if not isinstance(val, bool):
                    raise ValueError(f"converged_ must be a bool, got {val!r}")
                setattr(model, k, val)
            else:
                setattr(model, k, validation.real(k, val))
        return model


def _json_scalar(v: Any) -> Any:
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    return float(v)


def _cholesky_or_raise(name: str, mats: np.ndarray) -> np.ndarray:
    """Lower Cholesky factors of a ``(K, n, n)`` stack; a matrix that is not SPD is named."""
    sym = 0.5 * (mats + np.swapaxes(mats, 1, 2))
    out = np.empty_like(sym)
    for k in range(sym.shape[0]):
        try:
            out[k] = np.linalg.cholesky(sym[k])
        except np.linalg.LinAlgError:
            raise ValueError(f"{name}[{k}] is not symmetric positive definite") from None
    return out


def _demo_arrays(demonstrations: Any) -> tuple[np.ndarray, np.ndarray]:
    """Stack the positions and velocities of one demonstration or a non-empty list of them."""
    if hasattr(demonstrations, "pos"):
        demos = [demonstrations]
    elif demonstrations is None or isinstance(demonstrations, (str, bytes, np.ndarray)):
        raise TypeError(
            f"demonstrations must be a Demonstration or a list of them, got {type(demonstrations).__name__}"
        )
    else:
        demos = list(demonstrations)
    if not demos:
        raise ValueError("demonstrations is empty: SEDS needs at least one demonstration")
    xs, vs = [], []
    dim: int | None = None
    for i, demo in enumerate(demos):
        if not (hasattr(demo, "pos") and hasattr(demo, "vel")):
            raise TypeError(f"demonstration {i} needs 'pos' and 'vel' arrays, got {type(demo).__name__}")
        pos = validation.finite_array(f"demonstration {i} pos", demo.pos, ndim=2)
        if dim is None:
            dim = pos.shape[1]
        if pos.shape[0] == 0 or pos.shape[1] != dim or dim == 0:
            raise ValueError(f"demonstration {i} pos must have shape (T >= 1, {dim}), got {pos.shape}")
        vel = validation.finite_array(f"demonstration {i} vel", demo.vel, ndim=2)
        if vel.shape != pos.shape:
            raise ValueError(f"demonstration {i}: vel shape {vel.shape} does not match pos shape {pos.shape}")
        xs.append(pos)
        vs.append(vel)
    return np.concatenate(xs), np.concatenate(vs)
