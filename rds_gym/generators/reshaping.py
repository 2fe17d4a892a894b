"""What RDS and LMDS share: a learned correction of a base system ``f`` by Gaussian processes.

Both take a base system (a :class:`~rds_gym.ds.DynamicalSystem` or a motion generator, or with
``fit_base=True`` an unfitted learner such as :class:`~rds_gym.ds.seds.SEDS` that :meth:`fit` fits
first), the same GP settings (the paper's Eq. se_rbf hyper-parameters, maximum likelihood with the
length bounded relative to the data's extent), the same sparsity threshold ``c_bar`` for
``partial_fit``, and the same atomic updates (the loop :func:`~rds_gym.gp.sparse.sparse_update`,
re-exported here, which GP-DS uses too). :class:`Reshaping` holds that skeleton once; RDS
(:mod:`rds_gym.generators.rds`) and LMDS (:mod:`rds_gym.generators.lmds`) add what they learn and how
they combine it with ``f``.

Naming: ``base_ds`` is what was passed (the learner itself with ``fit_base``, the fitted copy after
``fit``); :attr:`Reshaping.base` is the base as a motion generator (an error before a ``fit_base``
learner is fitted).
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.generators.base import MotionGenerator, as_generator
from rds_gym.generators.integrate import RolloutMixin
from rds_gym.gp import GaussianProcess
from rds_gym.gp.sparse import Offer, sparse_update, truncate
from rds_gym.learner import as_demos

__all__ = [
    "Reshaping",
    "bounds_pair",
    "SIGNAL_VARIANCE_BOUNDS",
    "NOISE_VARIANCE_BOUNDS",
    "Offer",
    "sparse_update",
    "truncate",
]

SIGNAL_VARIANCE_BOUNDS = (1e-4, 1e8)
"""Maximum likelihood's box for the signal variance σ_k² (a subclass may lower the top, as LMDS does)."""
NOISE_VARIANCE_BOUNDS = (1e-6, 1e6)
"""Maximum likelihood's box for the noise variance σ_n²."""


def bounds_pair(name: str, value: Any) -> tuple[float, float]:
    """A ``(low, high)`` pair of positive floats (the order is the caller's to check)."""
    try:
        lo_raw, hi_raw = value
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a (low, high) pair, got {value!r}") from None
    return validation.positive(f"{name}[0]", lo_raw), validation.positive(f"{name}[1]", hi_raw)


def _flag(name: str, value: Any) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be a bool, got {value!r}")
    return bool(value)


class Reshaping(persistence.Saveable, RolloutMixin):
    """The shared skeleton of RDS and LMDS (see the module docs); not used on its own."""

    def __init__(
        self,
        base_ds: Any,
        *,
        signal_variance: float,
        squared_length_scale: float,
        noise_variance: float,
        c_bar: float,
        optimize_hyperparameters: bool,
        n_restarts: int,
        random_state: int | None,
        relative_length_bounds: tuple[float, float],
        fit_base: bool,
        unknown: dict[str, Any],
    ) -> None:
        name = type(self).__name__
        if "length_scale" in unknown:
            raise TypeError(
                f"{name}(length_scale=...) was renamed: pass squared_length_scale= (the paper's l, a squared "
                "length; scikit-learn's length_scale is its square root)"
            )
        if unknown:
            raise TypeError(f"{name} got unexpected keyword arguments {sorted(unknown)}")
        self.fit_base = _flag("fit_base", fit_base)
        self.base_ds = base_ds
        if self.fit_base and not callable(getattr(base_ds, "fit", None)):
            raise TypeError(f"fit_base=True needs a learner with fit(demos), got {type(base_ds).__name__}")
        # With fit_base the base is a learner that fit() fits: it is no generator before that.
        self._base: MotionGenerator | None = None if self.fit_base else as_generator(base_ds)
        self.c_bar = validation.non_negative("c_bar", c_bar)
        self.optimize_hyperparameters = _flag("optimize_hyperparameters", optimize_hyperparameters)
        self.n_restarts = validation.non_negative_int("n_restarts", n_restarts)
        if random_state is not None:
            random_state = validation.non_negative_int("random_state", random_state)
        self.random_state = random_state
        lo, hi = bounds_pair("relative_length_bounds", relative_length_bounds)
        if not lo < hi:
            raise ValueError(
                f"relative_length_bounds must satisfy low < high, got {relative_length_bounds!r}"
            )
        self.relative_length_bounds = (lo, hi)
        self.hyperparameters = {
            "signal_variance": validation.positive("signal_variance", signal_variance),
            "squared_length_scale": validation.positive("squared_length_scale", squared_length_scale),
            "noise_variance": validation.positive("noise_variance", noise_variance),
        }

    def _shared_params(self) -> dict[str, Any]:
        return {
            "base_ds": self.base_ds,
            **self.hyperparameters,
            "c_bar": self.c_bar,
            "optimize_hyperparameters": self.optimize_hyperparameters,
            "n_restarts": self.n_restarts,
            "random_state": self.random_state,
            "relative_length_bounds": self.relative_length_bounds,
            "fit_base": self.fit_base,
        }

    # -- the base system ----------------------------------------------------------------------
    @property
    def base(self) -> MotionGenerator:
        """The base system as a motion generator."""
        if self._base is None:
            raise ValueError(
                f"this {type(self).__name__} fits its base system in fit() (fit_base=True): call fit first"
            )
        return self._base

    @property
    def dim(self) -> int:
        return int(self.base.dim)

    @property
    def goal(self) -> np.ndarray:
        return np.asarray(self.base.goal, dtype=float)

    def _f(self, pts: np.ndarray) -> np.ndarray:
        base = self.base
        return np.asarray(base.velocity(pts, base.initial_state(pts)), dtype=float)

    def base_velocity(self, x: np.ndarray) -> np.ndarray:
        """``f(x)``: the base system's velocity (a generator base at its initial state)."""
        pts, single = validation.points(x, self.dim)
        v = self._f(pts)
        return v[0] if single else v

    def _fit_base_on(self, demos: Any) -> tuple[Any, MotionGenerator | None]:
        """Fit a copy of the base learner on ``demos`` and use it; returns what to restore on failure.

        On a copy: a failed fit leaves the learner and the caller's base object as they were."""
        old = self.base_ds, self._base
        fitted = copy.deepcopy(self.base_ds).fit(as_demos(demos))
        self.base_ds, self._base = fitted, as_generator(fitted)
        return old

    def _restore_base(self, old: tuple[Any, MotionGenerator | None]) -> None:
        self.base_ds, self._base = old

    def _load_fitted_base(self, base: Any) -> None:
        """After loading a model saved once fitted: ``base`` is the fitted base learner."""
        self._base = as_generator(base)

    # -- the GPs --------------------------------------------------------------------------------
    def _new_gp(self) -> GaussianProcess:
        return GaussianProcess(**self.hyperparameters)

    def _fit_gp(
        self, X: np.ndarray, Y: np.ndarray, max_signal_variance: float = SIGNAL_VARIANCE_BOUNDS[1]
    ) -> GaussianProcess:
        """A GP on ``(X, Y)``: maximum likelihood in the box (the length ``sqrt(l)`` within
        ``relative_length_bounds`` × the diagonal of ``X``'s bounding box) if
        ``optimize_hyperparameters``, else with the given hyper-parameters."""
        gp = self._new_gp()
        if not self.optimize_hyperparameters:
            return gp.fit(X, Y)
        extent = float(np.linalg.norm(np.ptp(X, axis=0)))
        if extent == 0.0:
            raise ValueError("cannot optimise the length scale: all demonstration points coincide")
        lo, hi = self.relative_length_bounds
        bounds = (
            (SIGNAL_VARIANCE_BOUNDS[0], max_signal_variance),
            ((lo * extent) ** 2, (hi * extent) ** 2),
            NOISE_VARIANCE_BOUNDS,
        )
        gp.optimize_hyperparameters(
            X, Y, n_restarts=self.n_restarts, bounds=bounds, random_state=self.random_state
        )
        return gp

    def _params_state(self) -> dict[str, Any]:
        """The constructor parameters but the base, JSON-ready (pairs as lists)."""
        params = {k: v for k, v in self.get_params().items() if k != "base_ds"}
        for key, value in params.items():
            if isinstance(value, tuple):
                params[key] = list(value)
        return params

    @staticmethod
    def _params_from_state(params: dict[str, Any]) -> dict[str, Any]:
        """:meth:`_params_state` read back (lists to the pairs they were)."""
        return {k: tuple(v) if isinstance(v, list) else v for k, v in dict(params).items()}

    def get_params(self) -> dict[str, Any]:
        """Every constructor parameter (scikit-learn style)."""
        raise NotImplementedError(f"{type(self).__name__} must define get_params")
