"""Reshaped Dynamical Systems (paper Sec. II-III): ``xdot = f(x) + s u(x)`` with the clock ``s``.

``u`` is a Gaussian process trained on ``(x_d, xdot_d - f(x_d))`` (Eq. train_ds), either in batch
(:meth:`RDS.fit`) or incrementally with the sparsity rule of Eq. (cost) (:meth:`RDS.partial_fit`).
An RDS is a :class:`~rds_gym.generators.base.MotionGenerator` (its state is the clock time of each
instance), not a :class:`~rds_gym.ds.DynamicalSystem`: it is not autonomous.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.generators.clock import Clock
from rds_gym.generators.reshaping import Offer, Reshaping, sparse_update, truncate
from rds_gym.gp import GaussianProcess
from rds_gym.learner import as_demos, demo_arrays

__all__ = ["RDS"]


@persistence.register("RDS")
class RDS(Reshaping):
    """A reshaped DS ``xdot = f(x) + s u(x)``, ``sdot = alpha (s_hat - s)`` (paper Eqs. resh_ds_2, clock).

    Globally asymptotically stable whenever the base system is (Theorem 1): ``s`` decays to 0 after
    ``t_f`` whatever ``u`` is, so every rollout ends on the base system's goal.

    Parameters
    ----------
    base_ds : the original system ``f``: a :class:`~rds_gym.ds.DynamicalSystem`, or a
        :class:`~rds_gym.generators.base.MotionGenerator` (e.g. another RDS: reshaping it again; its
        training targets are then taken with the base at its initial state, ``s = 1``).
    signal_variance, squared_length_scale, noise_variance : the GP hyper-parameters σ_k², l, σ_n² of
        Eq. (se_rbf); the paper's ``l`` multiplies the squared distance, so it is a *squared* length
        (units of x²; scikit-learn's ``length_scale`` is ``sqrt(l)``).
    c_bar : sparsity threshold of Eq. (cost), in velocity units; ``partial_fit`` keeps a point only
        if the current prediction misses its target by more than ``c_bar``.
    alpha, t_f, s0 : the clock (see :class:`rds_gym.generators.clock.Clock`).
    optimize_hyperparameters : if true, :meth:`fit` first maximises the GP's log marginal likelihood
        on the training data (paper Sec. V-A); ``partial_fit`` always keeps them fixed.
    n_restarts, random_state : for that optimisation.
    relative_length_bounds : ``(low, high)`` bounds of the optimised length ``sqrt(l)`` as fractions
        of the diagonal of the training inputs' bounding box. Bounding it keeps the GP local, as
        the method needs (``u -> 0`` away from the demonstrations, paper Sec. III-B): unbounded,
        the likelihood sometimes prefers a length far larger than the data, a near-global ``u``.
    fit_base : if true, ``base_ds`` is a learner (e.g. an unfitted :class:`~rds_gym.ds.seds.SEDS`)
        that :meth:`fit` first fits on the same demonstrations (a copy; the object passed in is
        left unfitted), then RDS reshapes it: "SEDS + RDS" as one learner. ``partial_fit`` never
        refits the base.

    Attributes
    ----------
    gp_ : the fitted :class:`~rds_gym.gp.GaussianProcess` (``None`` until data is given).
    n_kept_, n_offered_ : points kept / offered by the last ``fit`` or ``partial_fit`` call.
    """

    def __init__(
        self,
        base_ds: Any,
        *,
        signal_variance: float = 1.0,
        squared_length_scale: float = 1.0,
        noise_variance: float = 0.1,
        c_bar: float = 0.0,
        alpha: float = 10.0,
        t_f: float = 10.0,
        s0: float = 1.0,
        optimize_hyperparameters: bool = False,
        n_restarts: int = 3,
        random_state: int | None = 0,
        relative_length_bounds: tuple[float, float] = (0.1, 0.3),
        fit_base: bool = False,
        **unknown: Any,
    ):
        super().__init__(
            base_ds,
            signal_variance=signal_variance,
            squared_length_scale=squared_length_scale,
            noise_variance=noise_variance,
            c_bar=c_bar,
            optimize_hyperparameters=optimize_hyperparameters,
            n_restarts=n_restarts,
            random_state=random_state,
            relative_length_bounds=relative_length_bounds,
            fit_base=fit_base,
            unknown=unknown,
        )
        self.clock = Clock(alpha=alpha, t_f=t_f, s0=s0)
        self.gp_: GaussianProcess | None = None
        self.n_kept_ = 0
        self.n_offered_ = 0

    def get_params(self) -> dict[str, Any]:
        """Every constructor parameter (scikit-learn style)."""
        params = self._shared_params()
        params.update(alpha=self.clock.alpha, t_f=self.clock.t_f, s0=self.clock.s0)
        return params

    # -- the paper's quantities ----------------------------------------------------------------
    @property
    def alpha(self) -> float:
        return self.clock.alpha

    @property
    def t_f(self) -> float:
        return self.clock.t_f

    @property
    def n_train(self) -> int:
        return 0 if self.gp_ is None else int(self.gp_.n_train_)

    def training_data(self, demos: Any) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (train_ds): inputs ``x_d`` and targets ``xdot_d - f(x_d)`` of all given demonstrations."""
        xs, ys = [], []
        for demo in as_demos(demos):
            pos, vel = demo_arrays(demo, self.dim)
            xs.append(pos)
            ys.append(vel - self._f(pos))
        return np.concatenate(xs), np.concatenate(ys)

    def reshaping_input(self, x: np.ndarray) -> np.ndarray:
        """``u(x)``, the GP mean; zero before any demonstration was given.

        ``x`` is ``(N, d)`` or a single ``(d,)`` point; a single point (or ``(1, d)``) takes the GP's
        fast path (this is the control-loop call).
        """
        pts, single = validation.points(x, self.dim)
        u = self._u(pts)
        return u[0] if single else u

    def _u(self, pts: np.ndarray) -> np.ndarray:
        # Unchecked (N, d) version for callers that validated already.
        return np.zeros_like(pts) if self.gp_ is None else self.gp_.predict(pts)

    def reshaped_velocity(self, x: np.ndarray, s: float | np.ndarray = 1.0) -> np.ndarray:
        """Eq. (resh_ds_2): ``f(x) + s u(x)``; ``s`` in ``[0, 1]``, a scalar or one value per row of ``x``."""
        pts, single = validation.points(x, self.dim)
        s_arr = validation.finite_array("s", s)
        if s_arr.ndim > 1 or (s_arr.ndim == 1 and s_arr.shape[0] != pts.shape[0]):
            raise ValueError(
                f"s must be a scalar or have one value per point ({pts.shape[0]}), got {s_arr.shape}"
            )
        if np.any((s_arr < 0) | (s_arr > 1)):
            raise ValueError(f"the clock s must lie in [0, 1], got {s!r}")
        s_col = s_arr[:, None] if s_arr.ndim == 1 else s_arr
        v = self._f(pts) + s_col * self._u(pts)
        return v[0] if single else v

    # -- the motion-generator protocol: the state of an instance is [t, base state...] ---------
    @property
    def off_time(self) -> float:
        return max(self.clock.t_f, float(self.base.off_time))

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        pts, _ = validation.points(x0, self.dim, "x0")
        return np.hstack([np.zeros((pts.shape[0], 1)), self.base.initial_state(pts)])

    def velocity(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The reshaped velocity of each instance at its own clock time ``state[:, 0]``."""
        pts, single = validation.points(x, self.dim)
        st = np.atleast_2d(np.asarray(state, dtype=float))
        if st.shape[0] != pts.shape[0] or st.shape[1] < 1:
            raise ValueError(f"state must have one row per point ({pts.shape[0]}), got shape {st.shape}")
        s = self.clock.value(st[:, 0])
        v = self.base.velocity(pts, st[:, 1:]) + s[:, None] * self._u(pts)
        return v[0] if single else v

    def advance(self, state: np.ndarray, dt: float, x: np.ndarray | None = None) -> np.ndarray:
        st = np.atleast_2d(np.asarray(state, dtype=float))
        out = np.empty_like(st)
        out[:, 0] = st[:, 0] + dt
        out[:, 1:] = self.base.advance(st[:, 1:], dt, x)
        return out

    def phase(self, state: np.ndarray) -> np.ndarray:
        """The clock ``s`` of each instance."""
        return np.asarray(self.clock.value(np.atleast_2d(np.asarray(state, dtype=float))[:, 0]), dtype=float)

    # -- learning -------------------------------------------------------------------------------
    def fit(self, demos: Any) -> RDS:
        """Learn ``u`` from all points of ``demos`` (no sparsity), replacing any previous data.

        Atomic: if anything fails, the model is left as it was.
        """
        old = self._fit_base_on(demos) if self.fit_base else None
        try:
            X, Y = self.training_data(demos)
            gp = self._fit_gp(X, Y)
        except BaseException:
            if old is not None:
                self._restore_base(old)
            raise
        self.gp_ = gp
        self.n_kept_ = self.n_offered_ = X.shape[0]
        return self

    def partial_fit(self, demos: Any, first_point: str = "threshold") -> RDS:
        """Add demonstration points one by one with the sparsity rule of Eq. (cost).

        A point ``(x, y = xdot - f(x))`` enters the training set only if
        ``|y - u_hat(x)| > c_bar``, where ``u_hat`` is the prediction from the points already kept
        (the hyper-parameters stay fixed). ``n_kept_`` / ``n_offered_`` report the outcome.
        ``first_point``: the rule for a point offered to an *empty* GP. ``"threshold"`` (default) is
        the paper's Eq. (cost) with ``u_hat = 0`` (no data, the GP's prior mean): kept only if
        ``|y| > c_bar``. ``"always"`` is the authors' MATLAB code: the first point of an empty GP is
        kept whatever its target.
        Atomic: if adding some point fails, the points added by this call are removed again and
        the counters are unchanged. With ``fit_base`` and an unfitted base, the first call fits the
        base on its demonstrations first (later calls never refit it).
        """
        if self._base is None:
            self._fit_base_on(demos)
        X, Y = self.training_data(demos)
        old = self.gp_
        n_before = 0 if old is None else old.n_train_
        gp = old if old is not None else self._new_gp()
        validation.choice("first_point", first_point, ["threshold", "always"])
        kept = sparse_update(
            (Offer(x, y) for x, y in zip(X, Y, strict=True)),
            c_bar=self.c_bar,
            predict=lambda offer: gp.predict(offer.x),
            add=lambda offer: gp.add(offer.x, offer.y),
            rollback=lambda: truncate(old, n_before),
            empty=old is None,
            first_point=first_point,
        )
        if old is not None or kept:
            self.gp_ = gp
        self.n_kept_, self.n_offered_ = kept, X.shape[0]
        return self

    # -- persistence ----------------------------------------------------------------------------
    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        base_cfg, arrays = persistence.pack(self.base_ds, "base")
        config: dict[str, Any] = {
            "params": self._params_state(),
            "base": base_cfg,
            "fitted_hyperparameters": None if self.gp_ is None else self.gp_.get_params(),
            "n_kept": self.n_kept_,
            "n_offered": self.n_offered_,
        }
        if self.gp_ is not None:
            arrays["X"] = np.asarray(self.gp_.X_train_, dtype=float)
            arrays["Y"] = np.asarray(self.gp_.Y_train_, dtype=float).reshape(arrays["X"].shape[0], -1)
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> RDS:
        base = persistence.unpack(config["base"], arrays, "base")
        model = cls(base, **cls._params_from_state(config["params"]))
        if model.fit_base and config["fitted_hyperparameters"] is not None:
            model._load_fitted_base(base)  # saved after fit: the base is the fitted one
        fitted = config["fitted_hyperparameters"]
        if fitted is not None:
            gp = GaussianProcess(**fitted)
            gp.fit(arrays["X"], arrays["Y"])
            model.gp_ = gp
        model.n_kept_ = validation.non_negative_int("n_kept", config["n_kept"])
        model.n_offered_ = validation.non_negative_int("n_offered", config["n_offered"])
        return model

    def __repr__(self) -> str:
        return f"RDS(base_ds={self.base_ds!r}, c_bar={self.c_bar}, {self.clock!r}, n_train={self.n_train})"
