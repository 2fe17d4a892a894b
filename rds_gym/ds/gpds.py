"""``f_orig``: a Gaussian-process dynamical system, the possibly unstable DS that CLF-DM stabilises
(paper Sec. V-B, Eq. seds2_rds), grown point by point (:meth:`GPDS.partial_fit`, paper Sec. III-C)."""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.gp import GaussianProcess, NotFittedError
from rds_gym.gp.sparse import Offer, sparse_update, truncate
from rds_gym.learner import stack_demos

__all__ = ["GPDS", "PAPER_GP", "check_gp_params", "optional_goal"]

PAPER_GP = {"signal_variance": 1.0, "squared_length_scale": 3.0, "noise_variance": 0.4}
"""The paper's Table II (multi-model experiment): the original GP's (and RDS's) hyper-parameters."""


def check_gp_params(signal_variance: Any, squared_length_scale: Any, noise_variance: Any) -> dict:
    return {
        "signal_variance": validation.positive("signal_variance", signal_variance),
        "squared_length_scale": validation.positive("squared_length_scale", squared_length_scale),
        "noise_variance": validation.positive("noise_variance", noise_variance),
    }


def optional_goal(goal: Any) -> np.ndarray | None:
    if goal is None:
        return None
    g = validation.finite_array("goal", goal, ndim=1)
    if g.size == 0:
        raise ValueError("goal must be a non-empty vector")
    return g.copy()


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
        self.hyperparameters = check_gp_params(signal_variance, squared_length_scale, noise_variance)
        self._goal = optional_goal(goal)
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
        X, Y, d = stack_demos(demos, None if self._goal is None else self._goal.size)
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

        def rollback() -> None:
            truncate(old, n_before)
            self._refresh()

        kept = sparse_update(
            (Offer(x, y, t) for x, y, t in zip(X, Y, T, strict=True)),
            c_bar=self.c_bar,
            # c_bar = 0 adds every point (no prediction); the k(x, goal) column is not compared
            predict=(lambda offer: np.asarray(gp.predict(offer.x))[:d]) if self.c_bar > 0 else None,
            add=lambda offer: gp.add(offer.x, offer.target),
            rollback=rollback,
            empty=old is None,
            first_point="always",
        )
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
