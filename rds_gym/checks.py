"""Conformance checks for dynamical systems, motion generators and learners (after scikit-learn's
``check_estimator``): run over every registered method in the tests, and usable on your own.

Each check raises ``AssertionError`` naming the first property that fails; it returns nothing.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import persistence
from rds_gym.data import Demonstration
from rds_gym.generators.base import as_generator, is_dynamical_system, is_motion_generator
from rds_gym.generators.integrate import rollout

__all__ = ["check_dynamical_system", "check_motion_generator", "check_learner"]


def _raises(fn: Any, exc: type[BaseException] | tuple[type[BaseException], ...], what: str) -> None:
    try:
        fn()
    except exc:
        return
    except Exception as other:  # noqa: BLE001 - a wrong exception type is the finding
        raise AssertionError(f"{what}: raised {type(other).__name__} ({other}), expected {exc}") from other
    raise AssertionError(f"{what}: did not raise")


def _starts(goal: np.ndarray, scale: float, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return goal + rng.uniform(-scale, scale, size=(n, goal.size))


RTOL = 1e-9
"""Two computations of the same velocity (batched vs single, refit, reloaded) agree to this fraction
of the data's velocity scale: they run the same arithmetic in another order (BLAS kernels sum a batched
product in an order of their own), so they agree to rounding, not bit for bit."""

TRAJECTORY_RTOL = 1e-6
"""An instance integrated alone and inside a batch agrees to this fraction of the motion's scale: the
rounding differences of :data:`RTOL` grow along a rollout of thousands of RK4 steps (measured: 4.5e-7 of
a ~40 mm CLF-DM+RDS motion under OpenBLAS' Haswell kernels). A real dependence on other instances
(mixed-up state rows) shows at the scale of the motion itself."""


HORIZON = 120.0
"""Seconds (after ``off_time``) within which a rollout must reach the goal. Global stability says only
"eventually": the horizon bounds the check's run time, not the system's speed, so it is generous
(30x a LASA motion's few seconds; a SEDS fit on LASA's Angle took 20-60 s to come within 0.5 mm under
one BLAS kernel and under 20 s under another). Rollouts stop as soon as they arrive."""


def _close(actual: Any, desired: Any, scale: float, what: str, rtol: float = RTOL) -> None:
    """``actual`` equals ``desired`` to ``rtol ×`` ``scale`` (absolute) and ``rtol`` (relative)."""
    np.testing.assert_allclose(
        actual, desired, rtol=rtol, atol=rtol * max(float(scale), 1e-300), err_msg=what
    )


def _velocity_scale(V: np.ndarray) -> float:
    return max(1.0, float(np.abs(V).max()))


def _roundtrip(obj: Any) -> Any:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "model.npz"
        persistence.save(obj, path)
        return persistence.load(path, type(obj))


def check_dynamical_system(
    ds: Any, scale: float = 1.0, dt: float = 0.01, duration: float = HORIZON, tol: float | None = None
) -> None:
    """An autonomous, globally stable DS: shapes, batching, determinism, bad input, goal, convergence.

    ``scale``: half-width of the box of random starts around the goal (and of the Jacobian probe).
    """
    assert is_dynamical_system(ds), f"{type(ds).__name__} does not implement the DynamicalSystem protocol"
    d = int(ds.dim)
    goal = np.asarray(ds.goal, dtype=float)
    assert goal.shape == (d,), f"goal shape {goal.shape} != ({d},)"
    X = _starts(goal, scale, 7, 0)
    V = np.asarray(ds(X))
    assert V.shape == (7, d), f"f((7, d)) has shape {V.shape}"
    v0 = np.asarray(ds(X[0]))
    assert v0.shape == (d,), f"f((d,)) has shape {v0.shape}"
    vscale = _velocity_scale(V)
    _close(v0, V[0], vscale, "batched and single calls differ")
    _close(ds(X), V, vscale, "f is not deterministic")
    assert np.linalg.norm(ds(goal)) <= 1e-8 * max(1.0, float(np.abs(V).max())), "f(goal) is not 0"
    _raises(lambda: ds(np.full(d, np.nan)), ValueError, "f(NaN)")
    _raises(lambda: ds(np.zeros(d + 1)), ValueError, "f(wrong dimension)")
    if hasattr(ds, "jacobian"):
        J = np.asarray(ds.jacobian(X[1]))
        eps = 1e-6 * max(scale, 1.0)
        num = np.stack([(ds(X[1] + eps * e) - ds(X[1] - eps * e)) / (2 * eps) for e in np.eye(d)], axis=1)
        np.testing.assert_allclose(
            J,
            num,
            rtol=1e-4,
            atol=1e-6 * max(1.0, np.abs(num).max()),
            err_msg="jacobian differs from finite differences",
        )
    tol = 1e-3 * max(scale, 1.0) if tol is None else tol
    roll = rollout(ds, X, dt=dt, duration=duration, tol=tol)
    assert roll.converged.all(), f"rollouts from {X[~roll.converged]} did not reach the goal in {duration} s"
    if isinstance(ds, persistence.Persistable):
        back = _roundtrip(ds)
        _close(back(X), V, vscale, "save/load changed f")


def check_motion_generator(
    gen: Any, starts: np.ndarray | None = None, scale: float = 1.0, dt: float = 0.01, tol: float | None = None
) -> None:
    """A motion generator: state shapes, batch independence, purity, determinism, bad input,
    convergence of rollouts from ``starts`` (default random ones), save/load round trip."""
    assert is_motion_generator(gen), f"{type(gen).__name__} does not implement MotionGenerator"
    d = int(gen.dim)
    goal = np.asarray(gen.goal, dtype=float)
    X = _starts(goal, scale, 5, 1) if starts is None else np.asarray(starts, dtype=float)
    n = X.shape[0]
    st = gen.initial_state(X)
    assert st.ndim == 2 and st.shape[0] == n, f"initial_state((N, d)) has shape {st.shape}"
    V = gen.velocity(X, st)
    assert np.shape(V) == (n, d), f"velocity((N, d), state) has shape {np.shape(V)}"
    vscale = _velocity_scale(V)
    single = gen.velocity(X[:1], gen.initial_state(X[:1]))
    _close(single[0], V[0], vscale, "batched and single differ")
    before = st.copy()
    st2 = gen.advance(st, dt, X)
    np.testing.assert_array_equal(st, before, err_msg="advance mutated its input state")
    assert st2.shape == st.shape, f"advance changed the state shape {st.shape} -> {st2.shape}"
    _close(gen.velocity(X, st), V, vscale, "velocity is not deterministic")
    assert np.shape(gen.phase(st)) == (n,), "phase(state) must give one value per instance"
    _raises(
        lambda: gen.velocity(np.full((1, d), np.nan), gen.initial_state(X[:1])), ValueError, "velocity(NaN)"
    )
    _raises(lambda: gen.initial_state(np.zeros((1, d + 1))), ValueError, "initial_state(wrong dimension)")
    tol = 1e-2 * max(scale, 1.0) if tol is None else tol
    duration = float(gen.off_time) + HORIZON
    roll = rollout(gen, X, dt=dt, duration=duration, tol=tol)
    assert roll.converged.all(), f"rollouts from {X[~roll.converged]} did not reach the goal in {duration} s"
    alone = rollout(gen, X[-1:], dt=dt, duration=float(roll.t[-1]) + dt / 2, tol=tol)
    k = min(alone.x.shape[1], roll.x.shape[1])
    motion_scale = max(scale, float(np.abs(roll.x[-1] - goal).max()))
    _close(
        alone.x[0, :k],
        roll.x[-1, :k],
        motion_scale,
        "an instance's trajectory depends on the other instances",
        rtol=TRAJECTORY_RTOL,
    )
    if isinstance(gen, persistence.Persistable):
        back = _roundtrip(gen)
        _close(back.velocity(X, back.initial_state(X)), V, vscale, "save/load changed the velocities")


def check_learner(make: Any, demos: list[Demonstration], incremental: bool | None = None) -> Any:
    """A learner built by ``make()``: fit returns self, yields a conforming generator reproducing the
    demonstrations' goal, deterministic, refuses bad demonstrations, round-trips through save/load.

    Returns the fitted generator (for further checks by the caller).
    """
    d = demos[0].dim
    learner = make()
    _raises(lambda: make().fit([]), ValueError, "fit([])")
    bad = Demonstration(np.ones((5, d + 1)), np.ones((5, d + 1)), np.arange(5.0))
    _raises(lambda: make().fit([bad]), ValueError, "fit(demonstration of the wrong dimension)")
    assert learner.fit(demos) is learner, "fit must return self"
    gen = as_generator(learner)
    starts = np.stack([demo.pos[0] for demo in demos])
    scale = float(np.abs(starts - gen.goal).max())
    check_motion_generator(gen, starts=starts, scale=scale, dt=0.01, tol=1e-2 * scale)
    again = as_generator(make().fit(demos))
    V = gen.velocity(starts, gen.initial_state(starts))
    _close(
        again.velocity(starts, again.initial_state(starts)),
        V,
        _velocity_scale(V),
        "two fits on the same data differ",
    )
    if incremental is None:
        incremental = hasattr(learner, "partial_fit")
    if incremental:
        inc = make()
        assert inc.partial_fit(demos[0]) is inc, "partial_fit must return self"
        for demo in demos[1:]:
            inc.partial_fit(demo)
        check_motion_generator(as_generator(inc), starts=starts, scale=scale, dt=0.01, tol=1e-2 * scale)
    return gen
