"""``xdot = f(x) + u_CLF(x)``: any DS made globally asymptotically stable by a control Lyapunov function
(CLF-DM's stabilising input, Khansari-Zadeh & Billard, RAS 2014, computed online).

With ``g = grad V(x)``,

    u(x) = -(g^T f(x) + rho(x) |g|) g / |g|^2   if g^T f(x) + rho(x) |g| > 0,   else 0,
    rho(x) = rho0 (1 - exp(-kappa0 |x - goal|)),

so ``Vdot = g^T (f + u) <= -rho(x) |g| < 0`` off the goal. This is Khansari-Zadeh's rule with their
class-K margin written as ``rho(|x|) |grad V|``: ``rho`` is then a *speed* (velocity units, here
mm/s) -- the least rate of descent along ``-grad V / |grad V|`` -- and does not depend on the scale
of ``V``, which the objective leaves undetermined. ``grad V = 0`` only at the goal
(``x~^T grad V >= 2 x~^T P^0 x~``), where the stabilised DS is set to 0 (``u = -f``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.ds.wsaqf import WSAQF

__all__ = ["StabilizedDS", "DEFAULT_RHO0", "DEFAULT_KAPPA0"]

DEFAULT_RHO0 = 1.0
"""Least descent speed far from the goal [velocity units, mm/s for LASA]."""
DEFAULT_KAPPA0 = 1.0
"""[1 / length units]: ``rho`` reaches 63 % of ``rho0`` at 1 mm from the goal."""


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
