"""SEDS: stability constraints, analytic gradient, GMM import/export, LASA fits, persistence, bad input."""

import warnings
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import approx_fprime
from scipy.stats import multivariate_normal

from rds_gym import checks, metrics, persistence
from rds_gym.data import Demonstration, lasa
from rds_gym.ds.base import DynamicalSystem
from rds_gym.ds.seds import SEDS, NotFittedError, SEDSConvergenceWarning
from rds_gym.ds.seds_learning import Layout, fit_gmm, seds_objective, unpack
from rds_gym.generators.integrate import rollout

LASA_SHAPES = ("Sshape", "GShape", "Angle")


def lasa_demos(shape):
    """The Table I protocol: 3 demonstrations, 100 samples, last 10 removed; and the 100-sample references."""
    refs = [d.subsample(100) for d in lasa.load(shape).demos[:3]]
    return [d.drop_last(10) for d in refs], refs


def stacked(demos):
    return np.concatenate([d.pos for d in demos]), np.concatenate([d.vel for d in demos])


def spiral_demos(d=2, n=40, goal=None, seed=0):
    """Demonstrations of a stable linear spiral xdot = A (x - g) (A + A^T < 0), from a few starts."""
    rng = np.random.default_rng(seed)
    goal = np.zeros(d) if goal is None else np.asarray(goal, float)
    A = -np.eye(d) + np.triu(np.ones((d, d)), 1) - np.tril(np.ones((d, d)), -1)
    t = np.linspace(0.0, 3.0, n)
    w, U = np.linalg.eig(A)
    demos = []
    for _ in range(3):
        x0 = rng.normal(size=d) * 5.0
        c = np.linalg.solve(U, x0)
        pos = np.real((U * np.exp(np.outer(t, w))[:, None, :]) @ c) + goal
        demos.append(Demonstration(pos, (pos - goal) @ A.T, t))
    return demos, A


@pytest.fixture(scope="module")
def lasa_fits():
    out = {}
    for shape in LASA_SHAPES:
        demos, refs = lasa_demos(shape)
        out[shape] = (SEDS().fit(demos), demos, refs)
    return out


# -- the parametrisation and the objective --------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(
    K=st.integers(1, 5),
    d=st.integers(1, 4),
    eps=st.floats(1e-4, 1.0),
    seed=st.integers(0, 2**32 - 1),
    scale=st.floats(0.01, 30.0),
)
def test_every_parameter_vector_gives_stable_experts(K, d, eps, seed, scale):
    lay = Layout(K, d, velocity_noise=True)
    theta = np.random.default_rng(seed).normal(scale=scale, size=lay.size)
    p = unpack(theta, lay, eps)
    sym_eigs = np.linalg.eigvalsh(p.A + np.swapaxes(p.A, 1, 2))
    assert np.all(sym_eigs <= -2 * eps * (1 - 1e-9))
    np.testing.assert_allclose(np.exp(p.log_pi).sum(), 1.0)
    assert np.all(np.diagonal(p.P, axis1=1, axis2=2) > 0)  # a Cholesky factor: the covariance is SPD


@pytest.mark.parametrize("objective", ["mse", "likelihood"])
@pytest.mark.parametrize("d", [1, 2, 3])
def test_analytic_gradient_matches_finite_differences(objective, d):
    rng = np.random.default_rng(d)
    lay = Layout(3, d, velocity_noise=objective == "likelihood")
    z, v = rng.normal(size=(40, d)), rng.normal(size=(40, d))
    for _ in range(3):
        theta = rng.normal(scale=0.5, size=lay.size)
        J, g = seds_objective(theta, lay, z, v, objective, 0.1)
        num = approx_fprime(theta, lambda t: seds_objective(t, lay, z, v, objective, 0.1)[0], 1e-7)
        np.testing.assert_allclose(g, num, rtol=1e-4, atol=1e-5 * np.abs(num).max())


def test_mse_objective_is_half_the_mean_squared_velocity_error():
    # the objective evaluated independently through the public model built from the same parameters
    demos, _ = spiral_demos()
    X, V = stacked(demos)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SEDSConvergenceWarning)
        m = SEDS(n_components=2, max_iter=5).fit(demos)
    mse = 0.5 * np.mean(np.sum((m(X) - V) ** 2, axis=1)) / m.velocity_scale_**2
    np.testing.assert_allclose(m.objective_value_, mse, rtol=1e-9)


def test_em_matches_scikit_learn_on_separated_clusters():
    GaussianMixture = pytest.importorskip("sklearn.mixture").GaussianMixture
    rng = np.random.default_rng(3)
    centers = np.array([[0, 0, 0, 0], [6, 0, 1, 0], [0, 7, 0, -2]], float)
    X = np.concatenate([c + rng.normal(size=(150, 4)) @ np.diag([1, 0.5, 0.3, 0.8]) for c in centers])
    w, mu, cov = fit_gmm(X, 3, np.random.default_rng(0))
    ref = GaussianMixture(3, covariance_type="full", tol=1e-8, n_init=3, random_state=0).fit(X)
    order = [int(np.argmin(np.linalg.norm(mu - m, axis=1))) for m in ref.means_]
    np.testing.assert_allclose(mu[order], ref.means_, atol=1e-3)
    np.testing.assert_allclose(cov[order], ref.covariances_, atol=1e-3)
    np.testing.assert_allclose(w[order], ref.weights_, atol=1e-4)


# -- fitted models: stability, convergence, equivariance ------------------------------------------


@settings(max_examples=8, deadline=None)
@given(seed=st.integers(0, 10_000), K=st.integers(1, 4), objective=st.sampled_from(["mse", "likelihood"]))
def test_every_fitted_model_satisfies_the_constraints(seed, K, objective):
    rng = np.random.default_rng(seed)
    # arbitrary (even unstable-looking) data: the constraints must hold whatever the data say
    demos = [Demonstration(rng.normal(size=(25, 2)) * 10, rng.normal(size=(25, 2)) * 5, np.arange(25.0))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SEDSConvergenceWarning)
        m = SEDS(n_components=K, objective=objective, n_restarts=1, max_iter=200, random_state=seed).fit(
            demos
        )
    for model in (m, m.initial_model_):
        assert np.all(np.linalg.eigvalsh(model.A_ + np.swapaxes(model.A_, 1, 2)) < 0)
        np.testing.assert_allclose(model.b_, -np.einsum("kij,j->ki", model.A_, model.goal), atol=1e-12)
    # the Lyapunov function V = |x - x*|^2 decreases everywhere, checked through the public call
    x = rng.normal(size=(500, 2)) * 100
    assert np.all(np.sum((x - m.goal) * m(x), axis=1) < 0)


def test_rollouts_from_a_grid_three_times_the_data_extent_reach_the_goal(lasa_fits):
    m, demos, _ = lasa_fits["Sshape"]
    X, _ = stacked(demos)
    lo, hi = X.min(0), X.max(0)
    center, half = (lo + hi) / 2, 1.5 * (hi - lo)  # a box 3x the data's extent
    g = np.stack(
        np.meshgrid(*[np.linspace(c - h, c + h, 6) for c, h in zip(center, half, strict=True)]), -1
    ).reshape(-1, 2)
    roll = rollout(m, g, dt=0.02, duration=200.0, tol=0.5)
    assert roll.converged.all(), g[~roll.converged]
    dist = np.linalg.norm(roll.x - m.goal, axis=2)
    assert np.all(np.diff(dist, axis=1) <= 1e-9 * dist[:, :1])  # |x - x*| never grows (the Lyapunov function)


def test_conformance_checks_of_the_project():
    demos, _ = spiral_demos()
    m = SEDS(n_components=2).fit(demos)
    checks.check_dynamical_system(m, scale=5.0, duration=60.0)
    # with its goal given the learner's dimension is fixed, so check_learner's 3-D demonstration is refused
    checks.check_learner(lambda: SEDS(n_components=2, goal=np.zeros(2)), demos, incremental=False)
    assert isinstance(m, DynamicalSystem)


def test_a_general_goal_is_a_translation_of_the_origin_model():
    demos, _ = spiral_demos(goal=[0.0, 0.0])
    c = np.array([120.0, -35.0])
    shifted = [Demonstration(d.pos + c, d.vel, d.t) for d in demos]
    m0 = SEDS(n_components=2).fit(demos)
    mc = SEDS(n_components=2, goal=c).fit(shifted)
    x = np.random.default_rng(0).normal(size=(50, 2)) * 6
    np.testing.assert_allclose(mc(x + c), m0(x), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(mc.goal, c)
    np.testing.assert_allclose(mc(c), 0.0, atol=1e-12)


def test_three_dimensional_demonstrations_of_a_linear_spiral_are_learned():
    demos, A = spiral_demos(d=3)
    m = SEDS(n_components=2).fit(demos)
    X, V = stacked(demos)
    err = metrics.velocity_rmse(m(X), V) / np.sqrt(np.mean(np.sum(V**2, 1)))
    assert err < 0.02  # the data come from one stable linear expert: SEDS can represent them exactly
    checks.check_dynamical_system(m, scale=5.0, duration=60.0)


def test_same_seed_same_model_other_seed_other_start(lasa_fits):
    _, demos, _ = lasa_fits["GShape"]
    a = SEDS(n_restarts=1, random_state=5).fit(demos)
    b = SEDS(n_restarts=1, random_state=5).fit(demos)
    c = SEDS(n_restarts=1, random_state=6).fit(demos)
    np.testing.assert_array_equal(a.A_, b.A_)
    np.testing.assert_array_equal(a.means_, b.means_)
    assert not np.allclose(a.initial_model_.means_, c.initial_model_.means_)


def test_jacobian_is_the_derivative_of_the_field(lasa_fits):
    m, demos, _ = lasa_fits["Angle"]
    x = stacked(demos)[0][::17]
    J = m.jacobian(x)
    h = 1e-4
    num = np.stack([(m(x + h * e) - m(x - h * e)) / (2 * h) for e in np.eye(2)], axis=2)
    np.testing.assert_allclose(J, num, rtol=1e-5, atol=1e-7 * np.abs(num).max())
    np.testing.assert_allclose(m.jacobian(x[0]), J[0])


# -- LASA ---------------------------------------------------------------------------------------------

# Measured with the defaults (mean SEA of the 3 reproductions from the training starts [mm^2], V_rmse on
# the 270 training points [mm/s]), as the range over the OpenBLAS kernels and thread counts tried on one
# AMD EPYC (default threads; OMP_NUM_THREADS=1 under OPENBLAS_CORETYPE=Haswell and Sandybridge). The
# non-convex fit ends in a different local optimum when the last bits differ: Angle's SEA spans 358-501,
# while V_rmse stays within 4 %. The test allows 20 % around that measured range, not around one machine.
MEASURED_SEA = {"Sshape": (778.0, 821.0), "GShape": (862.0, 936.0), "Angle": (358.0, 501.0)}
MEASURED_VRMSE = {"Sshape": (12.1, 12.2), "GShape": (5.75, 5.8), "Angle": (11.3, 11.8)}


@pytest.mark.parametrize("shape", LASA_SHAPES)
def test_lasa_fit_improves_on_its_start_and_reproduces_the_shape(lasa_fits, shape):
    m, demos, refs = lasa_fits[shape]
    X, V = stacked(demos)
    err0 = metrics.velocity_rmse(m.initial_model_(X), V)
    err = metrics.velocity_rmse(m(X), V)
    assert err < 0.5 * err0
    assert m.objective_value_ < m.initial_objective_value_
    assert m.converged_
    roll = rollout(m, np.stack([d.pos[0] for d in demos]), dt=0.01, duration=60.0, tol=0.1)
    assert roll.converged.all()
    sea = np.mean([metrics.swept_error_area(roll.x[i], refs[i].pos) for i in range(3)])
    (sea_lo, sea_hi), (err_lo, err_hi) = MEASURED_SEA[shape], MEASURED_VRMSE[shape]
    assert 0.8 * sea_lo < sea < 1.2 * sea_hi, sea
    assert 0.9 * err_lo < err < 1.1 * err_hi, err


def test_likelihood_objective_learns_a_stable_lasa_model(lasa_fits):
    _, demos, refs = lasa_fits["Angle"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", SEDSConvergenceWarning)
        m = SEDS(objective="likelihood", n_restarts=1).fit(demos)
    X, V = stacked(demos)
    assert m.objective_value_ < m.initial_objective_value_
    assert metrics.velocity_rmse(m(X), V) < 0.5 * metrics.velocity_rmse(m.initial_model_(X), V)
    roll = rollout(m, np.stack([d.pos[0] for d in demos]), dt=0.01, duration=60.0, tol=0.1)
    assert roll.converged.all()


@pytest.mark.slow
def test_all_26_lasa_shapes_median_sea():
    seas = []
    for shape in lasa.SINGLE_NAMES:
        demos, refs = lasa_demos(shape)
        m = SEDS().fit(demos)
        roll = rollout(m, np.stack([d.pos[0] for d in demos]), dt=0.01, duration=60.0, tol=0.1)
        assert roll.converged.all(), shape
        seas += [metrics.swept_error_area(roll.x[i], refs[i].pos) for i in range(3)]
    med, q10, q90 = metrics.summary(seas)
    assert 300 < med < 520 and q90 < 1200, (med, q10, q90)


def test_convergence_failure_is_reported(lasa_fits):
    _, demos, _ = lasa_fits["Sshape"]
    with pytest.warns(SEDSConvergenceWarning, match=r"max_iter=3.*increase max_iter"):
        m = SEDS(max_iter=3, n_restarts=2).fit(demos)
    assert not m.converged_ and m.n_iter_ == 3


# -- GMM import / export ------------------------------------------------------------------------------


def analytic_gmm(goal=(1.0, -2.0)):
    """A 2-component SEDS model written by hand as a joint GMM over [x; xdot]."""
    goal = np.asarray(goal)
    A = np.array([[[-1.0, 2.0], [-2.0, -1.0]], [[-3.0, 0.5], [0.0, -0.5]]])
    mu = np.array([[4.0, 1.0], [-2.0, 3.0]])
    Sx = np.array([[[2.0, 0.3], [0.3, 1.0]], [[0.5, -0.1], [-0.1, 1.5]]])
    Q = np.array([[[0.2, 0.05], [0.05, 0.1]], [[0.3, 0.0], [0.0, 0.4]]])
    priors = np.array([0.3, 0.7])
    means = np.array([np.r_[mu[k], A[k] @ (mu[k] - goal)] for k in range(2)])
    covs = np.array(
        [np.block([[Sx[k], Sx[k] @ A[k].T], [A[k] @ Sx[k], A[k] @ Sx[k] @ A[k].T + Q[k]]]) for k in range(2)]
    )
    return priors, means, covs, A, goal


def gmr(priors, means, covs, x):
    """Gaussian mixture regression E[xdot | x] computed with scipy's densities (the oracle)."""
    d = means.shape[1] // 2
    w = np.array(
        [
            p * multivariate_normal(m[:d], c[:d, :d]).pdf(x)
            for p, m, c in zip(priors, means, covs, strict=True)
        ]
    ).T
    w /= w.sum(1, keepdims=True)
    out = 0
    for k, (m, c) in enumerate(zip(means, covs, strict=True)):
        out = out + w[:, k : k + 1] * (m[d:] + (x - m[:d]) @ np.linalg.solve(c[:d, :d], c[:d, d:]))
    return out


def test_analytic_gmm_round_trips_and_equals_gaussian_mixture_regression():
    priors, means, covs, A, goal = analytic_gmm()
    m = SEDS.from_gmm(priors, means, covs)
    np.testing.assert_allclose(m.goal, goal, atol=1e-12)  # the common equilibrium the components imply
    np.testing.assert_allclose(m.A_, A, atol=1e-12)
    x = np.random.default_rng(0).normal(size=(40, 2)) * 3
    np.testing.assert_allclose(m(x), gmr(priors, means, covs, x), rtol=1e-10, atol=1e-12)
    p2, m2, c2 = m.to_gmm()
    np.testing.assert_allclose(p2, priors, atol=1e-15)
    np.testing.assert_allclose(m2, means, atol=1e-12)
    np.testing.assert_allclose(c2, covs, atol=1e-12)
    checks.check_dynamical_system(m, scale=5.0, duration=30.0)


def test_fitted_model_round_trips_through_its_gmm(lasa_fits):
    m, demos, _ = lasa_fits["GShape"]
    back = SEDS.from_gmm(*m.to_gmm(), goal=m.goal)
    X, _ = stacked(demos)
    np.testing.assert_allclose(back(X), m(X), rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(m(X), gmr(*m.to_gmm(), X), rtol=1e-7, atol=1e-7)


def test_from_gmm_refuses_unstable_or_inconsistent_components():
    priors, means, covs, A, goal = analytic_gmm(goal=(0.0, 0.0))
    np.testing.assert_allclose(SEDS.from_gmm(priors, means, covs).goal, 0.0, atol=1e-12)
    # component 1 made unstable: A_1 = diag(0.2, -1) (Hurwitz-violating symmetric part)
    bad = covs.copy()
    A1 = np.diag([0.2, -1.0])
    Sx = covs[1, :2, :2]
    bad[1, 2:, :2] = A1 @ Sx
    bad[1, :2, 2:] = (A1 @ Sx).T
    bad[1, 2:, 2:] = A1 @ Sx @ A1.T + 0.1 * np.eye(2)
    bad_means = means.copy()
    bad_means[1, 2:] = A1 @ means[1, :2]
    with pytest.raises(ValueError, match="component 1 violates the SEDS stability condition"):
        SEDS.from_gmm(priors, bad_means, bad)
    m = SEDS.from_gmm(priors, bad_means, bad, check_stability=False)
    np.testing.assert_allclose(m.A_[1], A1, atol=1e-12)
    # a velocity mean that does not vanish at the common goal
    off = means.copy()
    off[0, 2:] += 0.5
    with pytest.raises(ValueError, match="component 0 has no equilibrium"):
        SEDS.from_gmm(priors, off, covs, goal=np.zeros(2))
    with pytest.raises(ValueError, match="positive definite"):
        SEDS.from_gmm(priors, means, -covs)
    with pytest.raises(ValueError, match="shape"):
        SEDS.from_gmm(priors, means[:, :3], covs)
    with pytest.raises(ValueError, match="sum to 1"):
        SEDS.from_gmm(priors * 2, means, covs)
    with pytest.raises(ValueError, match="NaN"):
        SEDS.from_gmm(priors, np.full_like(means, np.nan), covs)


# -- persistence ----------------------------------------------------------------------------------------


def test_state_and_file_round_trips_are_exact(lasa_fits, tmp_path):
    # from_state re-normalises and re-factorises what it is given, so under another OpenBLAS kernel
    # the rebuilt parameters and their evaluations may differ in the last bits: compared to 1e-12,
    # never to the last bit (the file itself stores the arrays exactly).
    m, demos, _ = lasa_fits["Sshape"]
    X, _ = stacked(demos)
    config, arrays = m.get_state()
    again = SEDS.from_state(config, arrays)
    config2, arrays2 = again.get_state()
    assert config2 == config and arrays2.keys() == arrays.keys()
    close = {"rtol": 1e-12, "atol": 1e-12}
    for key in arrays:
        np.testing.assert_allclose(arrays2[key], arrays[key], **close)
    np.testing.assert_allclose(again(X), m(X), **close)
    path = persistence.save(m, tmp_path / "seds.npz")
    back = persistence.load(path, SEDS)
    for key, value in back.get_state()[1].items():
        np.testing.assert_allclose(value, arrays[key], **close)
    np.testing.assert_allclose(back(X), m(X), **close)
    np.testing.assert_allclose(back.jacobian(X), m.jacobian(X), **close)
    assert back.get_params() == m.get_params()
    assert back.objective_value_ == m.objective_value_ and back.n_iter_ == m.n_iter_
    imported = SEDS.from_gmm(*analytic_gmm()[:3])
    back = persistence.load(persistence.save(imported, tmp_path / "gmm.npz"), SEDS)
    np.testing.assert_allclose(back(X), imported(X), **close)


def test_from_state_refuses_tampered_states(lasa_fits):
    m, _, _ = lasa_fits["Sshape"]
    config, arrays = m.get_state()
    unstable = dict(arrays, A=arrays["A"] + 10 * np.eye(2))
    with pytest.raises(ValueError, match="stability condition"):
        SEDS.from_state(config, unstable)
    with pytest.raises(ValueError, match="shape"):
        SEDS.from_state(config, dict(arrays, means=arrays["means"][:, :1]))
    with pytest.raises(ValueError, match="lacks"):
        SEDS.from_state(config, {k: v for k, v in arrays.items() if k != "priors"})
    with pytest.raises(ValueError, match="sum to 1"):
        SEDS.from_state(config, dict(arrays, priors=arrays["priors"] * 0.5))
    with pytest.raises(ValueError, match="objective"):
        SEDS.from_state(dict(config, objective="elbo"), arrays)
    with pytest.raises(ValueError, match="positive definite"):
        SEDS.from_state(config, dict(arrays, covariances=-arrays["covariances"]))


# -- parameters and bad input ---------------------------------------------------------------------------


def test_parameters_are_stored_and_validated_at_fit():
    m = SEDS(n_components=4, objective="likelihood", tol=1e-5)
    assert m.get_params()["n_components"] == 4 and m.get_params()["objective"] == "likelihood"
    assert m.set_params(n_components=3, goal=[1.0, 2.0]) is m
    assert m.get_params()["n_components"] == 3 and m.get_params()["goal"] == [1.0, 2.0]
    assert "n_components=3" in repr(m)
    with pytest.raises(ValueError, match="invalid parameter"):
        m.set_params(n_gaussians=3)
    demos, _ = spiral_demos()
    for kwargs, exc, match in [
        ({"n_components": 0}, ValueError, "n_components"),
        ({"n_components": -2}, ValueError, "n_components"),
        ({"n_components": 2.5}, TypeError, "n_components"),
        ({"objective": "elbo"}, ValueError, "objective"),
        ({"n_restarts": 0}, ValueError, "n_restarts"),
        ({"max_iter": 0}, ValueError, "max_iter"),
        ({"tol": -1.0}, ValueError, "tol"),
        ({"tol": "1e-6"}, TypeError, "tol"),
        ({"stability_margin": 0.0}, ValueError, "stability_margin"),
        ({"random_state": -1}, ValueError, "random_state"),
        ({"goal": [0.0, 0.0, 0.0]}, ValueError, "goal"),
        ({"goal": [np.nan, 0.0]}, ValueError, "goal"),
        ({"n_components": 100}, ValueError, "samples"),
    ]:
        with pytest.raises(exc, match=match):
            SEDS(**kwargs).fit(demos)


def test_bad_demonstrations_are_refused():
    good, _ = spiral_demos()
    nan = SimpleNamespace(pos=np.array([[0.0, 1.0], [np.nan, 2.0]]), vel=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        SEDS().fit([good[0], nan])
    with pytest.raises(ValueError, match="empty"):
        SEDS().fit([])
    with pytest.raises(TypeError, match="Demonstration"):
        SEDS().fit(None)
    with pytest.raises(TypeError, match="pos"):
        SEDS().fit([np.zeros((5, 2))])
    other_dim = Demonstration(np.ones((40, 3)), np.ones((40, 3)), np.arange(40.0))
    with pytest.raises(ValueError, match="shape"):
        SEDS().fit([good[0], other_dim])
    mismatched = SimpleNamespace(pos=np.ones((40, 2)), vel=np.ones((39, 2)))
    with pytest.raises(ValueError, match="does not match"):
        SEDS().fit(mismatched)
    still = Demonstration(np.zeros((40, 2)), np.zeros((40, 2)), np.arange(40.0))
    with pytest.raises(ValueError, match="do not move"):
        SEDS(n_components=2).fit(still)


def test_unfitted_model_and_bad_query_points(lasa_fits):
    m = SEDS()
    for call in (
        lambda: m(np.zeros(2)),
        lambda: m.goal,
        lambda: m.jacobian(np.zeros(2)),
        m.to_gmm,
        m.get_state,
    ):
        with pytest.raises(NotFittedError, match="not fitted"):
            call()
    fitted, _, _ = lasa_fits["Sshape"]
    with pytest.raises(ValueError, match="shape"):
        fitted(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        fitted(np.array([[0.0, np.inf]]))
    assert fitted(np.zeros((0, 2))).shape == (0, 2)
