"""Variants of RDS of our own (not in the paper), each measured beside the paper's method.

:class:`GatedRDS` removes the spurious equilibria that the paper's RDS has on LASA within a radius
``R`` of the goal (``rds-gym reproduce equilibria``): with ``s = 1`` the reshaped field ``f + u`` of
Linear+RDS has a stable zero within 30 mm of the goal in all 26 shapes (the nearest 0.27–25 mm away),
and 13 of them also have one farther than 30 mm, beside the data. The gated field has none inside
``R``, but 21 of 26 shapes keep a stable spurious equilibrium outside it (``equilibria.md``). The
demonstrations slow down as they approach the goal, so ``u ≈ -f`` at the last kept points, and the
GP carries that on into the data-free ball around the goal (``u(goal) != 0``): a reproduction that
reaches the goal before ``t_f`` is pulled back to such a point and waits there until the clock
switches ``u`` off.

The variant removes, near the goal, only the part of ``u`` that pushes the motion outward against
``f``. With ``ρ = |x - goal|``, ``e = (x - goal) / ρ``, ``a = e·f(x)`` (the base's radial speed,
negative for a base that contracts toward the goal) and ``b = e·u(x)``::

    u_g(x) = u(x) - w(ρ) · max(0, b - (β - 1) a) · e

``w = 1`` in the ball ``ρ <= R`` and falls smoothly (C¹) to 0 at ``ρ = R (1 + width)``; tangential
components of ``u``, and ``u`` wherever the reshaped motion already heads inward at least ``β`` times
as fast as ``f``, are left untouched. ``R`` is at most two fitted GP lengths, and by default it is
shrunk per fit until the gate changes ``u`` at none of the training inputs
(``spare_demonstrations``): every demonstrated point is reproduced as by the paper's RDS, and the
gate acts only in the data-free region between the demonstrations' ends and the goal.

Properties, for a base that contracts radially in the ball (``(x - goal)·f(x) < 0`` for ``x != goal``,
e.g. the linear ``f = -k (x - goal)``; argued here, tested in ``tests/test_variants.py``):

* **No equilibrium but the goal in the ball** ``B(R)``, for every clock value ``s`` in ``[0, 1]``: there
  ``e·u_g = min(b, (β - 1) a)``, so ``e·(f + s u_g) <= a + s max(0, (β - 1) a) <= β a < 0``: the field
  always has an inward radial component, it cannot vanish.
* **The ball is forward invariant and the goal is reached whatever ``t_f``**: with ``V = ρ²``,
  ``dV/dt = 2 ρ e·(f + s u_g) <= 2 β ρ a`` (``= -2 β k ρ²`` for the linear base), so a motion that
  enters ``B(R)`` converges to the goal even with the clock on.
* **Theorem 1 still holds**: the removed part is ``w max(0, b - (1 - β) |a|) <= |b| <= |u|``, so
  ``|u_g| <= 2 |u|`` is bounded wherever ``u`` is, and the clock drives ``s u_g -> 0``; the paper's
  proof applies word for word.
* ``u_g`` is Lipschitz away from the goal (``max`` makes it non-smooth on the surface where the cap
  is met; Lipschitz is what existence and uniqueness of the motion need). At the goal it has no
  limit (the tangential part of ``u(goal)`` stays); ``u_g(goal) := 0``.

The sparsity rule and the training targets are the paper's: only the *output* of ``u`` is changed.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.generators.rds import RDS

__all__ = ["GatedRDS", "smoothstep"]


def smoothstep(z: np.ndarray) -> np.ndarray:
    """``3 z² - 2 z³`` on ``[0, 1]``, 0 below, 1 above: a C¹ step."""
    z = np.clip(z, 0.0, 1.0)
    return z * z * (3.0 - 2.0 * z)


@persistence.register("GatedRDS")
class GatedRDS(RDS):
    """RDS whose input cannot push outward against ``f`` near the goal: ``xdot = f(x) + s u_g(x)``.

    See the module docs for ``u_g`` and its guarantees.

    Parameters
    ----------
    base_ds : the original system (as for :class:`~rds_gym.generators.rds.RDS`).
    gate_radius : ``R``, radius of the ball around the goal with no equilibrium but the goal (units
        of ``x``). ``None`` (default): ``gate_lengths ×`` the fitted GP length ``sqrt(l)``.
    gate_lengths : ``R`` in GP lengths when ``gate_radius`` is ``None`` (default 2: ``u`` reaches
        about two lengths from the data, so into the data-free ball the paper's protocol leaves).
    gate_width : the blend from the gated to the paper's ``u`` runs over ``R <= ρ <= R (1 + gate_width)``.
    gate_inward : ``β`` in ``(0, 1]``, the least fraction of the base's inward speed the reshaped
        motion keeps in the ball (default 0.1).
    spare_demonstrations : if true (default), ``R`` is shrunk, per fit, until the gate changes ``u``
        at none of the GP's training inputs: then every demonstrated point the paper's RDS
        reproduces is reproduced identically (same ``V_rmse`` on the training points), and the gate
        acts only between the data and the goal. A demonstration that itself moves outward near the
        goal (the paper's Sec. V-D case) then keeps its equilibrium: it was demonstrated.
    **rds : every other :class:`~rds_gym.generators.rds.RDS` parameter.
    """

    def __init__(
        self,
        base_ds: Any,
        *,
        gate_radius: float | None = None,
        gate_lengths: float = 2.0,
        gate_width: float = 0.5,
        gate_inward: float = 0.1,
        spare_demonstrations: bool = True,
        **rds: Any,
    ):
        super().__init__(base_ds, **rds)
        self.gate_radius = None if gate_radius is None else validation.positive("gate_radius", gate_radius)
        self.gate_lengths = validation.positive("gate_lengths", gate_lengths)
        self.gate_width = validation.positive("gate_width", gate_width)
        self.gate_inward = validation.in_range("gate_inward", gate_inward, 0.0, 1.0)
        if self.gate_inward == 0.0:
            raise ValueError("gate_inward must be in (0, 1], got 0")
        if not isinstance(spare_demonstrations, (bool, np.bool_)):
            raise TypeError(f"spare_demonstrations must be a bool, got {spare_demonstrations!r}")
        self.spare_demonstrations = bool(spare_demonstrations)
        self._gate_key: tuple[int, int] | None = None
        self._gate_r = 0.0

    def get_params(self) -> dict[str, Any]:
        return {
            **super().get_params(),
            "gate_radius": self.gate_radius,
            "gate_lengths": self.gate_lengths,
            "gate_width": self.gate_width,
            "gate_inward": self.gate_inward,
            "spare_demonstrations": self.spare_demonstrations,
        }

    @property
    def gate_radius_(self) -> float:
        """The radius ``R`` in use (0 before any data): see ``gate_radius`` and ``spare_demonstrations``."""
        if self.gp_ is None:
            return 0.0
        key = (id(self.gp_), int(self.gp_.n_train_))
        if key != self._gate_key:  # the GP changed (fit / partial_fit): recompute once
            self._gate_r = self._fit_gate_radius()
            self._gate_key = key
        return self._gate_r

    def _fit_gate_radius(self) -> float:
        assert self.gp_ is not None
        if self.gate_radius is not None:
            r = self.gate_radius
        else:
            r = self.gate_lengths * float(np.sqrt(self.gp_.get_params()["squared_length_scale"]))
        if not self.spare_demonstrations:
            return r
        X = np.asarray(self.gp_.X_train_, dtype=float)
        rho = np.linalg.norm(X - self.goal, axis=1)
        near = (rho > 0.0) & (rho < r * (1.0 + self.gate_width))
        if not np.any(near):
            return r
        _, excess = self._excess(X[near], super()._u(X[near]))
        scale = max(1.0, float(np.abs(self.gp_.Y_train_).max()))
        touched = rho[near][excess > 1e-12 * scale]
        return float(min(r, touched.min() / (1.0 + self.gate_width))) if touched.size else r

    def _excess(self, pts: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unit radial directions ``e`` and ``max(0, e·u - (β - 1) e·f)`` at ``pts`` (none at the goal)."""
        d = pts - self.goal
        rho = np.linalg.norm(d, axis=1)
        e = np.divide(d, rho[:, None], out=np.zeros_like(d), where=rho[:, None] > 0.0)
        a = np.einsum("ij,ij->i", e, self._f(pts))
        b = np.einsum("ij,ij->i", e, u)
        return e, np.maximum(0.0, b - (self.gate_inward - 1.0) * a)

    def gate_weight(self, x: np.ndarray) -> np.ndarray:
        """``w(ρ)``: 1 in the ball ``B(R)``, 0 beyond ``R (1 + gate_width)``; one value per row of ``x``."""
        pts, single = validation.points(x, self.dim)
        w = self._weight(pts)
        return w[0] if single else w

    def _weight(self, pts: np.ndarray) -> np.ndarray:
        r = self.gate_radius_
        if r == 0.0:
            return np.zeros(pts.shape[0])
        rho = np.linalg.norm(pts - self.goal, axis=1)
        return 1.0 - smoothstep((rho - r) / (self.gate_width * r))

    def ungated_input(self, x: np.ndarray) -> np.ndarray:
        """The paper's ``u(x)`` (the GP mean), before the gate."""
        pts, single = validation.points(x, self.dim)
        u = super()._u(pts)
        return u[0] if single else u

    def _u(self, pts: np.ndarray) -> np.ndarray:
        # The one place RDS evaluates u (velocity, reshaped_velocity, reshaping_input): gate it here.
        u = super()._u(pts)
        if self.gp_ is None:
            return u
        w = self._weight(pts)
        near = w > 0.0
        if not np.any(near):
            return u
        e, excess = self._excess(pts[near], u[near])
        rho = np.linalg.norm(pts[near] - self.goal, axis=1)
        out = u.copy()
        out[near] = u[near] - (w[near] * excess)[:, None] * e
        out[np.flatnonzero(near)[rho == 0.0]] = 0.0
        return out

    def __repr__(self) -> str:
        return (
            f"GatedRDS(base_ds={self.base_ds!r}, gate_radius={self.gate_radius}, "
            f"gate_lengths={self.gate_lengths}, gate_width={self.gate_width}, "
            f"gate_inward={self.gate_inward}, c_bar={self.c_bar}, "
            f"{self.clock!r}, n_train={self.n_train})"
        )
