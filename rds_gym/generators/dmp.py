"""A discrete dynamic movement primitive (DMP) as a motion generator with its phase (paper Sec. IV).

The transformation system and canonical system of Ijspeert et al. (Neural Computation 2013, Eq. 2.1)::

    tau^2 yddot = alpha_y (beta_y (g - y) - tau ydot) + f(z),     z(t) = exp(-alpha_z t / tau),
    f(z) = z sum_i w_i psi_i(z) / sum_i psi_i(z),                  psi_i(z) = exp(-h_i (z - c_i)^2).

``alpha_y = 4 beta_y`` (25, 6.25) makes the spring-damper critically damped; ``alpha_z = -ln(final_phase)``
so that ``z(tau) = final_phase`` (0.01); the ``n`` centres ``c_i`` are the phase at ``n`` equally spaced
times in ``[0, tau]`` and each width ``h_i`` makes ``psi_i`` fall to ``overlap`` (0.8) at the next
centre. This is the formulation (and basis) of ``movement_primitives.dmp.DMP`` (Fabisch, BSD-3),
against which the tests check the weights and the open-loop trajectories; the code here is our own
and batched: :class:`DMP` integrates any number of independent instances with explicit state.

Choices, documented where they act:

* **no ``(g - y0)`` factor** on the forcing term (as ``movement_primitives``): Ijspeert's spatial
  scaling divides by ``g - y0`` per coordinate, which blows up when a start shares a coordinate with
  the goal; without it a DMP started elsewhere (``initial_state(x0)``) replays the same forcing
  shape from its own start and still converges to ``g`` once ``z`` has decayed;
* **several demonstrations**: each is fitted in its own normalised time ``u = t / T_i`` (forcing
  targets ``F = T_i^2 yddot - alpha_y (beta_y (g - y) - T_i ydot)``; written in ``u`` they are
  ``y'' - alpha_y (beta_y (g - y) - y')``, linear in the path ``y(u)``), and the weights are averaged;
  ``tau`` is the mean duration. Averaging the weights therefore equals fitting the time-normalised mean
  of the demonstrations (up to the per-demonstration sampling), the two options of the brief coincide;
* **the goal** is the learner's (``goal=``; default the mean of the demonstrations' last points) and
  the forcing targets are computed with it, so a demonstration that stops short of the goal (the
  paper's protocol drops the last 10 samples) is followed and the spring then closes the gap;
* **state and coupling**: an instance's state is ``[t, y, ydot]``; it evolves open loop (the DMP's own
  time-indexed reference). ``velocity(x, state) = ydot + feedback_gain (y - x)``: with the default
  ``feedback_gain = 0`` the command is the DMP's own velocity whatever the measured ``x``; ``> 0``
  adds a tracking term that pulls a perturbed ``x`` back onto the reference at rate ``feedback_gain``
  (1/s). Either way, when ``x`` follows the generator (``x = y``), the integrator
  (:func:`rds_gym.generators.integrate.rollout`) reproduces the DMP's open-loop trajectory to
  integration accuracy;
* instances start at rest (``ydot(0) = 0``), as the LASA demonstrations do.

Unlike RDS and LMDS the DMP is time-indexed: held at a point, its reference keeps running (paper
Sec. IV); the time ``t`` of each instance is its phase's clock, ``off_time`` the execution time ``tau``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.generators.integrate import RolloutMixin
from rds_gym.learner import as_demos, demo_arrays

__all__ = ["DMP", "basis_centers_widths", "time_indexed_velocity_rmse"]


def basis_centers_widths(n_weights: int, alpha_z: float, overlap: float) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``c_i = exp(-alpha_z i / (n - 1))`` (the phase at equally spaced times) and widths
    ``h_i = -ln(overlap) / (c_{i+1} - c_i)^2`` (the last repeats the one before)."""
    c = np.exp(-alpha_z * np.linspace(0.0, 1.0, n_weights))
    h = np.empty(n_weights)
    h[:-1] = -np.log(overlap) / np.diff(c) ** 2
    h[-1] = h[-2]
    return c, h


def _normalised_activations(z: np.ndarray, centers: np.ndarray, widths: np.ndarray) -> np.ndarray:
    """``psi_i(z) / sum_j psi_j(z)``, ``(N, n)``, computed in log space (no 0/0 for narrow bases)."""
    e = -widths[None, :] * (z[:, None] - centers[None, :]) ** 2
    e -= e.max(axis=1, keepdims=True)
    a = np.exp(e)
    return a / a.sum(axis=1, keepdims=True)


@persistence.register("DMP")
class DMP(persistence.Saveable, RolloutMixin):
    """A discrete DMP per shape, fitted on demonstrations, run as a batch of instances.

    Parameters
    ----------
    n_weights_per_dim : number of basis functions of the forcing term per dimension (>= 2). The
        default 10 (movement_primitives' too) was chosen on held-out LASA demonstrations (shapes' 4th
        to 7th, reproduced from their own starts by a DMP fitted on the first three): median SEA
        194 / 204 / 208 / 217 mm² for 10 / 20 / 30 / 50 weights.
    alpha_y, beta_y : spring-damper gains (``alpha_y = 4 beta_y`` is critically damped).
    goal : ``(d,)`` attractor; default the mean of the training demonstrations' last positions.
    final_phase : ``z(tau)`` in ``(0, 1)``; sets ``alpha_z = -ln(final_phase)``.
    overlap : value in ``(0, 1)`` of a basis function at its neighbour's centre.
    regularization : ridge coefficient ``>= 0`` of the weight regression (0: least squares). The
        design ``z psi_i / sum psi`` is dimensionless, so this is too. Unregularised, many weights
        make the last ones large and alternating (they act where ``z ~ final_phase``), and after
        ``tau``, where only the last basis function is active, ``f = z w_last`` no longer cancels:
        40 weights on one full LASA Sshape demonstration stray 59 mm from the goal after ``tau``
        (10 weights: 2 mm). On the accuracy protocol the held-out SEA is flat in ``n`` for
        ``regularization <= 1e-4`` and worse at ``1e-2``, so the default is 0.
    feedback_gain : ``>= 0`` gain (1/s) of the tracking term in :meth:`velocity` (see module docs).
    max_substep : longest internal RK4 step (s) of :meth:`advance`; default a tenth of the shorter
        of the basis spacing ``tau / (n - 1)`` and the spring's time constant ``2 tau / alpha_y``.

    Attributes
    ----------
    weights_ : ``(n_weights_per_dim, d)`` forcing-term weights.
    goal_ : ``(d,)`` the attractor used; ``execution_time_`` ``tau`` (s); ``n_demos_``.
    """

    def __init__(
        self,
        n_weights_per_dim: int = 10,
        alpha_y: float = 25.0,
        beta_y: float = 6.25,
        *,
        goal: np.ndarray | None = None,
        final_phase: float = 0.01,
        overlap: float = 0.8,
        regularization: float = 0.0,
        feedback_gain: float = 0.0,
        max_substep: float | None = None,
    ) -> None:
        self.n_weights_per_dim = validation.positive_int("n_weights_per_dim", n_weights_per_dim, minimum=2)
        self.alpha_y = validation.positive("alpha_y", alpha_y)
        self.beta_y = validation.positive("beta_y", beta_y)
        self.goal_param = None if goal is None else validation.finite_array("goal", goal, ndim=1).copy()
        if self.goal_param is not None and self.goal_param.size == 0:
            raise ValueError("goal must be a non-empty vector")
        self.final_phase = validation.real("final_phase", final_phase)
        if not 0.0 < self.final_phase < 1.0:
            raise ValueError(f"final_phase must lie in (0, 1), got {final_phase!r}")
        self.overlap = validation.real("overlap", overlap)
        if not 0.0 < self.overlap < 1.0:
            raise ValueError(f"overlap must lie in (0, 1), got {overlap!r}")
        self.regularization = validation.non_negative("regularization", regularization)
        self.feedback_gain = validation.non_negative("feedback_gain", feedback_gain)
        self.max_substep = None if max_substep is None else validation.positive("max_substep", max_substep)
        self.alpha_z = float(-np.log(self.final_phase))
        self.centers_, self.widths_ = basis_centers_widths(self.n_weights_per_dim, self.alpha_z, self.overlap)
        self.weights_: np.ndarray | None = None
        self.goal_: np.ndarray | None = None
        self.execution_time_: float | None = None
        self.n_demos_ = 0

    def get_params(self) -> dict[str, Any]:
        """Every constructor parameter (scikit-learn style)."""
        return {
            "n_weights_per_dim": self.n_weights_per_dim,
            "alpha_y": self.alpha_y,
            "beta_y": self.beta_y,
            "goal": None if self.goal_param is None else self.goal_param.copy(),
            "final_phase": self.final_phase,
            "overlap": self.overlap,
            "regularization": self.regularization,
            "feedback_gain": self.feedback_gain,
            "max_substep": self.max_substep,
        }

    # -- fitted quantities ----------------------------------------------------------------------
    def _fitted(self) -> tuple[np.ndarray, np.ndarray, float]:
        if self.weights_ is None or self.goal_ is None or self.execution_time_ is None:
            raise ValueError("this DMP is not fitted yet: call fit(demos) first")
        return self.weights_, self.goal_, self.execution_time_

    @property
    def goal(self) -> np.ndarray:
        return self._fitted()[1].copy()

    @property
    def dim(self) -> int:
        return int(self._fitted()[1].size)

    @property
    def off_time(self) -> float:
        """The execution time ``tau`` (the mean demonstrated duration)."""
        return float(self._fitted()[2])

    def canonical_phase(self, t: np.ndarray) -> np.ndarray:
        """``z(t) = exp(-alpha_z t / tau)``."""
        return np.exp(-self.alpha_z * np.asarray(t, dtype=float) / self._fitted()[2])

    def basis(self, z: np.ndarray) -> np.ndarray:
        """The forcing term's design ``z psi_i(z) / sum_j psi_j(z)``: ``(N, n_weights_per_dim)``."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        return z[:, None] * _normalised_activations(z, self.centers_, self.widths_)

    def forcing_term(self, t: np.ndarray) -> np.ndarray:
        """``f(z(t))``: ``(N, d)`` for ``(N,)`` times."""
        w = self._fitted()[0]
        return self.basis(self.canonical_phase(np.atleast_1d(t))) @ w

    def acceleration(self, t: np.ndarray, y: np.ndarray, yd: np.ndarray) -> np.ndarray:
        """``yddot`` of the transformation system for instances at times ``t`` ``(N,)``, ``(N, d)`` states."""
        _, g, tau = self._fitted()
        return (self.alpha_y * (self.beta_y * (g - y) - tau * yd) + self.forcing_term(t)) / tau**2

    # -- the motion-generator protocol: state = [t, y, ydot] ------------------------------------
    def _state(self, state: np.ndarray, n: int | None = None) -> np.ndarray:
        st = validation.finite_array("state", state)
        st = np.atleast_2d(st)
        k = 1 + 2 * self.dim
        if st.ndim != 2 or st.shape[1] != k or (n is not None and st.shape[0] != n):
            rows = "N" if n is None else str(n)
            raise ValueError(
                f"state must have shape ({rows}, {k}) = [t, y, ydot] per instance, got {st.shape}"
            )
        return st

    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        """``[0, x0, 0]`` per instance: the DMP reset at ``y0 = x0``, at rest, heading for the goal."""
        pts, _ = validation.points(x0, self.dim, "x0")
        return np.hstack([np.zeros((pts.shape[0], 1)), pts, np.zeros_like(pts)])

    def velocity(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        """``ydot + feedback_gain (y - x)`` of each instance."""
        pts, single = validation.points(x, self.dim)
        st = self._state(state, pts.shape[0])
        d = self.dim
        v = st[:, 1 + d :].copy()
        if self.feedback_gain > 0.0:
            v += self.feedback_gain * (st[:, 1 : 1 + d] - pts)
        return v[0] if single else v

    def _substep(self) -> float:
        if self.max_substep is not None:
            return self.max_substep
        tau = self._fitted()[2]
        return 0.1 * min(tau / (self.n_weights_per_dim - 1), 2.0 * tau / self.alpha_y)

    def advance(self, state: np.ndarray, dt: float, x: np.ndarray | None = None) -> np.ndarray:
        """The state ``dt`` seconds later: RK4 on ``(y, ydot)`` in sub-steps of at most ``max_substep``.

        ``x`` is not used: the DMP's state evolves open loop (see the module docs).
        """
        st = self._state(state)
        dt = validation.non_negative("dt", dt)
        d = self.dim
        t, y, v = st[:, 0].copy(), st[:, 1 : 1 + d].copy(), st[:, 1 + d :].copy()
        n_sub = max(1, int(np.ceil(dt / self._substep() - 1e-9)))
        h = dt / n_sub
        for _ in range(n_sub if dt > 0 else 0):
            a1 = self.acceleration(t, y, v)
            v2 = v + 0.5 * h * a1
            a2 = self.acceleration(t + 0.5 * h, y + 0.5 * h * v, v2)
            v3 = v + 0.5 * h * a2
            a3 = self.acceleration(t + 0.5 * h, y + 0.5 * h * v2, v3)
            v4 = v + h * a3
            a4 = self.acceleration(t + h, y + h * v3, v4)
            y = y + (h / 6.0) * (v + 2 * v2 + 2 * v3 + v4)
            v = v + (h / 6.0) * (a1 + 2 * a2 + 2 * a3 + a4)
            t = t + h
        return np.hstack([t[:, None], y, v])

    def phase(self, state: np.ndarray) -> np.ndarray:
        """The canonical phase ``z`` of each instance (1 at the start, ``final_phase`` at ``tau``)."""
        return self.canonical_phase(self._state(state)[:, 0])

    # -- learning -------------------------------------------------------------------------------
    def forcing_targets(self, demo: Any, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Phase ``z`` ``(T,)``, forcing targets ``F`` ``(T, d)`` and duration of one demonstration."""
        pos, vel = demo_arrays(demo, goal.size)
        if pos.shape[0] < 2:
            raise ValueError("a DMP needs demonstrations of at least 2 samples")
        t = validation.finite_array("demonstration t", demo.t, ndim=1)
        if t.shape[0] != pos.shape[0]:
            raise ValueError(f"demonstration t has {t.shape[0]} samples, pos {pos.shape[0]}")
        t = t - t[0]
        T = float(t[-1])
        if not T > 0 or np.any(np.diff(t) <= 0):
            raise ValueError("demonstration times must be strictly increasing")
        acc = np.gradient(vel, t, axis=0)
        F = T**2 * acc - self.alpha_y * (self.beta_y * (goal - pos) - T * vel)
        return np.exp(-self.alpha_z * t / T), F, T

    def fit(self, demos: Any) -> DMP:
        """Fit the weights on each demonstration in its normalised time and average them (module docs)."""
        demo_list = as_demos(demos)
        dims = {int(np.shape(getattr(d, "pos", np.zeros((0, 0))))[-1]) for d in demo_list}
        if len(dims) != 1:
            raise ValueError(f"demonstrations of different dimensions {sorted(dims)}")
        d = dims.pop()
        if self.goal_param is not None:
            if self.goal_param.size != d:
                raise ValueError(f"goal has {self.goal_param.size} coordinates, the demonstrations {d}")
            goal = self.goal_param.copy()
        else:
            goal = np.mean([demo_arrays(demo, d)[0][-1] for demo in demo_list], axis=0)
        n = self.n_weights_per_dim
        ws, taus = [], []
        for demo in demo_list:
            z, F, T = self.forcing_targets(demo, goal)
            Phi = self.basis(z)
            if self.regularization > 0:
                Phi = np.vstack([Phi, np.sqrt(self.regularization) * np.eye(n)])
                F = np.vstack([F, np.zeros((n, d))])
            ws.append(np.linalg.lstsq(Phi, F, rcond=None)[0])
            taus.append(T)
        self.weights_ = np.mean(ws, axis=0)
        self.goal_ = goal
        self.execution_time_ = float(np.mean(taus))
        self.n_demos_ = len(demo_list)
        return self

    # -- persistence ----------------------------------------------------------------------------
    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        params = self.get_params()
        params["goal"] = None if self.goal_param is None else self.goal_param.tolist()
        config: dict[str, Any] = {
            "params": params,
            "execution_time": self.execution_time_,
            "n_demos": self.n_demos_,
        }
        arrays: dict[str, np.ndarray] = {}
        if self.weights_ is not None and self.goal_ is not None:
            arrays = {"weights": np.asarray(self.weights_, dtype=float), "goal": np.asarray(self.goal_)}
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> DMP:
        model = cls(**config["params"])
        if config["execution_time"] is not None:
            w = validation.finite_array("weights", arrays["weights"], ndim=2)
            g = validation.finite_array("goal", arrays["goal"], ndim=1)
            if w.shape != (model.n_weights_per_dim, g.size):
                raise ValueError(
                    f"weights of shape {w.shape} do not match {model.n_weights_per_dim} x {g.size}"
                )
            model.weights_, model.goal_ = w.copy(), g.copy()
            model.execution_time_ = validation.positive("execution_time", config["execution_time"])
        model.n_demos_ = validation.non_negative_int("n_demos", config["n_demos"])
        return model

    def __repr__(self) -> str:
        tau = "unfitted" if self.execution_time_ is None else f"tau={self.execution_time_:.3g}"
        return f"DMP(n_weights_per_dim={self.n_weights_per_dim}, {tau})"


def time_indexed_velocity_rmse(dmp: DMP, demo: Any) -> float:
    """``V_rmse`` of a DMP in time: its velocity at the demonstration's time stamps (started at the
    demonstration's first position, open loop) against the demonstrated velocities.

    The paper's ``V_rmse`` compares an autonomous field ``f(x_d)`` with ``xdot_d`` at the training
    positions; a DMP has no field -- its velocity at a position depends on its time -- so here the
    velocity is taken where the DMP is at the demonstration's time (a trajectory error in velocity).
    """
    pos, vel = demo_arrays(demo, dmp.dim)
    t = np.asarray(demo.t, dtype=float) - float(demo.t[0])
    state = dmp.initial_state(pos[:1])
    out = np.empty_like(vel)
    out[0] = state[0, 1 + dmp.dim :]
    for k in range(1, t.size):
        state = dmp.advance(state, t[k] - t[k - 1])
        out[k] = state[0, 1 + dmp.dim :]
    return float(np.sqrt(np.mean(np.sum((out - vel) ** 2, axis=1))))
