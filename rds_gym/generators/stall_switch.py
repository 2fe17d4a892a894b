"""RDS with the authors' state-based switch-off: the clock runs out early once the motion has stalled.

A variant of our own (not in the paper), answering the paper's Discussion: "spurious attractors in
first-order DS can be detected by checking if the DS velocity vanishes for any x != goal and escaped".
The paper's RDS waits in a spurious equilibrium of ``f + u`` (``u = -f`` there) until the clock switches
``u`` off at ``t_f``; on LASA's Sshape, starts offset by 0.5-3 mm from a training start fall into one at
(40.2, -10.3) mm, 14.8 mm from the data, and stand there for seconds (issue 12).

Design (fixed from principle before any number of this variant was looked at)
-------------------------------------------------------------------------------
Each instance carries, beside the paper's clock time ``t``, its own **switch time** ``T`` (initially
``t_f``) and a **dwell** counter ``w`` (seconds). The clock's target is ``s_hat = 1`` for ``t <= T`` and
``0`` after, so ``s`` follows the paper's Eq. (clock) with ``t_f`` replaced by ``T``::

    s(t) = 1 + (s0 - 1) exp(-alpha t)              for t <= T
    s(t) = s(T) exp(-alpha (t - T))                for t >  T

While ``t < T`` the motion is watched at the position the integrator (or the agent) passes with each
step: it is *stalled* when its reshaped speed ``|f(x) + s u(x)|`` is below ``v_stall`` while it is
farther than ``r_arrive`` from the goal. ``w`` grows by the step while stalled and resets to 0 otherwise;
once ``w >= tau`` the switch **latches**: ``T := t`` (never raised again; ``T`` only ever decreases). Nothing
else changes: ``f``, ``u``, the training data and the sparsity rule are the paper's.

The parameters, from the units of the problem, not from any result:

* ``v_stall = stall_fraction × v_demo``, ``stall_fraction = 0.05``; ``v_demo`` is the demonstrations' typical
  speed, their mean path speed (path length / duration, averaged over the demonstrations learned). 5 %
  of the typical speed is "standing" for a skill: a LASA motion crosses its ~150 mm in ~4 s (~40 mm/s),
  so the threshold is ~2 mm/s, which moves the arm by less than a tenth of a millimetre per 25 ms
  control step. It is the fraction the bench's stall measure uses (:mod:`rds_gym.metrics`), since both
  describe the same event: the motion has stopped short of the goal.
* ``tau = 0.5 s`` (``stall_dwell``): long against the motion's own transients -- 20 control periods of
  the environments (25 ms), 5 time constants ``1/alpha`` of the paper's clock (``alpha = 10``) -- so a
  motion that merely turns or starts slowly is not cut, and short against what a stall costs: a LASA
  demonstration lasts 2-6 s and ``t_f`` is 1.2 × the longest of them. Half the bench's 1 s stall window,
  so a stall the variant escapes is escaped before the bench would count it, as designed. (Measured
  afterwards, ``rds-gym reproduce stall``: the stall measure, :func:`rds_gym.metrics.stalled`, is the
  displacement over a 1 s window, so the slow approach into the equilibrium and the slow start out of it
  around the 0.5 s of standing still count as a stall in part of the variant's reproductions.)
* ``r_arrive = arrival_fraction × d_demo``, ``arrival_fraction = 0.01``; ``d_demo`` is the mean distance of
  the demonstrations' starts from the goal. Near the goal every converging DS slows below any fixed
  speed (the linear base: ``|f| = k ρ``), which is arrival, not a stall; 1 % of the motion's size is
  about the environments' 1 mm goal tolerance on a LASA motion of ~150 mm. (A latch inside that ball
  would be harmless anyway: it hands the motion to ``f``, which converges.)

``v_stall`` and ``r_arrive`` are computed by :meth:`StallSwitchRDS.fit` from the demonstrations (and
updated by :meth:`~StallSwitchRDS.partial_fit` to all demonstrations offered so far), or fixed by passing
``stall_speed`` / ``arrival_radius`` in the units of ``x`` and ``xdot``.

Guarantees (argued here, tested in ``tests/test_stall_switch.py``)
-------------------------------------------------------------------
* **Theorem 1 still holds.** The paper's proof needs only that ``s_hat = 0`` for ``t > t_f`` (its
  assumption, stated in the theorem) and that ``u`` is bounded (the GP mean with finitely many training
  points: ``|u(x)| <= sigma_k² Σ_i |a_i|``). ``T`` starts at ``t_f`` and only decreases, so ``T <= t_f``
  for every instance at every time: the switch happens at the latest at ``t_f``, and for ``t > t_f``,
  ``s_hat = 0`` whatever the position did. Then ``0 <= s(t) = s(T) e^{-alpha (t - T)} <= e^{-alpha (t -
  t_f)}`` (``s(T) <= 1``, ``T <= t_f``): after ``t_f`` the variant's ``s`` is below the envelope that the
  paper's own proof uses, ``s u(x(t)) -> 0`` uniformly in ``x``, and ``x`` converges to the goal of the
  globally asymptotically stable ``f`` exactly as in the paper's proof. The latch is a function of the
  past motion only, so it cannot undo this (there is nothing that sets ``s_hat`` back to 1).
* **No stall lasts much longer than tau**: once latched, ``s`` decays with rate ``alpha`` (below 1 % after
  ``5/alpha = 0.5 s``) and the motion is ``f``'s, whose only equilibrium is the goal. A stall away from
  the goal therefore ends within about ``tau + 5/alpha = 1 s`` instead of at ``t_f``.
* **Unchanged where nothing stalls**: if the reshaped speed never stays below ``v_stall`` for ``tau``
  away from the goal, ``T = t_f`` throughout and the motion is the paper's RDS, step for step.
* Explicit per-instance state ``[t, T, w, base state...]``: one object drives any batch (the integrator,
  a vectorised :class:`~rds_gym.agents.DSAgent`) with no hidden memory; ``advance`` is pure.

What the design predicts (written before measuring): a stall in a spurious equilibrium is escaped
after ``tau`` -- the *time* to the goal drops by about ``t_f - t_stall - tau``. The *path* after the stall is
the same as the paper's RDS's (in both, the motion leaves the equilibrium along ``f + s u`` with ``s``
decaying), so a path metric such as SEA should change little: the variant removes the waiting, not the
detour that led into the equilibrium. A time-aligned score (the environments' per-step reward) should
improve.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import metrics, persistence, validation
from rds_gym.generators.clock import Clock
from rds_gym.generators.rds import RDS
from rds_gym.learner import as_demos, demo_arrays

__all__ = ["StallSwitchRDS", "STALL_FRACTION", "STALL_DWELL", "ARRIVAL_FRACTION", "switched_clock_value"]

STALL_FRACTION = 0.05
"""``v_stall`` as a fraction of the demonstrations' mean path speed (see the module docs)."""

STALL_DWELL = 0.5
"""``tau``: seconds the motion must stand before the switch latches (see the module docs)."""

ARRIVAL_FRACTION = 0.01
"""``r_arrive`` as a fraction of the demonstrations' mean start distance from the goal."""

_T, _SWITCH, _DWELL = 0, 1, 2  # columns of the state; the base's state follows
_N_OWN = 3


def switched_clock_value(clock: Clock, t: np.ndarray, switch: np.ndarray) -> np.ndarray:
    """``s(t)`` of ``clock`` with its ``t_f`` replaced, per instance, by the switch time ``switch <= t_f``."""
    t = np.asarray(t, dtype=float)
    switch = np.asarray(switch, dtype=float)
    if np.any(t < 0):
        raise ValueError("clock time must be >= 0")
    before = 1.0 + (clock.s0 - 1.0) * np.exp(-clock.alpha * np.minimum(t, switch))
    s_switch = 1.0 + (clock.s0 - 1.0) * np.exp(-clock.alpha * switch)
    after = s_switch * np.exp(-clock.alpha * np.maximum(t - switch, 0.0))
    return np.where(t <= switch, before, after)


@persistence.register("StallSwitchRDS")
class StallSwitchRDS(RDS):
    """RDS whose clock switches ``u`` off early once the motion stands still away from the goal.

    See the module docs for the design, the choice of its parameters and why Theorem 1 still holds.

    Parameters
    ----------
    base_ds : the original system (as for :class:`~rds_gym.generators.rds.RDS`).
    stall_fraction : ``v_stall`` as a fraction of the demonstrations' mean path speed (default 0.05).
    stall_dwell : ``tau``, seconds of standing before the switch latches (default 0.5).
    arrival_fraction : ``r_arrive`` as a fraction of the demonstrations' mean start distance (default 0.01).
    stall_speed, arrival_radius : ``v_stall`` (units of ``xdot``) and ``r_arrive`` (units of ``x``) fixed
        instead of computed from the demonstrations (``None``, default: computed).
    **rds : every other :class:`~rds_gym.generators.rds.RDS` parameter.

    Attributes
    ----------
    stall_speed_, arrival_radius_ : the values in use (``None`` before any demonstration when not fixed).
    """

    def __init__(
        self,
        base_ds: Any,
        *,
        stall_fraction: float = STALL_FRACTION,
        stall_dwell: float = STALL_DWELL,
        arrival_fraction: float = ARRIVAL_FRACTION,
        stall_speed: float | None = None,
        arrival_radius: float | None = None,
        **rds: Any,
    ):
        super().__init__(base_ds, **rds)
        self.stall_fraction = validation.positive("stall_fraction", stall_fraction)
        self.stall_dwell = validation.positive("stall_dwell", stall_dwell)
        self.arrival_fraction = validation.positive("arrival_fraction", arrival_fraction)
        self.stall_speed = None if stall_speed is None else validation.positive("stall_speed", stall_speed)
        self.arrival_radius = (
            None if arrival_radius is None else validation.positive("arrival_radius", arrival_radius)
        )
        # Running sums over every demonstration learned: mean path speed and mean start distance.
        self._n_demos = 0
        self._speed_sum = 0.0
        self._distance_sum = 0.0

    def get_params(self) -> dict[str, Any]:
        return {
            **super().get_params(),
            "stall_fraction": self.stall_fraction,
            "stall_dwell": self.stall_dwell,
            "arrival_fraction": self.arrival_fraction,
            "stall_speed": self.stall_speed,
            "arrival_radius": self.arrival_radius,
        }

    # -- the thresholds ---------------------------------------------------------------------------
    @property
    def demo_speed_(self) -> float | None:
        """The demonstrations' mean path speed (``None`` before any demonstration)."""
        return None if self._n_demos == 0 else self._speed_sum / self._n_demos

    @property
    def stall_speed_(self) -> float | None:
        """``v_stall`` in use: ``stall_speed`` if given, else ``stall_fraction ×`` :attr:`demo_speed_`."""
        if self.stall_speed is not None:
            return self.stall_speed
        v = self.demo_speed_
        return None if v is None else self.stall_fraction * v

    @property
    def arrival_radius_(self) -> float | None:
        """``r_arrive`` in use: ``arrival_radius`` if given, else ``arrival_fraction ×`` the mean start
        distance from the goal."""
        if self.arrival_radius is not None:
            return self.arrival_radius
        return None if self._n_demos == 0 else self.arrival_fraction * self._distance_sum / self._n_demos

    def _demo_sums(self, demos: Any) -> tuple[int, float, float]:
        goal = self.goal
        n, speed, dist = 0, 0.0, 0.0
        for demo in as_demos(demos):
            pos, _ = demo_arrays(demo, self.dim)
            try:
                speed += metrics.path_speed(pos, np.asarray(demo.t, dtype=float))
            except ValueError as exc:
                raise ValueError(f"a demonstration's speed sets v_stall: {exc}") from None
            dist += float(np.linalg.norm(pos[0] - goal))
            n += 1
        return n, speed, dist

    # -- learning: the paper's, plus the demonstrations' speed and size ---------------------------
    def fit(self, demos: Any) -> StallSwitchRDS:
        """As :meth:`RDS.fit`; also sets ``v_stall`` and ``r_arrive`` from ``demos`` (atomic)."""
        # Checked before anything changes; a fit_base learner has its goal only once fitted (by super().fit,
        # which has validated the demonstrations by then).
        sums = self._demo_sums(demos) if self._base is not None else None
        super().fit(demos)
        self._n_demos, self._speed_sum, self._distance_sum = self._demo_sums(demos) if sums is None else sums
        return self

    def partial_fit(self, demos: Any, first_point: str = "threshold") -> StallSwitchRDS:
        """As :meth:`RDS.partial_fit` (``first_point`` likewise); ``v_stall`` and ``r_arrive`` then cover
        every demonstration offered."""
        sums = self._demo_sums(demos) if self._base is not None else None  # as in fit
        super().partial_fit(demos, first_point)
        n, speed, dist = self._demo_sums(demos) if sums is None else sums
        self._n_demos += n
        self._speed_sum += speed
        self._distance_sum += dist
        return self

    # -- the motion-generator protocol: the state is [t, T, w, base state...] ---------------------
    def initial_state(self, x0: np.ndarray) -> np.ndarray:
        pts, _ = validation.points(x0, self.dim, "x0")
        n = pts.shape[0]
        own = np.column_stack([np.zeros(n), np.full(n, self.clock.t_f), np.zeros(n)])
        return np.hstack([own, self.base.initial_state(pts)])

    def _state(self, state: np.ndarray, n: int) -> np.ndarray:
        st = np.atleast_2d(np.asarray(state, dtype=float))
        if st.shape[0] != n or st.shape[1] < _N_OWN:
            raise ValueError(
                f"state must have one row per point ({n}) and at least {_N_OWN} columns [t, T, dwell], "
                f"got shape {st.shape}"
            )
        return st

    def _clock(self, st: np.ndarray) -> np.ndarray:
        return switched_clock_value(self.clock, st[:, _T], np.minimum(st[:, _SWITCH], self.clock.t_f))

    def _velocity(self, pts: np.ndarray, st: np.ndarray) -> np.ndarray:
        s = self._clock(st)
        return self.base.velocity(pts, st[:, _N_OWN:]) + s[:, None] * self._u(pts)

    def velocity(self, x: np.ndarray, state: np.ndarray) -> np.ndarray:
        """The reshaped velocity of each instance at its own clock (with its own switch time)."""
        pts, single = validation.points(x, self.dim)
        v = self._velocity(pts, self._state(state, pts.shape[0]))
        return v[0] if single else v

    def advance(self, state: np.ndarray, dt: float, x: np.ndarray | None = None) -> np.ndarray:
        """The state ``dt`` later; the stall watch needs the positions ``x`` at the start of the step."""
        if x is None:
            raise ValueError(
                "StallSwitchRDS.advance needs the positions x: its switch watches the motion's speed"
            )
        pts, _ = validation.points(x, self.dim)
        st = self._state(state, pts.shape[0])
        out = np.empty_like(st)
        out[:, _T] = st[:, _T] + dt
        out[:, _N_OWN:] = self.base.advance(st[:, _N_OWN:], dt, pts)
        switch = np.minimum(st[:, _SWITCH], self.clock.t_f)
        dwell = st[:, _DWELL].copy()
        watching = st[:, _T] < switch
        v_stall, r_arrive = self.stall_speed_, self.arrival_radius_
        if v_stall is not None and r_arrive is not None and np.any(watching):
            idx = np.flatnonzero(watching)
            speed = np.linalg.norm(self._velocity(pts[idx], st[idx]), axis=1)
            far = np.linalg.norm(pts[idx] - self.goal, axis=1) > r_arrive
            stalled = (speed < v_stall) & far
            dwell[idx] = np.where(stalled, dwell[idx] + dt, 0.0)
            latch = idx[stalled & (dwell[idx] >= self.stall_dwell - 1e-12)]
            switch[latch] = np.minimum(switch[latch], out[latch, _T])
        out[:, _SWITCH] = switch
        out[:, _DWELL] = dwell
        return out

    def phase(self, state: np.ndarray) -> np.ndarray:
        """The clock ``s`` of each instance."""
        st = np.atleast_2d(np.asarray(state, dtype=float))
        return np.asarray(self._clock(st), dtype=float)

    def switched(self, state: np.ndarray) -> np.ndarray:
        """Whether each instance's switch has latched early (``T < t_f``)."""
        st = np.atleast_2d(np.asarray(state, dtype=float))
        return st[:, _SWITCH] < self.clock.t_f

    # -- persistence ----------------------------------------------------------------------------
    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        config, arrays = super().get_state()
        config["demo_sums"] = [self._n_demos, self._speed_sum, self._distance_sum]
        return config, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> StallSwitchRDS:
        model = super().from_state(config, arrays)
        assert isinstance(model, StallSwitchRDS)
        try:
            n, speed, dist = config["demo_sums"]
        except (KeyError, TypeError, ValueError):
            raise ValueError(
                "malformed StallSwitchRDS file: demo_sums must be [n, speed, distance]"
            ) from None
        model._n_demos = validation.non_negative_int("demo_sums[0]", n)
        model._speed_sum = validation.non_negative("demo_sums[1]", speed)
        model._distance_sum = validation.non_negative("demo_sums[2]", dist)
        return model

    def __repr__(self) -> str:
        return (
            f"StallSwitchRDS(base_ds={self.base_ds!r}, stall_fraction={self.stall_fraction}, "
            f"stall_dwell={self.stall_dwell}, arrival_fraction={self.arrival_fraction}, c_bar={self.c_bar}, "
            f"{self.clock!r}, n_train={self.n_train})"
        )
