"""GP-DS, the WSAQF CLF of CLF-DM and the stabilised DS (rds_gym.ds.clfdm)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import OptimizeResult

from rds_gym import persistence
from rds_gym.catalogue import get_method
from rds_gym.checks import check_dynamical_system, check_learner
from rds_gym.data import Demonstration, lasa
from rds_gym.ds import wsaqf_learning
from rds_gym.ds.clfdm import CLFDM
from rds_gym.ds.gpds import GPDS
from rds_gym.ds.stabilized import StabilizedDS
from rds_gym.ds.wsaqf import WSAQF, wsaqf_from_parameters, wsaqf_parameter_count
from rds_gym.ds.wsaqf_learning import CLFConvergenceError, learn_wsaqf, wsaqf_objective
from rds_gym.generators.clfdm_rds import CLFDMRDS
from rds_gym.generators.integrate import rollout


@persistence.register("tests.UnstableLinear")
class UnstableLinear:
    """``xdot = A x`` with an unstable ``A`` (an outward spiral): what the CLF has to stabilise."""

    def __init__(self, A: np.ndarray) -> None:
        self.A = np.asarray(A, dtype=float)

    @property
    def goal(self) -> np.ndarray:
        return np.zeros(self.A.shape[0])

    @property
    def dim(self) -> int:
        return self.A.shape[0]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float) @ self.A.T

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        return {}, {"A": self.A}

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> UnstableLinear:
        return cls(arrays["A"])


SPIRAL = np.array([[0.5, -2.0], [2.0, 0.5]])  # eigenvalues 0.5 ± 2i: unstable


def _theta(d: int, k: int, seed: int, spread: float = 0.8) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = wsaqf_parameter_count(d, k)
    th = rng.normal(0.0, spread, size=n)
    m = d * (d + 1) // 2
    th[(m - 1) + k * m :] = rng.uniform(-1.5, 1.5, size=k * d)  # centres inside the box
    return th


def _mm(name: str = "Multi_Models_2") -> list[Demonstration]:
    motion = lasa.load(name)
    return [motion.demos[i].subsample(100) for i in (0, 4)]


# ---------------------------------------------------------------------------------------------- WSAQF
params = st.tuples(st.integers(2, 3), st.integers(0, 3), st.integers(0, 10_000))


@settings(max_examples=40, deadline=None)
@given(params, st.floats(0.1, 50.0))
def test_wsaqf_positive_definite_and_radially_unbounded(p, scale):
    d, k, seed = p
    clf = wsaqf_from_parameters(_theta(d, k, seed), d, k, goal=np.arange(d, dtype=float), scale=scale)
    rng = np.random.default_rng(seed)
    x = clf.goal + scale * rng.normal(size=(50, d)) * rng.uniform(0.01, 10.0, size=(50, 1))
    V = clf.value(x)
    z = (x - clf.goal) / scale
    quad = np.einsum("ni,ij,nj->n", z, clf.P0, z)
    assert clf.value(clf.goal) == 0.0
    assert np.all(V > 0)
    # V >= z^T P0 z >= lambda_min |z|^2: radially unbounded
    assert np.all(V >= quad * (1 - 1e-12))
    lam = np.linalg.eigvalsh(clf.P0).min()
    u = rng.normal(size=d)
    u /= np.linalg.norm(u)
    radii = np.array([1.0, 10.0, 100.0, 1e3]) * scale
    far = clf.value(clf.goal + radii[:, None] * u)
    assert np.all(far >= lam * (radii / scale) ** 2 * (1 - 1e-9))
    # grad V vanishes only at the goal: z . grad_z V >= 2 z^T P0 z > 0
    g = clf.gradient(x) * scale
    assert np.all(np.einsum("ni,ni->n", z, g) >= 2 * quad * (1 - 1e-9))


@settings(max_examples=25, deadline=None)
@given(params)
def test_wsaqf_gradient_matches_finite_differences(p):
    d, k, seed = p
    clf = wsaqf_from_parameters(_theta(d, k, seed), d, k, goal=np.zeros(d), scale=2.0)
    x = np.random.default_rng(seed).normal(size=(10, d))
    eps = 1e-6
    num = np.stack([(clf.value(x + eps * e) - clf.value(x - eps * e)) / (2 * eps) for e in np.eye(d)], 1)
    np.testing.assert_allclose(clf.gradient(x), num, rtol=1e-5, atol=1e-6 * max(1.0, np.abs(num).max()))


@pytest.mark.parametrize("k", [0, 1, 3])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_objective_gradient_matches_finite_differences(k, seed):
    rng = np.random.default_rng(seed)
    Z = rng.normal(size=(60, 2))
    V = rng.normal(size=(60, 2))
    V /= np.linalg.norm(V, axis=1, keepdims=True)
    th = _theta(2, k, seed)
    J, grad = wsaqf_objective(th, Z, V, k, w=0.01)
    eps = 1e-6
    num = np.array(
        [
            (
                wsaqf_objective(th + eps * e, Z, V, k, 0.01)[0]
                - wsaqf_objective(th - eps * e, Z, V, k, 0.01)[0]
            )
            / (2 * eps)
            for e in np.eye(th.size)
        ]
    )
    assert np.isfinite(J)
    np.testing.assert_allclose(grad, num, rtol=1e-5, atol=1e-8)


def test_objective_is_the_cosine_penalty():
    # k = 0, P0 = I (theta = 0): grad V = 2 z, psi = cos(z, v); J = mean(psi^2 if psi > 0 else -w psi^2)
    Z = np.array([[1.0, 0.0], [0.0, 2.0], [1.0, 1.0]])
    V = np.array([[1.0, 0.0], [0.0, -1.0], [-1.0, 0.0]])
    psi = np.array([1.0, -1.0, -np.sqrt(0.5)])
    w = 0.1
    expected = np.mean(np.where(psi > 0, psi**2, -w * psi**2))
    J, _ = wsaqf_objective(np.zeros(wsaqf_parameter_count(2, 0)), Z, V, 0, w)
    assert J == pytest.approx(expected, rel=1e-12)


def test_learned_clf_agrees_with_its_demonstration():
    demo = _mm()[0]
    clf = learn_wsaqf(demo, 3)
    rep = clf.fit_report_
    assert rep.converged and len(rep.restarts) == 3
    assert rep.violation_fraction == 0.0  # one demonstration: no contradiction to resolve
    g = clf.gradient(demo.pos[:-1])
    assert np.all(np.einsum("ni,ni->n", g, demo.vel[:-1]) < 0)
    assert np.all(np.linalg.eigvalsh(clf.P0) > 0)
    assert all(np.all(np.linalg.eigvalsh(P) > 0) for P in clf.P)


def test_quadratic_clf_is_learned_exactly_for_a_radial_motion():
    # straight-line demonstrations into the goal: V = |x|^2-like, no violations, k = 0
    t = np.linspace(0, 1, 50)
    demos = [
        Demonstration.from_positions(np.outer(1 - t, p), 0.02)
        for p in ([10.0, 0.0], [0.0, 5.0], [-3.0, -3.0])
    ]
    clf = learn_wsaqf(demos, 0)
    assert clf.n_components == 0
    assert clf.fit_report_.violation_fraction == 0.0


def test_non_convergence_is_reported():
    demos = _mm()
    with pytest.raises(CLFConvergenceError, match="restart 0: J=.*restart 1"):
        learn_wsaqf(demos, 3, n_restarts=2, max_iter=1)
    with pytest.warns(RuntimeWarning, match="did not converge"):
        clf = learn_wsaqf(demos, 3, n_restarts=2, max_iter=1, strict=False)
    assert not clf.fit_report_.converged


def _stopping_in_the_line_search(monkeypatch, at_start: bool) -> None:
    """Make L-BFGS-B report a line-search stop ("ABNORMAL", status 2), as other BLAS kernels do: at the
    optimum it really reached, or at the initial guess (where descent is plainly left)."""
    real = wsaqf_learning.minimize

    def stopped(fun, x0, **kw):
        res = real(fun, x0, **kw)
        x = np.array(x0, dtype=float) if at_start else res.x
        return OptimizeResult(
            x=x, fun=fun(x, *kw["args"])[0], success=False, status=2, nit=res.nit, message="ABNORMAL: "
        )

    monkeypatch.setattr(wsaqf_learning, "minimize", stopped)


def test_a_line_search_stop_without_descent_left_is_a_converged_fit(monkeypatch):
    demos = _mm()
    reference = learn_wsaqf(demos, 3, n_restarts=1)
    _stopping_in_the_line_search(monkeypatch, at_start=False)
    clf = learn_wsaqf(demos, 3, n_restarts=1)
    (run,) = clf.fit_report_.restarts
    assert run["converged"] and "line search" in run["message"] and "a kink" in run["message"]
    np.testing.assert_allclose(clf.P0, reference.P0, rtol=1e-12)


def test_a_line_search_stop_with_descent_left_is_not(monkeypatch):
    demos = _mm()
    _stopping_in_the_line_search(monkeypatch, at_start=True)
    with pytest.raises(CLFConvergenceError, match="line search; steepest descent gains .* not"):
        learn_wsaqf(demos, 3, n_restarts=2)


def _restarts_ending_at(monkeypatch, objectives: list[float]) -> None:
    """Make every restart stop, converged, at its own initial guess with the given objective."""
    it = iter(objectives)

    def fake(fun, x0, **kw):
        return OptimizeResult(
            x=np.array(x0, float), fun=next(it), success=True, status=0, nit=1, message="ok"
        )

    monkeypatch.setattr(wsaqf_learning, "minimize", fake)


@pytest.mark.parametrize("a", [-1.2e-4, 3.7e-3, 0.25])
def test_restarts_one_ulp_apart_keep_the_lower_index_whichever_is_lower(monkeypatch, a):
    # Two restarts at the same optimum whose objectives differ by rounding (1 ulp), in either order:
    # the kept restart must not hinge on that last bit (the plain minimum keeps restart 1, then 0).
    demos = _mm()
    up = float(np.nextafter(a, np.inf))
    kept = []
    for pair in ([a, up], [up, a]):
        _restarts_ending_at(monkeypatch, pair)
        clf = learn_wsaqf(demos, 3, n_restarts=2)
        kept.append((clf.fit_report_.chosen, clf.P0.tolist()))
    assert kept[0] == kept[1]
    assert kept[0][0] == 0


def test_choose_restart_takes_the_clearly_lower_objective_and_skips_unusable_ones():
    from rds_gym.ds.wsaqf_learning import RESTART_TIE, choose_restart

    assert choose_restart([1.0, 0.5, 0.9], [True] * 3) == 1
    assert choose_restart([1.0, 0.5, 0.9], [True, False, True]) == 2
    assert choose_restart([0.5, 0.5 * (1 - 0.5 * RESTART_TIE)], [True, True]) == 0  # a tie: first
    assert choose_restart([0.5, 0.5 * (1 - 3 * RESTART_TIE)], [True, True]) == 1  # beyond it: lower
    assert choose_restart([float("nan"), 2.0], [True, True]) == 1
    assert choose_restart([1.0, 2.0], [False, False]) is None
    with pytest.raises(ValueError, match="usable flags"):
        choose_restart([1.0], [True, True])


def test_the_objective_uses_no_blas():
    # numpy's matmul goes to BLAS, whose kernels round differently per CPU; the objective must not.
    Z, V, _, _ = wsaqf_learning.clf_training_data(_mm())
    theta = _theta(2, 3, 1)
    expected = wsaqf_objective(theta, Z, V, 3)

    class NoMatmul(np.ndarray):
        def __matmul__(self, other):
            raise AssertionError("BLAS matmul in the objective")

        __rmatmul__ = __matmul__

    J, g = wsaqf_objective(theta, Z.view(NoMatmul), V.view(NoMatmul), 3)
    assert J == expected[0] and np.array_equal(np.asarray(g), expected[1])


# ------------------------------------------------------------------------------------ stabilised DS
def test_stabilised_ds_closed_form_for_a_quadratic_clf():
    rho0, kappa0 = 1.5, 0.7
    clf = WSAQF.quadratic(np.eye(2), np.zeros(2))
    ds = StabilizedDS(UnstableLinear(np.array([[1.0, 0.0], [2.0, 0.0]])), clf, rho0, kappa0)
    x = np.array([1.0, 0.0])  # f = (1, 2), grad V = (2, 0), |x| = 1
    rho = rho0 * (1 - np.exp(-kappa0))
    # u = -(g.f + rho |g|) g / |g|^2 = -(2 + 2 rho) (2, 0) / 4
    np.testing.assert_allclose(ds.stabilizing_input(x), [-(1 + rho), 0.0], rtol=1e-12)
    np.testing.assert_allclose(ds(x), [-rho, 2.0], rtol=1e-12)
    assert ds.lyapunov_derivative(x) == pytest.approx(-2 * rho, rel=1e-12)
    # where f already descends V fast enough, u = 0
    y = np.array([-1.0, 0.0])  # f = (-1, -2), g = (-2, 0): g.f = 2 > 0 -> active; take y on the other side
    assert np.linalg.norm(ds.stabilizing_input(y)) > 0
    calm = StabilizedDS(UnstableLinear(-3 * np.eye(2)), clf, rho0, kappa0)
    np.testing.assert_array_equal(calm.stabilizing_input(np.array([[1.0, 2.0], [-3.0, 0.5]])), 0.0)
    # the goal is an equilibrium even if f does not vanish there
    shifted = StabilizedDS(_Shifted(), clf)
    np.testing.assert_array_equal(shifted(np.zeros(2)), 0.0)


class _Shifted:
    goal = np.zeros(2)
    dim = 2

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float) + np.array([1.0, -2.0])


@pytest.mark.parametrize("seed", [0, 1])
def test_stabilised_unstable_ds_decreases_v_everywhere_off_the_goal(seed):
    clf = wsaqf_from_parameters(_theta(2, 3, seed, spread=0.5), 2, 3, goal=np.array([1.0, -2.0]), scale=3.0)
    f = _ShiftedSpiral(clf.goal)
    ds = StabilizedDS(f, clf, rho0=1.0, kappa0=1.0)
    g = np.linspace(-6, 6, 121)
    X = clf.goal + np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)
    X = X[np.linalg.norm(X - clf.goal, axis=1) > 1e-9]
    vdot = ds.lyapunov_derivative(X)
    bound = -ds.rho(X) * np.linalg.norm(clf.gradient(X), axis=1)
    assert np.all(vdot < 0)
    assert np.all(vdot <= bound * (1 - 1e-9))
    # the unstabilised spiral increases V somewhere: the test is not vacuous
    assert np.any(np.einsum("ni,ni->n", clf.gradient(X), f(X)) > 0)


class _ShiftedSpiral:
    def __init__(self, goal: np.ndarray) -> None:
        self.goal = goal
        self.dim = 2

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x, dtype=float) - self.goal) @ SPIRAL.T


def test_stabilised_spiral_passes_the_dynamical_system_checks():
    clf = wsaqf_from_parameters(_theta(2, 2, 3, spread=0.5), 2, 2, goal=np.zeros(2), scale=1.0)
    ds = StabilizedDS(UnstableLinear(SPIRAL), clf, rho0=1.0, kappa0=1.0)
    check_dynamical_system(ds, scale=1.0, duration=30.0)
    bare = rollout(UnstableLinear(SPIRAL), np.array([[0.5, 0.0]]), dt=0.01, duration=6.0, tol=1e-3)
    assert np.linalg.norm(bare.x[0, -1]) > 5  # without the CLF it spirals out


# -------------------------------------------------------------------------------------------- GP-DS
def _joint_gp_mean(X, Y, goal, x, sk2, sq_len, sn2):
    """Independent oracle: the GP conditioned on the demonstrations and the noise-free f(goal) = 0."""
    Xa = np.vstack([X, goal])
    Ya = np.vstack([Y, np.zeros((1, Y.shape[1]))])
    sq = np.sum((Xa[:, None] - Xa[None]) ** 2, axis=2)
    K = sk2 * np.exp(-0.5 * sq / sq_len) + np.diag(np.r_[np.full(len(X), sn2), 0.0])
    ks = sk2 * np.exp(-0.5 * np.sum((x[:, None] - Xa[None]) ** 2, axis=2) / sq_len)
    return ks @ np.linalg.solve(K, Ya)


def test_gpds_is_the_gp_conditioned_on_an_equilibrium_at_the_goal():
    demo = _mm()[0]
    gp = GPDS(1.0, 3.0, 0.4).fit(demo)
    x = demo.pos[::7] + 0.3
    expected = _joint_gp_mean(demo.pos, demo.vel, np.zeros(2), x, 1.0, 3.0, 0.4)
    np.testing.assert_allclose(gp(x), expected, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(gp(np.zeros(2)), 0.0, atol=1e-9)
    plain = GPDS(1.0, 3.0, 0.4, equilibrium_at_goal=False).fit(demo)
    assert np.linalg.norm(plain(np.zeros(2))) > 0.5  # the demonstrations stop abruptly at the goal


@pytest.mark.parametrize("conditioned", [True, False])
def test_gpds_incremental_add_equals_batch(conditioned):
    d1, d2 = _mm()
    inc = GPDS(equilibrium_at_goal=conditioned).fit(d1)
    inc.add(d2)
    batch = GPDS(equilibrium_at_goal=conditioned).fit([d1, d2])
    x = np.vstack([d1.pos, d2.pos]) + 0.2
    np.testing.assert_allclose(inc(x), batch(x), rtol=1e-7, atol=1e-9)
    assert inc.n_kept_ == inc.n_offered_ == d2.n_samples
    assert inc.n_train == batch.n_train == 200
    sparse = GPDS(c_bar=2.0).fit(d1).partial_fit(d2)
    assert 0 < sparse.n_kept_ < d2.n_samples


# -------------------------------------------------------------------------------------- persistence
def _roundtrip(obj, tmp_path):
    path = tmp_path / "model.npz"
    persistence.save(obj, path)
    return persistence.load(path, type(obj))


def test_persistence_round_trips(tmp_path):
    d1, d2 = _mm()
    x = np.vstack([d1.pos, d2.pos])[::5] + 0.1
    model = CLFDM(n_restarts=1).fit(d1).partial_fit(d2)
    gp, clf, ds = model.gpds_, model.clf_, model.ds_
    np.testing.assert_allclose(_roundtrip(gp, tmp_path)(x), gp(x), rtol=1e-9, atol=1e-12)
    back_clf = _roundtrip(clf, tmp_path)
    np.testing.assert_array_equal(back_clf.value(x), clf.value(x))
    assert back_clf.fit_report_.as_dict() == clf.fit_report_.as_dict()
    np.testing.assert_allclose(_roundtrip(ds, tmp_path)(x), ds(x), rtol=1e-9, atol=1e-12)
    back = _roundtrip(model, tmp_path)
    np.testing.assert_allclose(back(x), model(x), rtol=1e-9, atol=1e-12)
    assert back.get_params() == {**model.get_params(), "goal": None}
    case3 = CLFDMRDS.on_base(model, {"c_bar": 5.0}).partial_fit(d2)
    st = case3.initial_state(x)
    back3 = _roundtrip(case3, tmp_path)
    np.testing.assert_allclose(back3.velocity(x, back3.initial_state(x)), case3.velocity(x, st), rtol=1e-9)
    assert back3.n_kept_ == case3.n_kept_
    unfitted = _roundtrip(CLFDM(), tmp_path)
    assert unfitted.ds_ is None


# ----------------------------------------------------------------------------------------- learners
def test_clfdm_partial_fit_keeps_the_clf_and_fit_retrains_it():
    d1, d2 = _mm()
    model = CLFDM(n_restarts=1).fit(d1)
    clf = model.clf_
    assert model.partial_fit(d2) is model
    assert model.clf_ is clf and model.gpds_.n_train == 200 and model.clf_time_s_ == 0.0
    again = CLFDM(n_restarts=1).fit([d1, d2])
    assert again.clf_ is not clf and again.clf_time_s_ > 0
    first = CLFDM(n_restarts=1).partial_fit(d1)  # unfitted: partial_fit is fit
    np.testing.assert_array_equal(first.clf_.P0, CLFDM(n_restarts=1).fit(d1).clf_.P0)


def test_case_3_learner_teaches_rds_only():
    d1, d2 = _mm()
    model = CLFDMRDS({"n_restarts": 1}, {"c_bar": 10.0}).partial_fit(d1)
    base = model.base_
    assert model.rds_.gp_ is None
    model.partial_fit(d2)
    assert model.base_ is base and base.gpds_.n_train == 100
    assert 0 < model.n_kept_ < model.n_offered_ == 100
    assert model.off_time == 10.0


def test_learners_pass_the_conformance_checks():
    demos = _mm()
    goal = np.zeros(2)  # a learner knows its dimension (the registry passes the goal)
    check_learner(lambda: CLFDM(goal=goal, n_restarts=1), demos, incremental=True)
    check_learner(lambda: CLFDMRDS({"goal": goal, "n_restarts": 1}, {"c_bar": 1.0}), demos, incremental=True)


def test_method_entries():
    for m in (get_method("GP+CLFDM"), get_method("GP+CLFDM+RDS")):
        learner = m.learner(2)
        assert hasattr(learner, "partial_fit") and m.incremental


@pytest.mark.slow
@pytest.mark.parametrize("name", lasa.MULTI_NAMES)
def test_stabilised_gpds_converges_from_random_starts_around_each_multi_model_set(name):
    from rds_gym.experiments.multimodel import first_demonstrations

    demos, _ = first_demonstrations(name)
    model = CLFDM().fit(demos)
    pos = np.concatenate([d.pos for d in demos])
    lo, hi = pos.min(0) - 10, pos.max(0) + 10
    starts = np.random.default_rng(0).uniform(lo, hi, size=(30, 2))
    # far from the data f_orig -> 0 and the motion descends V at the margin speed rho0 = 1 mm/s
    roll = rollout(model, starts, dt=0.01, duration=120.0, tol=0.1)
    assert roll.converged.all(), starts[~roll.converged]


def test_stabilised_gpds_converges_from_random_starts_fast():
    demos = _mm("Multi_Models_3")
    model = CLFDM(n_restarts=1).fit(demos)
    pos = np.concatenate([d.pos for d in demos])
    starts = np.random.default_rng(1).uniform(pos.min(0) - 5, pos.max(0) + 5, size=(8, 2))
    roll = rollout(model, starts, dt=0.01, duration=60.0, tol=0.1)
    assert roll.converged.all(), starts[~roll.converged]


# ---------------------------------------------------------------------------------------- bad input
def test_bad_input():
    demo = _mm()[0]
    with pytest.raises(ValueError, match="signal_variance"):
        GPDS(signal_variance=-1.0)
    with pytest.raises(TypeError, match="squared_length_scale"):
        GPDS(squared_length_scale="3")
    with pytest.raises(ValueError, match="c_bar"):
        GPDS(c_bar=float("nan"))
    with pytest.raises(ValueError, match="no demonstrations"):
        GPDS().fit([])
    with pytest.raises(ValueError, match="NaN"):
        GPDS().fit(Demonstration(np.full((3, 2), np.nan), np.ones((3, 2)), np.arange(3.0)))
    with pytest.raises(ValueError, match="not fitted"):
        GPDS()(np.zeros(2))
    fitted = GPDS().fit(demo)
    with pytest.raises(ValueError, match="shape"):
        fitted(np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        fitted.partial_fit(Demonstration(np.ones((3, 3)), np.ones((3, 3)), np.arange(3.0)))
    with pytest.raises(ValueError, match="positive definite"):
        WSAQF(np.diag([1.0, -1.0]), np.zeros((0, 2, 2)), np.zeros((0, 2)), np.zeros(2))
    with pytest.raises(ValueError, match="symmetric"):
        WSAQF(np.array([[1.0, 0.5], [0.0, 1.0]]), np.zeros((0, 2, 2)), np.zeros((0, 2)), np.zeros(2))
    with pytest.raises(ValueError, match="mu"):
        WSAQF(np.eye(2), np.stack([np.eye(2)]), np.zeros((2, 2)), np.zeros(2))
    with pytest.raises(ValueError, match="scale"):
        WSAQF.quadratic(np.eye(2), np.zeros(2), scale=0.0)
    clf = WSAQF.quadratic(np.eye(2), np.zeros(2))
    with pytest.raises(ValueError, match="dim"):
        StabilizedDS(UnstableLinear(np.eye(3)), clf)
    with pytest.raises(ValueError, match="goal"):
        StabilizedDS(GPDS(goal=np.ones(2)).fit(demo), clf)
    with pytest.raises(TypeError, match="WSAQF"):
        StabilizedDS(UnstableLinear(np.eye(2)), np.eye(2))
    with pytest.raises(ValueError, match="rho0"):
        StabilizedDS(UnstableLinear(np.eye(2)), clf, rho0=0.0)
    with pytest.raises(ValueError, match="n_components"):
        learn_wsaqf(demo, -1)
    with pytest.raises(TypeError, match="n_restarts"):
        learn_wsaqf(demo, 1, n_restarts=1.5)
    at_goal = Demonstration(np.zeros((4, 2)), np.zeros((4, 2)), np.arange(4.0))
    with pytest.raises(ValueError, match="at the goal"):
        learn_wsaqf(at_goal)
    with pytest.raises(ValueError, match="theta"):
        wsaqf_from_parameters(np.zeros(3), 2, 1, np.zeros(2))
    with pytest.raises(ValueError, match="unknown rds_params"):
        CLFDMRDS(rds_params={"bogus": 1.0})
    with pytest.raises(ValueError, match="c_bar"):
        CLFDMRDS(rds_params={"c_bar": -1.0})
    with pytest.raises(TypeError, match="strict"):
        CLFDM(strict="yes")
    with pytest.raises(ValueError, match="not fitted"):
        _ = CLFDM().goal
    with pytest.raises(TypeError, match="CLFDM"):
        CLFDMRDS.on_base(GPDS())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        CLFDM(n_restarts=1).fit(demo)  # a clean fit warns about nothing
