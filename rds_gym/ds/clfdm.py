"""SEDS II / CLF-DM on a Gaussian-process DS (Khansari-Zadeh & Billard, RAS 2014; paper Sec. V-B).

The paper's Eq. (seds2_rds) is ``xdot = f_orig(x) + u_CLF(x) + s u_RDS(x)``:

* ``f_orig`` -- :class:`GPDS`, a GP regressing ``xdot`` on ``x`` (possibly unstable; by default also
  conditioned on ``f(goal) = 0``), grown point by point (:meth:`GPDS.partial_fit`, paper Sec. III-C);
* ``u_CLF`` -- the stabilising input of a learned control Lyapunov function, a *weighted sum of
  asymmetric quadratic functions* (:class:`WSAQF`)::

      V(x) = x~^T P^0 x~ + sum_{l=1..k} beta^l(x~) (x~^T P^l (x~ - mu^l))^2,
      beta^l(x~) = 1 if x~^T P^l (x~ - mu^l) >= 0 else 0,        x~ = (x - goal) / scale,

  learned by :func:`learn_wsaqf` (the CLF-DM objective, below); :class:`StabilizedDS` is
  ``f_orig + u_CLF``, globally asymptotically stable at the goal;
* ``s u_RDS`` -- :class:`rds_gym.rds.RDS` with a :class:`StabilizedDS` (or :class:`CLFDM`) as base.

Learning the CLF (CLF-DM's optimisation problem): with the cosine between the gradient and the
demonstrated velocity ``psi_n = grad V(x_n)^T xdot_n / (|grad V(x_n)| |xdot_n|)``,

    min_theta  J = 1/N sum_n [ (1 + w)/2 sign(psi_n) psi_n^2 + (1 - w)/2 psi_n^2 ]   s.t. P^l > 0,

i.e. ``psi^2`` for every demonstrated point along which ``V`` would grow and ``-w psi^2`` (a small
reward) for the others. Here ``P^l = L_l L_l^T`` with lower-triangular ``L_l`` of log-parametrised
diagonal, so ``P^l > 0`` holds by construction and an unconstrained quasi-Newton method with the
analytic gradient (scipy's L-BFGS-B) solves the problem; ``L_0[0, 0] = 1`` is fixed because ``J`` is
invariant to the scale of ``V`` (``P^0 -> c P^0``, ``P^l -> sqrt(c) P^l`` gives ``V -> c V``).
Positions are normalised by the largest distance of the data from the goal (``scale``), which
changes neither the ``psi_n`` nor the learned field, only the conditioning; the parameters are kept
in a box (:data:`LOG_DIAG_BOUND`, :data:`OFF_DIAG_BOUND`, :data:`CENTRE_BOUND`). Restarts from
several initial guesses; one that reports no convergence is not used, and if none converges
:class:`CLFConvergenceError` lists what each one did. ``J`` is only piecewise smooth (its gradient jumps
where a point crosses a switching surface of ``beta^l``), so a line-search stop at which no
steepest-descent step lowers ``J`` by more than :data:`LINE_SEARCH_ACCEPT` counts as converged.

The stabilising input (CLF-DM, computed online): with ``g = grad V(x)``,

    u(x) = -(g^T f(x) + rho(x) |g|) g / |g|^2   if g^T f(x) + rho(x) |g| > 0,   else 0,
    rho(x) = rho0 (1 - exp(-kappa0 |x - goal|)),

so ``Vdot = g^T (f + u) <= -rho(x) |g| < 0`` off the goal. This is Khansari-Zadeh's rule with their
class-K margin written as ``rho(|x|) |grad V|``: ``rho`` is then a *speed* (velocity units, here
mm/s) -- the least rate of descent along ``-grad V / |grad V|`` -- and does not depend on the scale
of ``V``, which the objective leaves undetermined. ``grad V = 0`` only at the goal
(``x~^T grad V >= 2 x~^T P^0 x~``), where the stabilised DS is set to 0 (``u = -f``).

:class:`CLFDM` bundles the two as a learner (``fit`` learns the GP and the CLF; ``partial_fit`` adds
to the GP only, the CLF kept -- the paper's case 1); :class:`CLFDMRDS` is the paper's case 3 (the
initial CLF-DM, then RDS learned incrementally on later demonstrations).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field
from functools import cache, lru_cache
from typing import Any

import numpy as np
from scipy.optimize import minimize

from rds_gym import persistence, validation
from rds_gym.gp import GaussianProcess, NotFittedError
from rds_gym.rds import RDS, as_demos, demo_arrays

__all__ = [
    "GPDS",
    "WSAQF",
    "StabilizedDS",
    "CLFDM",
    "CLFDMRDS",
    "CLFFitReport",
    "CLFConvergenceError",
    "learn_wsaqf",
    "wsaqf_objective",
    "wsaqf_parameter_count",
    "wsaqf_from_parameters",
    "clf_training_data",
    "registry_entries",
]

# The paper's Table II (multi-model experiment): original GP and RDS hyper-parameters, k = 3.
PAPER_GP = {"signal_variance": 1.0, "squared_length_scale": 3.0, "noise_variance": 0.4}
PAPER_N_COMPONENTS = 3
DEFAULT_W = 1e-4  # CLF-DM's reward weight for points along which V decreases (their w)
DEFAULT_RHO0 = 1.0  # least descent speed far from the goal [velocity units, mm/s for LASA]
DEFAULT_KAPPA0 = 1.0  # [1 / length units]: rho reaches 63 % of rho0 at 1 mm from the goal


def _check_gp_params(signal_variance: Any, squared_length_scale: Any, noise_variance: Any) -> dict:
    return {
        "signal_variance": validation.positive("signal_variance", signal_variance),
        "squared_length_scale": validation.positive("squared_length_scale", squared_length_scale),
        "noise_variance": validation.positive("noise_variance", noise_variance),
    }


def _optional_goal(goal: Any) -> np.ndarray | None:
    if goal is None:
        return None
    g = validation.finite_array("goal", goal, ndim=1)
    if g.size == 0:
        raise ValueError("goal must be a non-empty vector")
    return g.copy()


def _stack_demos(demos: Any, dim: int | None) -> tuple[np.ndarray, np.ndarray, int]:
    """All positions and velocities of ``demos`` (validated), and their dimension."""
    demo_list = as_demos(demos)
    if dim is None:
        first = demo_list[0]
        if not hasattr(first, "pos"):
            raise TypeError(f"a demonstration needs 'pos' and 'vel' arrays, got {type(first).__name__}")
        shape = np.shape(first.pos)
        if len(shape) != 2 or shape[1] == 0:
            raise ValueError(f"demonstration pos must be a (T, d) array, got shape {shape}")
        dim = int(shape[1])
    xs, vs = [], []
    for demo in demo_list:
        pos, vel = demo_arrays(demo, dim)
        xs.append(pos)
        vs.append(vel)
    return np.concatenate(xs), np.concatenate(vs), dim


# --------------------------------------------------------------------------------------------------
# f_orig: the GP dynamical system
# --------------------------------------------------------------------------------------------------
@persistence.register("GPDS")
class GPDS:
    """``f_orig(x)``: a GP regression of ``xdot`` on ``x`` (paper Sec. V-B), possibly unstable.

    Each velocity component is an independent GP with the paper's kernel (Eq. se_rbf) and fixed
    hyper-parameters. With ``equilibrium_at_goal`` (default) the GP is also conditioned on the
    noise-free observation ``f(goal) = 0`` -- the goal of a point-to-point skill is an equilibrium by
    definition -- so ``f(goal) = 0`` exactly:

        f(x) = m(x) - c(x, goal) m(goal) / c(goal, goal),

    ``m`` the posterior mean given the demonstrations and ``c`` the posterior covariance of the
    noise-free process (the exact GP update for one more, noise-free, observation). Without it the
    LASA data give ``|f(goal)|`` of 2 mm/s (the demonstrations stop abruptly at the goal and the
    kernel smooths their last velocities), which keeps the CLF-stabilised motion circling the goal.
    The cross-covariance ``k(x, X) (K + σ_n² I)^{-1} k(X, goal)`` is an extra output column of the
    same GP (one factorisation). Either way ``f -> 0`` far from the data (the SE kernel is local) and
    ``f`` need not be stable: it is a DS to be stabilised (:class:`StabilizedDS`) or reshaped.

    Parameters
    ----------
    signal_variance, squared_length_scale, noise_variance : the paper's σ_k², l, σ_n² (Table II:
        1.0, 3.0, 0.4); ``l`` is a squared length in the data's units (mm² for LASA).
    goal : ``(d,)`` the target; default the origin of the demonstrations' dimension.
    c_bar : sparsity threshold of Eq. (cost) for :meth:`partial_fit` (velocity units); 0 adds every
        point.
    equilibrium_at_goal : condition on ``f(goal) = 0`` (see above).

    Attributes
    ----------
    gp_ : the :class:`~rds_gym.gp.GaussianProcess` (``None`` before any data); with
        ``equilibrium_at_goal`` its last output column is ``k(X, goal)``.
    n_kept_, n_offered_ : points kept / offered by the last ``fit`` or ``partial_fit``.
    """

    def __init__(
        self,
        signal_variance: float = PAPER_GP["signal_variance"],
        squared_length_scale: float = PAPER_GP["squared_length_scale"],
        noise_variance: float = PAPER_GP["noise_variance"],
        goal: np.ndarray | None = None,
        c_bar: float = 0.0,
        equilibrium_at_goal: bool = True,
    ) -> None:
        self.hyperparameters = _check_gp_params(signal_variance, squared_length_scale, noise_variance)
        self._goal = _optional_goal(goal)
        self.c_bar = validation.non_negative("c_bar", c_bar)
        if not isinstance(equilibrium_at_goal, (bool, np.bool_)):
            raise TypeError(f"equilibrium_at_goal must be a bool, got {equilibrium_at_goal!r}")
        self.equilibrium_at_goal = bool(equilibrium_at_goal)
        self.gp_: GaussianProcess | None = None
        self.n_kept_ = 0
        self.n_offered_ = 0
        self._at_goal: tuple[np.ndarray, float] | None = None

    @property
    def goal(self) -> np.ndarray:
        if self._goal is None:
            raise NotFittedError("GPDS has no goal yet: pass goal= or fit it on demonstrations")
        return self._goal.copy()

    @property
    def dim(self) -> int:
        return int(self.goal.size)

    @property
    def n_train(self) -> int:
        return 0 if self.gp_ is None else int(self.gp_.n_train_)

    def _prior_at_goal(self, X: np.ndarray) -> np.ndarray:
        # k_SE(x, goal) of the paper's kernel (no noise term: x is not a training sample)
        hp = self.hyperparameters
        sq = np.sum((X - self._goal) ** 2, axis=1)
        return hp["signal_variance"] * np.exp(-0.5 * sq / hp["squared_length_scale"])

    def _targets(self, X: np.ndarray, Y: np.ndarray) -> np.ndarray:
        return np.column_stack([Y, self._prior_at_goal(X)]) if self.equilibrium_at_goal else Y

    def _data(self, demos: Any) -> tuple[np.ndarray, np.ndarray]:
        X, Y, d = _stack_demos(demos, None if self._goal is None else self._goal.size)
        if self._goal is None:
            self._goal = np.zeros(d)
        return X, Y

    def _refresh(self) -> None:
        """Cache ``m(goal)`` and ``c(goal, goal)`` after the training set changed."""
        self._at_goal = None
        if self.gp_ is None or not self.equilibrium_at_goal:
            return
        pred = np.asarray(self.gp_.predict(self.goal[None]), dtype=np.float64)[0]
        c_gg = self.hyperparameters["signal_variance"] - pred[-1]
        # c(goal, goal) > 0 always (the training noise keeps the posterior variance positive)
        self._at_goal = (pred[:-1], max(float(c_gg), 1e-300))

    def fit(self, demos: Any) -> GPDS:
        """Regress the velocities of all points of ``demos`` on their positions (replaces old data)."""
        X, Y = self._data(demos)
        gp = GaussianProcess(**self.hyperparameters)
        gp.fit(X, self._targets(X, Y))
        self.gp_ = gp
        self.n_kept_ = self.n_offered_ = X.shape[0]
        self._refresh()
        return self

    def partial_fit(self, demos: Any) -> GPDS:
        """Add the points of ``demos`` one by one (Eq. cost with ``c_bar``; all of them if ``c_bar = 0``).

        The sparsity test compares a point's velocity with the GP mean of the points kept so far.
        Hyper-parameters stay fixed; atomic: if adding a point fails the model is left as it was.
        """
        X, Y = self._data(demos)
        T = self._targets(X, Y)
        d = Y.shape[1]
        old = self.gp_
        n_before = 0 if old is None else old.n_train_
        gp = old if old is not None else GaussianProcess(**self.hyperparameters)
        fitted = old is not None
        kept = 0
        try:
            for x, y, t in zip(X, Y, T, strict=True):
                if fitted and self.c_bar > 0:
                    if np.linalg.norm(y - np.asarray(gp.predict(x))[:d]) <= self.c_bar:
                        continue
                gp.add(x, t)
                fitted = True
                kept += 1
        except BaseException:
            if old is not None and old.n_train_ != n_before:
                old.fit(np.array(old.X_train_[:n_before]), np.array(old.Y_train_[:n_before]))
            self._refresh()
            raise
        self.gp_ = gp
        self.n_kept_, self.n_offered_ = kept, X.shape[0]
        self._refresh()
        return self

    add = partial_fit  # the GP vocabulary: incremental learning adds points

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.gp_ is None:
            raise NotFittedError("GPDS is not fitted yet; call fit(demonstrations) first")
        pts, single = validation.points(x, self.dim)
        pred = np.asarray(self.gp_.predict(pts), dtype=float).reshape(pts.shape[0], -1)
        if self._at_goal is None:
            v = pred
        else:
            m_goal, c_gg = self._at_goal
            c_xg = self._prior_at_goal(pts) - pred[:, -1]
            v = pred[:, :-1] - (c_xg / c_gg)[:, None] * m_goal
        return v[0] if single else v

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        config: dict[str, Any] = {
            "hyperparameters": dict(self.hyperparameters),
            "c_bar": self.c_bar,
            "equilibrium_at_goal": self.equilibrium_at_goal,
            "n_kept": self.n_kept_,
            "n_offered": self.n_offered_,
            "fitted": self.gp_ is not None,
        }
        arrays: dict[str, np.ndarray] = {}
        if self._goal is not None:
            arrays["goal"] = self._goal
        if self.gp_ is not None:
            X = np.asarray(self.gp_.X_train_, dtype=float)
            Y = np.asarray(self.gp_.Y_train_, dtype=float).reshape(X.shape[0], -1)
            arrays["X"] = X
            arrays["Y"] = Y[:, :-1] if self.equilibrium_at_goal else Y  # the k(X, goal) column is derived
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> GPDS:
        model = cls(
            **config["hyperparameters"],
            goal=arrays.get("goal"),
            c_bar=config["c_bar"],
            equilibrium_at_goal=config["equilibrium_at_goal"],
        )
        if config["fitted"]:
            gp = GaussianProcess(**model.hyperparameters)
            gp.fit(arrays["X"], model._targets(arrays["X"], arrays["Y"]))
            model.gp_ = gp
            model._refresh()
        model.n_kept_ = validation.non_negative_int("n_kept", config["n_kept"])
        model.n_offered_ = validation.non_negative_int("n_offered", config["n_offered"])
        return model

    def __repr__(self) -> str:
        hp = ", ".join(f"{k}={v:g}" for k, v in self.hyperparameters.items())
        return f"GPDS({hp}, n_train={self.n_train})"


# --------------------------------------------------------------------------------------------------
# the WSAQF control Lyapunov function
# --------------------------------------------------------------------------------------------------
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
        g = 2.0 * z @ self._P0
        for Pl, mul in zip(self._P, self._mu, strict=True):
            Pz = z @ Pl
            h = np.einsum("ni,ni->n", z, Pz) - Pz @ mul
            on = h >= 0.0
            V += np.where(on, h * h, 0.0)
            g += np.where(on, 2.0 * h, 0.0)[:, None] * (2.0 * Pz - Pl @ mul)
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
def _tril(d: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # cached: the objective runs thousands of times per fit
    rows, cols = np.tril_indices(d)
    return rows, cols, rows == cols


def _lower(raw: np.ndarray, d: int) -> np.ndarray:
    rows, cols, diag = _tril(d)
    L = np.zeros((d, d))
    vals = np.array(raw, dtype=float)
    vals[diag] = np.exp(vals[diag])
    L[rows, cols] = vals
    return L


EPS_PD = 1e-6
"""``P^l = L_l L_l^T + EPS_PD I`` (scaled coordinates): strictly positive definite even when a
factor's log-diagonal runs off to -inf."""


def _split(theta: np.ndarray, d: int, k: int) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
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
    L0, Ls, mu = _split(theta, dim, n_components)
    eye = EPS_PD * np.eye(dim)
    P = np.stack([L @ L.T + eye for L in Ls]) if Ls else np.zeros((0, dim, dim))
    return WSAQF(L0 @ L0.T + eye, P, mu, goal, scale)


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
    L0, Ls, mu = _split(theta, d, k)
    eye = EPS_PD * np.eye(d)
    P0 = L0 @ L0.T + eye
    g = 2.0 * Z @ P0
    terms = []
    for L, mul in zip(Ls, mu, strict=True):
        P = L @ L.T + eye
        Pz = Z @ P
        h = np.einsum("ni,ni->n", Z, Pz) - Pz @ mul
        q = 2.0 * Pz - P @ mul  # grad_z of h = P (2 z - mu)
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
    G0 = 2.0 * E.T @ Z  # d/dP0 of sum_n e_n . (2 P0 z_n)
    dL0 = (G0 + G0.T) @ L0
    grads = [_lower_grad(dL0, L0)[1:]]
    dmus = []
    for L, P, mul, q, on, c2, _h in terms:
        eq = np.einsum("ni,ni->n", E, q)
        c1 = np.where(on, 2.0 * eq, 0.0)  # d/dh of sum 2 beta h (e.q)
        # d/dP (as a free matrix) of sum_n 2 beta h (e . P (2z - mu)), h = z^T P (z - mu)
        G = (Z * c1[:, None]).T @ (Z - mul) + (E * c2[:, None]).T @ (2.0 * Z - mul)
        grads.append(_lower_grad((G + G.T) @ L, L))
        dmus.append(-P @ (c1 @ Z + c2 @ E))
    return J, np.concatenate([*grads, *dmus]) if dmus else grads[0]


def _lower_grad(dL: np.ndarray, L: np.ndarray) -> np.ndarray:
    """Gradient w.r.t. the raw lower-triangular entries (diagonal through exp)."""
    rows, cols, diag = _tril(L.shape[0])
    return np.where(diag, dL[rows, cols] * L[rows, cols], dL[rows, cols])


@dataclass
class CLFFitReport:
    """What :func:`learn_wsaqf` did: one entry per restart, the chosen one, the data's violations."""

    objective: float
    violation_fraction: float
    n_points: int
    elapsed_s: float
    restarts: list[dict] = field(default_factory=list)
    converged: bool = True

    def as_dict(self) -> dict:
        return {
            "objective": self.objective,
            "violation_fraction": self.violation_fraction,
            "n_points": self.n_points,
            "elapsed_s": self.elapsed_s,
            "restarts": self.restarts,
            "converged": self.converged,
        }

    @classmethod
    def from_dict(cls, d: dict) -> CLFFitReport:
        return cls(**d)


class CLFConvergenceError(RuntimeError):
    """No restart of the CLF optimisation converged (the message lists what each one did)."""


def clf_training_data(
    demos: Any, goal: np.ndarray | None = None, scale: float | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """CLF-DM's data: scaled positions ``Z``, unit velocities, the goal and the scale.

    Points at the goal or at rest carry no direction and are left out; ``scale`` defaults to the
    largest distance of a demonstrated point from the goal.
    """
    X, Xd, d = _stack_demos(demos, None if goal is None else np.size(goal))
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
    order = np.argsort(radius)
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
    rows, cols, _ = _tril(d)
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


def learn_wsaqf(
    demos: Any,
    n_components: int = PAPER_N_COMPONENTS,
    goal: np.ndarray | None = None,
    *,
    w: float = DEFAULT_W,
    n_restarts: int = 3,
    random_state: int | None = 0,
    max_iter: int = 500,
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
        objective among those that converged is kept.
    random_state : seed of the random initial guesses.
    max_iter : L-BFGS-B iteration limit per restart.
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
    runs = []
    best: tuple[float, np.ndarray] | None = None
    best_any: tuple[float, np.ndarray] | None = None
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
        if math.isfinite(res.fun) and (best_any is None or res.fun < best_any[0]):
            best_any = (float(res.fun), res.x)
        if ok and (best is None or res.fun < best[0]):
            best = (float(res.fun), res.x)
    converged = best is not None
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
        if strict or best_any is None:
            raise CLFConvergenceError(text + "; try more restarts, a larger max_iter or another k")
        warnings.warn(text + "; keeping the best iterate", RuntimeWarning, stacklevel=2)
        best = best_any
    assert best is not None
    clf = wsaqf_from_parameters(best[1], d, k, goal_arr, scale)
    g = clf._gradient(Z * scale + goal_arr)
    violation = float(np.mean(np.einsum("ni,ni->n", g, V_dir) > 0))
    clf.fit_report_ = CLFFitReport(
        objective=best[0],
        violation_fraction=violation,
        n_points=int(len(Z)),
        elapsed_s=time.perf_counter() - t0,
        restarts=runs,
        converged=converged,
    )
    return clf


# --------------------------------------------------------------------------------------------------
# the stabilised DS f + u_CLF
# --------------------------------------------------------------------------------------------------
@persistence.register("StabilizedDS")
class StabilizedDS:
    """``xdot = f(x) + u_CLF(x)``: any ``f`` made globally asymptotically stable by a CLF (module docs).

    Parameters
    ----------
    f : the original system, a callable ``(N, d) -> (N, d)`` with ``dim`` (e.g. :class:`GPDS`); to be
        saved it must be a registered persistence type.
    clf : the :class:`WSAQF`; its goal is the goal of the stabilised system.
    rho0 : least descent speed along ``-grad V / |grad V|`` far from the goal (velocity units).
    kappa0 : rate (1 / length units) at which that margin grows with the distance from the goal.
    """

    def __init__(
        self, f: Any, clf: WSAQF, rho0: float = DEFAULT_RHO0, kappa0: float = DEFAULT_KAPPA0
    ) -> None:
        if not callable(f) or not hasattr(f, "dim"):
            raise TypeError(f"f must be a callable dynamical system with a dim, got {type(f).__name__}")
        if not isinstance(clf, WSAQF):
            raise TypeError(f"clf must be a WSAQF, got {type(clf).__name__}")
        if int(f.dim) != clf.dim:
            raise ValueError(f"f has dim {f.dim} but the CLF has dim {clf.dim}")
        f_goal = getattr(f, "goal", None)
        if f_goal is not None and not np.allclose(np.asarray(f_goal, dtype=float), clf.goal):
            raise ValueError(
                f"f's goal {np.asarray(f_goal).tolist()} differs from the CLF's {clf.goal.tolist()}"
            )
        self.f = f
        self.clf = clf
        self.rho0 = validation.positive("rho0", rho0)
        self.kappa0 = validation.positive("kappa0", kappa0)

    @property
    def goal(self) -> np.ndarray:
        return self.clf.goal

    @property
    def dim(self) -> int:
        return self.clf.dim

    def rho(self, x: np.ndarray) -> np.ndarray:
        """The class-K margin ``rho0 (1 - exp(-kappa0 |x - goal|))``."""
        pts, single = validation.points(x, self.dim)
        r = self._rho(pts)
        return r[0] if single else r

    def _rho(self, pts: np.ndarray) -> np.ndarray:
        return self.rho0 * -np.expm1(-self.kappa0 * np.linalg.norm(pts - self.clf.goal, axis=1))

    def _parts(self, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        f = np.asarray(self.f(pts), dtype=float).reshape(pts.shape)
        g = self.clf._gradient(pts)
        gg = np.einsum("ni,ni->n", g, g)
        at_goal = gg == 0.0  # grad V vanishes only at the goal
        gn = np.sqrt(gg)
        excess = np.einsum("ni,ni->n", g, f) + self._rho(pts) * gn
        active = (excess > 0.0) & ~at_goal
        coef = np.zeros_like(gg)
        coef[active] = -excess[active] / gg[active]
        u = coef[:, None] * g
        u[at_goal] = -f[at_goal]  # the goal is an equilibrium
        return f, u, g

    def stabilizing_input(self, x: np.ndarray) -> np.ndarray:
        """``u_CLF(x)`` (zero where ``f`` already descends ``V`` fast enough)."""
        pts, single = validation.points(x, self.dim)
        u = self._parts(pts)[1]
        return u[0] if single else u

    def __call__(self, x: np.ndarray) -> np.ndarray:
        pts, single = validation.points(x, self.dim)
        f, u, _ = self._parts(pts)
        v = f + u
        return v[0] if single else v

    def lyapunov_derivative(self, x: np.ndarray) -> np.ndarray:
        """``Vdot = grad V(x)^T (f(x) + u(x))`` (``<= -rho(x) |grad V(x)|``)."""
        pts, single = validation.points(x, self.dim)
        f, u, g = self._parts(pts)
        vdot = np.einsum("ni,ni->n", g, f + u)
        return vdot[0] if single else vdot

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        f_cfg, arrays = persistence.pack(self.f, "f")
        clf_cfg, clf_arrays = persistence.pack(self.clf, "clf")
        arrays.update(clf_arrays)
        return {"f": f_cfg, "clf": clf_cfg, "rho0": self.rho0, "kappa0": self.kappa0}, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> StabilizedDS:
        f = persistence.unpack(config["f"], arrays, "f")
        clf = persistence.unpack(config["clf"], arrays, "clf")
        return cls(f, clf, rho0=config["rho0"], kappa0=config["kappa0"])

    def __repr__(self) -> str:
        return f"StabilizedDS({self.f!r}, {self.clf!r}, rho0={self.rho0:g}, kappa0={self.kappa0:g})"


# --------------------------------------------------------------------------------------------------
# learners: SEDS II on a GP (paper cases 1 and 2), and with RDS on top (case 3)
# --------------------------------------------------------------------------------------------------
@persistence.register("CLFDM")
class CLFDM:
    """SEDS II on a GP (paper Sec. V-B): ``fit`` learns ``f_orig`` (:class:`GPDS`) and the CLF.

    ``partial_fit`` on a fitted model adds the demonstrations to the GP only and keeps the CLF (the
    paper's case 1); re-training the CLF means ``fit`` on all demonstrations (case 2). Fitted, the
    learner is a globally stable :class:`~rds_gym.ds.DynamicalSystem` (``f_orig + u_CLF``).

    Parameters
    ----------
    signal_variance, squared_length_scale, noise_variance : the GP's σ_k², l, σ_n² (Table II).
    n_components : ``k`` of the WSAQF (paper: 3).
    rho0, kappa0 : the stabiliser's margin (see :class:`StabilizedDS`).
    goal : the target (default the origin).
    c_bar : sparsity threshold for the GP's ``partial_fit`` (0: every point).
    w, n_restarts, random_state, max_iter, strict : the CLF optimisation (:func:`learn_wsaqf`).

    Attributes
    ----------
    ds_ : the fitted :class:`StabilizedDS`; ``gpds_`` and ``clf_`` its parts.
    clf_time_s_, gp_time_s_ : seconds spent by the last CLF optimisation and the last GP update.
    """

    def __init__(
        self,
        *,
        signal_variance: float = PAPER_GP["signal_variance"],
        squared_length_scale: float = PAPER_GP["squared_length_scale"],
        noise_variance: float = PAPER_GP["noise_variance"],
        n_components: int = PAPER_N_COMPONENTS,
        rho0: float = DEFAULT_RHO0,
        kappa0: float = DEFAULT_KAPPA0,
        goal: np.ndarray | None = None,
        c_bar: float = 0.0,
        w: float = DEFAULT_W,
        n_restarts: int = 3,
        random_state: int | None = 0,
        max_iter: int = 500,
        strict: bool = True,
    ) -> None:
        self.gp_params = _check_gp_params(signal_variance, squared_length_scale, noise_variance)
        self.n_components = validation.non_negative_int("n_components", n_components)
        self.rho0 = validation.positive("rho0", rho0)
        self.kappa0 = validation.positive("kappa0", kappa0)
        self._goal = _optional_goal(goal)
        self.c_bar = validation.non_negative("c_bar", c_bar)
        self.w = validation.non_negative("w", w)
        self.n_restarts = validation.positive_int("n_restarts", n_restarts)
        if random_state is not None:
            random_state = validation.non_negative_int("random_state", random_state)
        self.random_state = random_state
        self.max_iter = validation.positive_int("max_iter", max_iter)
        if not isinstance(strict, (bool, np.bool_)):
            raise TypeError(f"strict must be a bool, got {strict!r}")
        self.strict = bool(strict)
        self.ds_: StabilizedDS | None = None
        self.clf_time_s_ = 0.0
        self.gp_time_s_ = 0.0

    def get_params(self) -> dict[str, Any]:
        """The constructor parameters (scikit-learn style)."""
        return {
            **self.gp_params,
            "n_components": self.n_components,
            "rho0": self.rho0,
            "kappa0": self.kappa0,
            "goal": None if self._goal is None else self._goal.copy(),
            "c_bar": self.c_bar,
            "w": self.w,
            "n_restarts": self.n_restarts,
            "random_state": self.random_state,
            "max_iter": self.max_iter,
            "strict": self.strict,
        }

    def _fitted(self) -> StabilizedDS:
        if self.ds_ is None:
            raise NotFittedError("CLFDM is not fitted yet; call fit(demonstrations) first")
        return self.ds_

    @property
    def goal(self) -> np.ndarray:
        return self._fitted().goal

    @property
    def dim(self) -> int:
        return self._fitted().dim

    @property
    def gpds_(self) -> GPDS:
        f = self._fitted().f
        assert isinstance(f, GPDS)
        return f

    @property
    def clf_(self) -> WSAQF:
        return self._fitted().clf

    def fit(self, demos: Any) -> CLFDM:
        """Learn ``f_orig`` and the CLF on all points of ``demos`` (replacing any earlier model)."""
        demo_list = as_demos(demos)
        t0 = time.perf_counter()
        gpds = GPDS(**self.gp_params, goal=self._goal, c_bar=self.c_bar).fit(demo_list)
        t1 = time.perf_counter()
        clf = learn_wsaqf(
            demo_list,
            self.n_components,
            gpds.goal,
            w=self.w,
            n_restarts=self.n_restarts,
            random_state=self.random_state,
            max_iter=self.max_iter,
            strict=self.strict,
        )
        t2 = time.perf_counter()
        self.ds_ = StabilizedDS(gpds, clf, self.rho0, self.kappa0)
        self.gp_time_s_, self.clf_time_s_ = t1 - t0, t2 - t1
        return self

    def partial_fit(self, demos: Any) -> CLFDM:
        """Add ``demos`` to ``f_orig`` (GP, Eq. cost with ``c_bar``); the CLF is not re-trained.

        On an unfitted model this is :meth:`fit`.
        """
        if self.ds_ is None:
            return self.fit(demos)
        t0 = time.perf_counter()
        self.gpds_.partial_fit(demos)
        self.gp_time_s_, self.clf_time_s_ = time.perf_counter() - t0, 0.0
        return self

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self._fitted()(x)

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        params = self.get_params()
        goal = params.pop("goal")
        config: dict[str, Any] = {"params": params, "ds": None}
        arrays: dict[str, np.ndarray] = {} if goal is None else {"goal": goal}
        if self.ds_ is not None:
            config["ds"], ds_arrays = persistence.pack(self.ds_, "ds")
            arrays.update(ds_arrays)
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> CLFDM:
        model = cls(**config["params"], goal=arrays.get("goal"))
        if config["ds"] is not None:
            model.ds_ = persistence.unpack(config["ds"], arrays, "ds")
        return model

    def __repr__(self) -> str:
        state = "unfitted" if self.ds_ is None else repr(self.ds_)
        return f"CLFDM(k={self.n_components}, {state})"


_RDS_KEYS = (
    "signal_variance",
    "squared_length_scale",
    "noise_variance",
    "c_bar",
    "alpha",
    "t_f",
    "s0",
)


@persistence.register("CLFDMRDS")
class CLFDMRDS:
    """The paper's Eq. (seds2_rds) learned incrementally: ``f_orig + u_CLF + s u_RDS`` (case 3).

    ``fit(demos)`` learns the base :class:`CLFDM` (GP and CLF) on ``demos`` and starts an empty RDS;
    ``partial_fit(demo)`` on a fitted model teaches RDS only (Eq. cost sparsity, fixed
    hyper-parameters), the GP and the CLF stay as they were; on an unfitted model it is ``fit``.
    Fitted, it is a :class:`~rds_gym.generators.MotionGenerator` (the RDS clock is its state).

    Parameters
    ----------
    base_params : keyword arguments of :class:`CLFDM`.
    rds_params : keyword arguments of :class:`~rds_gym.rds.RDS` among ``signal_variance``,
        ``squared_length_scale``, ``noise_variance``, ``c_bar``, ``alpha``, ``t_f``, ``s0``
        (default: the paper's Table II GP, ``t_f`` 10 s, RDS's own ``c_bar = 0``, i.e. every point;
        the paper's ``c_bar = 0.01 m/s`` is 10 in LASA's mm/s).
    """

    def __init__(self, base_params: dict | None = None, rds_params: dict | None = None) -> None:
        self.base_params = validation.options_mapping("base_params", base_params, tuple(CLFDM().get_params()))
        rds: dict[str, Any] = {**PAPER_GP, "t_f": 10.0}
        rds.update(validation.options_mapping("rds_params", rds_params, _RDS_KEYS))
        self.rds_params = rds
        CLFDM(**self.base_params)  # validate now, not at fit time
        RDS(_Placeholder(), **self.rds_params)
        self.rds_: RDS | None = None

    @classmethod
    def on_base(cls, base: CLFDM, rds_params: dict | None = None) -> CLFDMRDS:
        """A fitted model on an already fitted ``base`` (used as is, not copied), RDS without data."""
        if not isinstance(base, CLFDM):
            raise TypeError(f"base must be a CLFDM, got {type(base).__name__}")
        base._fitted()
        params = base.get_params()
        if params["goal"] is None:
            params.pop("goal")
        model = cls(params, rds_params)
        model.rds_ = RDS(base, **model.rds_params)
        return model

    def _fitted(self) -> RDS:
        if self.rds_ is None:
            raise NotFittedError("CLFDMRDS is not fitted yet; call fit(demonstrations) first")
        return self.rds_

    @property
    def base_(self) -> CLFDM:
        base = self._fitted().base_ds
        assert isinstance(base, CLFDM)
        return base

    @property
    def n_kept_(self) -> int:
        return self._fitted().n_kept_

    @property
    def n_offered_(self) -> int:
        return self._fitted().n_offered_

    def fit(self, demos: Any) -> CLFDMRDS:
        """Learn the base CLF-DM on ``demos``; RDS starts without data."""
        base = CLFDM(**self.base_params).fit(demos)
        self.rds_ = RDS(base, **self.rds_params)
        return self

    def partial_fit(self, demos: Any) -> CLFDMRDS:
        """Teach RDS the points of ``demos`` (sparsity rule); ``fit`` on an unfitted model."""
        if self.rds_ is None:
            return self.fit(demos)
        self.rds_.partial_fit(demos)
        return self

    # the motion-generator protocol, delegated to the RDS
    @property
    def goal(self) -> np.ndarray:
        return self._fitted().goal

    @property
    def dim(self) -> int:
        return self._fitted().dim

    @property
    def off_time(self) -> float:
        return self._fitted().off_time

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        return self._fitted().initial_state(x0)

    def velocity(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        return self._fitted().velocity(x, state)

    def advance(self, state: np.ndarray, dt: float, x: np.ndarray | None = None) -> np.ndarray:
        return self._fitted().advance(state, dt, x)

    def phase(self, state: np.ndarray) -> np.ndarray:
        return self._fitted().phase(state)

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        base = dict(self.base_params)
        arrays: dict[str, np.ndarray] = {}
        if base.get("goal") is not None:
            arrays["goal"] = np.asarray(base.pop("goal"), dtype=float)
        else:
            base.pop("goal", None)
        config: dict[str, Any] = {"base_params": base, "rds_params": dict(self.rds_params), "rds": None}
        if self.rds_ is not None:
            config["rds"], rds_arrays = persistence.pack(self.rds_, "rds")
            arrays.update(rds_arrays)
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> CLFDMRDS:
        base = dict(config["base_params"])
        if "goal" in arrays:
            base["goal"] = arrays["goal"]
        model = cls(base, config["rds_params"])
        if config["rds"] is not None:
            model.rds_ = persistence.unpack(config["rds"], arrays, "rds")
        return model

    def __repr__(self) -> str:
        return f"CLFDMRDS({'unfitted' if self.rds_ is None else repr(self.rds_)})"


class _Placeholder:
    """A 1-D stable DS used only to validate RDS settings before the base is learned."""

    goal = np.zeros(1)
    dim = 1

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return -np.asarray(x, dtype=float)


def _build_clfdm(dim: int, goal: np.ndarray, **params: Any) -> CLFDM:
    return CLFDM(goal=goal, **params)


def _build_clfdm_rds(dim: int, goal: np.ndarray, base_params: dict, rds_params: dict) -> CLFDMRDS:
    return CLFDMRDS({**base_params, "goal": goal}, rds_params)


@cache
def registry_entries() -> tuple[Any, ...]:
    """This module's method-registry entries (GP+CLFDM, GP+CLFDM+RDS), registered by rds_gym.methods."""
    from rds_gym.methods import Method  # late: methods imports the ds package

    base_defaults = {k: v for k, v in CLFDM().get_params().items() if k != "goal"}
    return (
        Method(
            name="GP+CLFDM",
            summary="SEDS II: a GP DS stabilised by a learned WSAQF CLF (paper Sec. V-B; partial_fit "
            "adds to the GP, the CLF is kept)",
            build=_build_clfdm,
            defaults=base_defaults,
            incremental=True,
        ),
        Method(
            name="GP+CLFDM+RDS",
            summary="SEDS II on a GP with RDS learned incrementally on later demonstrations (paper Eq. "
            "seds2_rds, Sec. V-B case 3)",
            build=_build_clfdm_rds,
            defaults={"base_params": base_defaults, "rds_params": {**PAPER_GP, "t_f": 10.0}},
            incremental=True,
        ),
    )
