"""SEDS II / CLF-DM on a Gaussian-process DS (Khansari-Zadeh & Billard, RAS 2014; paper Sec. V-B) as one
learner: :class:`CLFDM` learns ``f_orig`` (:class:`~rds_gym.ds.gpds.GPDS`) and the CLF
(:func:`~rds_gym.ds.wsaqf_learning.learn_wsaqf`); fitted, it is their
:class:`~rds_gym.ds.stabilized.StabilizedDS`, globally asymptotically stable at the goal.

``partial_fit`` adds to the GP only, the CLF kept (the paper's case 1); re-training the CLF is ``fit`` on
all demonstrations (case 2). The paper's case 3 (RDS on top, Eq. seds2_rds) is
:class:`rds_gym.generators.clfdm_rds.CLFDMRDS`.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.ds.gpds import GPDS, PAPER_GP, check_gp_params, optional_goal
from rds_gym.ds.stabilized import DEFAULT_KAPPA0, DEFAULT_RHO0, StabilizedDS
from rds_gym.ds.wsaqf import WSAQF
from rds_gym.ds.wsaqf_learning import DEFAULT_W, PAPER_N_COMPONENTS, learn_wsaqf
from rds_gym.gp import NotFittedError
from rds_gym.learner import as_demos

__all__ = ["CLFDM"]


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
        max_iter: int = 1000,
        strict: bool = True,
    ) -> None:
        self.gp_params = check_gp_params(signal_variance, squared_length_scale, noise_variance)
        self.n_components = validation.non_negative_int("n_components", n_components)
        self.rho0 = validation.positive("rho0", rho0)
        self.kappa0 = validation.positive("kappa0", kappa0)
        self._goal = optional_goal(goal)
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

    def fit(self, demos: Any, clf: WSAQF | None = None) -> CLFDM:
        """Learn ``f_orig`` and the CLF on all points of ``demos`` (replacing any earlier model).

        ``clf``: a CLF learned before (e.g. loaded from a committed model file) to use instead of
        learning one; only the GP is then fitted. It must have this model's ``n_components``, the
        demonstrations' dimension and the goal.
        """
        demo_list = as_demos(demos)
        t0 = time.perf_counter()
        gpds = GPDS(**self.gp_params, goal=self._goal, c_bar=self.c_bar).fit(demo_list)
        t1 = time.perf_counter()
        if clf is not None:
            if not isinstance(clf, WSAQF):
                raise TypeError(f"clf must be a WSAQF, got {type(clf).__name__}")
            if clf.n_components != self.n_components:
                raise ValueError(f"clf has k={clf.n_components}, this model k={self.n_components}")
            # StabilizedDS checks the dimension and the goal against the GP's
        else:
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
