"""The clock of paper Eq. (clock): ``sdot = alpha (s_hat - s)``, ``s_hat = 1`` for ``t <= t_f`` else 0.

It switches the reshaping input off after ``t_f`` so the reshaped DS inherits the original DS's
global asymptotic stability (paper Theorem 1). The clock does not depend on ``x``, so it is
integrated exactly rather than numerically.
"""

from __future__ import annotations

import numpy as np

from rds_gym import validation


class Clock:
    """``sdot = alpha (s_hat(t) - s)`` with ``s(0) = s0``.

    Parameters
    ----------
    alpha : rate (1/s); ``s`` is within 1 % of ``s_hat`` after ``5/alpha`` s. Paper: 10.
    t_f : time (s) after which ``s_hat = 0``. No defaults here: :class:`~rds_gym.generators.rds.RDS`
        has them (and the catalogue's rule for ``t_f``, :func:`rds_gym.catalogue.t_f_rule`).
    s0 : initial value of ``s``; 1 (default) applies the full reshaping input from the start.
    """

    def __init__(self, alpha: float, t_f: float, s0: float = 1.0):
        self.alpha = validation.positive("alpha", alpha)
        self.t_f = validation.positive("t_f", t_f)
        self.s0 = validation.in_range("s0", s0, 0.0, 1.0)

    def target(self, t: np.ndarray | float) -> np.ndarray:
        """``s_hat(t)``: 1 for ``t <= t_f``, 0 after."""
        return np.where(np.asarray(t, dtype=float) <= self.t_f, 1.0, 0.0)

    def rate(self, s: np.ndarray | float, t: np.ndarray | float) -> np.ndarray:
        """``sdot = alpha (s_hat(t) - s)``."""
        return self.alpha * (self.target(t) - np.asarray(s, dtype=float))

    def value(self, t: np.ndarray | float) -> np.ndarray:
        """Exact solution ``s(t)`` for ``t >= 0``."""
        t = np.asarray(t, dtype=float)
        if np.any(t < 0):
            raise ValueError("clock time must be >= 0")
        before = 1.0 + (self.s0 - 1.0) * np.exp(-self.alpha * np.minimum(t, self.t_f))
        s_tf = 1.0 + (self.s0 - 1.0) * np.exp(-self.alpha * self.t_f)
        after = s_tf * np.exp(-self.alpha * np.maximum(t - self.t_f, 0.0))
        return np.where(t <= self.t_f, before, after)

    def decayed_by(self, tol: float = 1e-6) -> float:
        """Time after which ``s < tol``: ``t_f`` plus the decay of ``s`` below ``tol``. (A generator's
        ``off_time`` is ``t_f`` itself, when ``s_hat`` switches to 0; ``s`` decays from then on.)"""
        if not 0 < tol < 1:
            raise ValueError(f"tol must be in (0, 1), got {tol}")
        return self.t_f + max(0.0, np.log(1.0 / tol) / self.alpha)

    def to_config(self) -> dict:
        return {"alpha": self.alpha, "t_f": self.t_f, "s0": self.s0}

    def __repr__(self) -> str:
        return f"Clock(alpha={self.alpha}, t_f={self.t_f}, s0={self.s0})"
