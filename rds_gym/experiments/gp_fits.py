"""How Table I's GPs are fitted under the readings of the paper's "maximizing the marginal
log-likelihood" (Sec. V-A) that ``rds-gym reproduce gp-readings`` scores, and what a fitted learner's GPs
are: GPML's optimiser :func:`minimize` (a port of Rasmussen's ``minimize.m``), the ``gpml`` rule
(:func:`gpml_hyperparameters`), one GP per output (:class:`PerOutputGP`), a fitted learner's GPs refitted
under a reading (:func:`refit_gps`), and each GP's hyper-parameters (:func:`gp_summary`,
:func:`gp_lengths`).

The readings, their sources in the authors' MATLAB and the rules fixed before scoring are described in
:mod:`rds_gym.experiments.gp_readings`; the Table I rows that use them in
:mod:`rds_gym.experiments.table_i` (``GP_REGIMES``, ``REFIT_READINGS``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from rds_gym.generators.lmds import LMDS
from rds_gym.generators.rds import RDS
from rds_gym.generators.reshaping import SIGNAL_VARIANCE_BOUNDS
from rds_gym.gp import GaussianProcess
from rds_gym.gp.kernel import sq_dists
from rds_gym.gp.likelihood import log_marginal_likelihood
from rds_gym.learner import as_demos

GPML_START = np.array([np.log(2.0), np.log(np.sqrt(1.0)), np.log(np.sqrt(0.3))])
"""The authors' ``logtheta`` (``main_LASA.m``) as GPML reads it: ``[log ell, log sigma_f, log sigma_n]``."""
GPML_LENGTH = -100
"""``minimize``'s ``length``: negative = at most that many function evaluations."""

READINGS = ("gpml", "gpml, per output", "ml, per output")


def minimize(
    f: Callable[[np.ndarray], tuple[float, np.ndarray]], X: np.ndarray, length: int, red: float = 1.0
) -> tuple[np.ndarray, list[float], int]:
    """Rasmussen's ``minimize.m`` (GPML): conjugate gradients with a Wolfe-Powell line search.

    ``f(X) -> (value, gradient)``; ``length > 0``: at most that many line searches, ``< 0``: at most
    ``-length`` function evaluations. Returns the best point, the values after each line search and
    the count used. A line-by-line port of the MATLAB (2001-2006 versions).
    """
    INT, EXT, MAX, RATIO, SIG = 0.1, 3.0, 20, 10.0, 0.1
    RHO = SIG / 2
    realmin = np.finfo(float).tiny
    X = np.asarray(X, dtype=float).copy()
    i = 0
    ls_failed = False
    f0, df0 = f(X)
    fX = [f0]
    i += length < 0
    s = -df0
    d0 = -float(s @ s)
    x3 = red / (1 - d0)
    while i < abs(length):
        i += length > 0
        X0, F0, dF0 = X.copy(), f0, df0.copy()
        M = MAX if length > 0 else min(MAX, -length - i)
        while True:
            x2, f2, d2, f3, df3 = 0.0, f0, d0, f0, df0.copy()
            success = False
            while not success and M > 0:
                M -= 1
                i += length < 0
                f3, df3 = f(X + x3 * s)
                if np.isfinite(f3) and np.all(np.isfinite(df3)):
                    success = True
                else:
                    x3 = (x2 + x3) / 2
            if f3 < F0:
                X0, F0, dF0 = X + x3 * s, f3, df3.copy()
            d3 = float(df3 @ s)
            if d3 > SIG * d0 or f3 > f0 + x3 * RHO * d0 or M == 0:
                break
            x1, f1, d1 = x2, f2, d2
            x2, f2, d2 = x3, f3, d3
            A = 6 * (f1 - f2) + 3 * (d2 + d1) * (x2 - x1)
            B = 3 * (f2 - f1) - (2 * d1 + d2) * (x2 - x1)
            disc = B * B - A * d1 * (x2 - x1)
            den = B + np.sqrt(disc) if disc >= 0 else np.nan
            x3 = x1 - d1 * (x2 - x1) ** 2 / den if den not in (0.0,) and np.isfinite(den) else np.nan
            if not np.isfinite(x3) or x3 < 0:
                x3 = x2 * EXT
            elif x3 > x2 * EXT:
                x3 = x2 * EXT
            elif x3 < x2 + INT * (x2 - x1):
                x3 = x2 + INT * (x2 - x1)
        x4 = f4 = d4 = np.nan
        while (abs(d3) > -SIG * d0 or f3 > f0 + x3 * RHO * d0) and M > 0:
            if d3 > 0 or f3 > f0 + x3 * RHO * d0:
                x4, f4, d4 = x3, f3, d3
            else:
                x2, f2, d2 = x3, f3, d3
            if f4 > f0:
                x3 = x2 - (0.5 * d2 * (x4 - x2) ** 2) / (f4 - f2 - d2 * (x4 - x2))
            else:
                A = 6 * (f2 - f4) / (x4 - x2) + 3 * (d4 + d2)
                B = 3 * (f4 - f2) - (2 * d2 + d4) * (x4 - x2)
                disc = B * B - A * d2 * (x4 - x2) ** 2
                x3 = x2 + (np.sqrt(disc) - B) / A if disc >= 0 and A != 0 else np.nan
            if not np.isfinite(x3):
                x3 = (x2 + x4) / 2
            x3 = max(min(x3, x4 - INT * (x4 - x2)), x2 + INT * (x4 - x2))
            f3, df3 = f(X + x3 * s)
            if f3 < F0:
                X0, F0, dF0 = X + x3 * s, f3, df3.copy()
            M -= 1
            i += length < 0
            d3 = float(df3 @ s)
        if abs(d3) < -SIG * d0 and f3 < f0 + x3 * RHO * d0:
            X = X + x3 * s
            f0 = f3
            fX.append(f0)
            s = (float(df3 @ df3) - float(df0 @ df3)) / float(df0 @ df0) * s - df3
            df0 = df3
            d3 = d0
            d0 = float(df0 @ s)
            if d0 > 0:
                s = -df0
                d0 = -float(s @ s)
            x3 = x3 * min(RATIO, d3 / (d0 - realmin))
            ls_failed = False
        else:
            X, f0, df0 = X0, F0, dF0
            if ls_failed or i > abs(length):
                break
            s = -df0
            d0 = -float(s @ s)
            x3 = 1 / (1 - d0)
            ls_failed = True
    return X, fX, i


def _gpml_objective(X: np.ndarray, Y: np.ndarray) -> Callable[[np.ndarray], tuple[float, np.ndarray]]:
    """``phi = [log ell, log sigma_f, log sigma_n] -> (-LML, -dLML/dphi)`` (GPML's ``gpr`` output)."""
    D = sq_dists(X, X)

    def f(phi: np.ndarray) -> tuple[float, np.ndarray]:
        # rds-gym's theta = log([sigma_f², l, sigma_n²]) = 2 [phi_1, phi_0, phi_2]
        theta = 2.0 * np.array([phi[1], phi[0], phi[2]])
        lml, grad = log_marginal_likelihood(theta, D, Y, 0.0, True)
        if not np.isfinite(lml):
            return np.inf, np.full(3, np.nan)
        g = 2.0 * np.array([grad[1], grad[0], grad[2]])
        return -lml, -g

    return f


def gpml_hyperparameters(
    X: np.ndarray, Y: np.ndarray, length: int = GPML_LENGTH
) -> tuple[dict[str, float], int]:
    """The ``gpml`` rule on ``(X, Y)`` (``Y`` ``(n, m)``: the outputs share the hyper-parameters):
    the hyper-parameters :func:`minimize` ends at, and the function evaluations it used."""
    X = np.asarray(X, dtype=float)
    phi, _, used = minimize(
        _gpml_objective(X, np.asarray(Y, dtype=float).reshape(len(X), -1)), GPML_START, length
    )
    hp = {
        "signal_variance": float(np.exp(2 * phi[1])),
        "squared_length_scale": float(np.exp(2 * phi[0])),
        "noise_variance": float(np.exp(2 * phi[2])),
    }
    return hp, int(used)


def _gpml_gp(X: np.ndarray, Y: np.ndarray) -> GaussianProcess:
    hp, used = gpml_hyperparameters(X, Y)
    gp = GaussianProcess(**hp).fit(X, Y)
    gp.gpml_evaluations_ = used  # type: ignore[attr-defined]
    return gp


class PerOutputGP:
    """One :class:`~rds_gym.gp.GaussianProcess` per output column, each with its own hyper-parameters;
    ``predict`` stacks their means (what RDS's ``u`` needs). ``kernel_`` / ``get_params``: output 0's."""

    def __init__(self, gps: list[GaussianProcess]) -> None:
        self.gps = gps

    def predict(self, X: Any) -> np.ndarray:
        cols = [
            np.asarray(gp.predict(X)).reshape(np.shape(X)[0] if np.ndim(X) == 2 else 1, -1) for gp in self.gps
        ]
        out = np.concatenate(cols, axis=1)
        return out if np.ndim(X) == 2 else out[0]

    @property
    def kernel_(self) -> Any:
        return self.gps[0].kernel_

    @property
    def n_train_(self) -> int:
        return self.gps[0].n_train_

    @property
    def X_train_(self) -> Any:
        return self.gps[0].X_train_

    def get_params(self) -> dict[str, Any]:
        return self.gps[0].get_params()

    def per_output_params(self) -> list[dict[str, Any]]:
        return [gp.get_params() for gp in self.gps]


def _gp(X: np.ndarray, Y: np.ndarray, reading: str, learner: Any, max_signal_variance: float) -> Any:
    Y = np.asarray(Y, dtype=float).reshape(len(X), -1)
    if reading == "gpml":
        return _gpml_gp(X, Y)
    if reading == "gpml, per output":
        gps = [_gpml_gp(X, Y[:, [j]]) for j in range(Y.shape[1])]
        return gps[0] if len(gps) == 1 else PerOutputGP(gps)
    if reading == "ml, per output":
        was = learner.optimize_hyperparameters
        learner.optimize_hyperparameters = True
        try:
            gps = [learner._fit_gp(X, Y[:, [j]], max_signal_variance) for j in range(Y.shape[1])]
        finally:
            learner.optimize_hyperparameters = was
        return gps[0] if len(gps) == 1 else PerOutputGP(gps)
    raise ValueError(f"unknown reading {reading!r}; one of {READINGS}")


def refit_gps(learner: Any, demos: Any, reading: str) -> Any:
    """Refit a fitted RDS / LMDS learner's GPs on its own training data under ``reading``."""
    if isinstance(learner, RDS):
        X, Y = learner.training_data(demos)
        learner.gp_ = _gp(X, Y, reading, learner, SIGNAL_VARIANCE_BOUNDS[1])
        return learner
    if isinstance(learner, LMDS):
        X, R, S, _ = learner._training_data(as_demos(demos))
        speed_max = float(np.log(max(learner.speed_ratio_bounds[1], 1 / learner.speed_ratio_bounds[0])) ** 2)
        learner.rotation_gp_ = _gp(X, R, reading, learner, np.pi**2)
        learner.speed_gp_ = _gp(X, S[:, None], reading, learner, speed_max)
        return learner
    raise TypeError(f"refit_gps needs an RDS or LMDS learner, got {type(learner).__name__}")


def _gp_parts(learner: Any) -> list[tuple[str, Any]]:
    out = []
    for attr in ("gp_", "rotation_gp_", "speed_gp_"):
        gp = getattr(learner, attr, None)
        if gp is not None:
            parts = getattr(gp, "gps", None)
            name = attr.rstrip("_")
            out += [(name, gp)] if parts is None else [(f"{name}[{j}]", g) for j, g in enumerate(parts)]
    return out


def gp_summary(learner: Any) -> str:
    """Each GP of a fitted learner: ``name:l=..:sf2=..:sn2=..[:evals=..]`` (l in mm², GPML's
    function evaluations when the ``gpml`` rule fitted it)."""
    items = []
    for name, gp in _gp_parts(learner):
        p = gp.get_params()
        sq_len, sf2, sn2 = p["squared_length_scale"], p["signal_variance"], p["noise_variance"]
        text = f"{name}:l={sq_len:.4g}:sf2={sf2:.4g}:sn2={sn2:.4g}"
        used = getattr(gp, "gpml_evaluations_", None)
        items.append(text + (f":evals={used}" if used is not None else ""))
    return " ".join(items)


def gp_lengths(learner: Any, regime: str = "") -> list[dict[str, Any]]:
    """Each GP of a fitted learner: its name, fitted length ``sqrt(l)`` and whether a length bound binds.

    ``binds`` is ``"low"`` / ``"high"`` when the length lies within 0.1 % of that end of its
    optimisation bounds, ``"none"`` when inside, ``"fixed"`` when the hyper-parameters were not optimised.
    """
    out = []
    optimised = bool(getattr(learner, "optimize_hyperparameters", False))
    for name, gp in _gp_parts(learner):
        kern = gp.kernel_
        length = float(kern.length)
        lo, hi = (float(np.sqrt(b)) for b in kern.bounds[1])
        if regime in ("gpml", "gpml, per output"):
            binds = "unbounded"  # GPML's minimize has no bounds
        elif not optimised and regime != "ml, per output":
            binds = "fixed"
        elif length <= lo * (1 + 1e-3):
            binds = "low"
        elif length >= hi * (1 - 1e-3):
            binds = "high"
        else:
            binds = "none"
        out.append({"gp": name, "length_mm": length, "low_mm": lo, "high_mm": hi, "binds": binds})
    return out
