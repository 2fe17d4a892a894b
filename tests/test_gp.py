"""Tests of rds_gym.gp against scikit-learn's GaussianProcessRegressor (and its kernels) as an oracle."""

from __future__ import annotations

import logging
import math
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, WhiteKernel
from sklearn.gaussian_process.kernels import ConstantKernel as C

import rds_gym.gp as gp_module
from rds_gym.gp import (
    DEFAULT_BOUNDS,
    GaussianProcess,
    GrowingCholesky,
    NotFittedError,
    OptimizationProgress,
    SlowOptimizationWarning,
    SquaredExponential,
    squared_exponential,
)
from rds_gym.gp.kernel import sq_dists
from rds_gym.gp.likelihood import log_marginal_likelihood, log_marginal_likelihood_from_factor

JITTER = 1e-10


def make_data(n: int, d: int, m: int, seed: int = 0, noise: float = 0.05):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-2.0, 2.0, (n, d))
    W = rng.standard_normal((d, m))
    Y = np.sin(X @ W) + noise * rng.standard_normal((n, m))
    return X, Y, rng


def sk_fixed(sk2: float, ell: float, sn2: float) -> GaussianProcessRegressor:
    """Oracle with the noise on the diagonal via ``alpha``: its std is the latent one."""
    kernel = C(sk2, "fixed") * RBF(math.sqrt(ell), "fixed")
    return GaussianProcessRegressor(kernel, alpha=sn2 + JITTER, optimizer=None)


def sk_white(sk2: float, ell: float, sn2: float, fixed: bool = True) -> GaussianProcessRegressor:
    b = "fixed" if fixed else (1e-5, 1e5)
    kernel = C(sk2, b) * RBF(math.sqrt(ell), b) + WhiteKernel(sn2, b)
    return GaussianProcessRegressor(kernel, alpha=JITTER, optimizer=None)


def assert_documented_jitter(gp: GaussianProcess) -> None:
    """jitter_ is the configured jitter or a 10^k escalation of 1e-12 (sk2 + sn2), <= 1e-6 (sk2 + sn2)."""
    if gp.jitter_ == gp.jitter:
        return
    scale = gp.signal_variance + gp.noise_variance
    k = math.log10(gp.jitter_ / max(gp.jitter, 1e-12 * scale))
    assert gp.jitter_ > gp.jitter and k == pytest.approx(round(k), abs=1e-9)
    assert gp.jitter_ <= 1e-6 * scale * (1 + 1e-12)


def dense_cov(gp: GaussianProcess) -> np.ndarray:
    X = gp.X_train_
    K = squared_exponential(X, X, gp.signal_variance, gp.squared_length_scale)
    return K + (gp.noise_variance + gp.jitter_) * np.eye(len(X))


# --------------------------------------------------------------------------- kernel
def test_squared_exponential_matches_sklearn_kernel():
    rng = np.random.default_rng(1)
    A, B = rng.normal(size=(7, 3)) * 3 + 50.0, rng.normal(size=(5, 3)) * 3 + 50.0
    ours = squared_exponential(A, B, 2.5, 4.0)
    ref = (C(2.5) * RBF(2.0))(A, B)
    assert ours.shape == (7, 5)
    np.testing.assert_allclose(ours, ref, rtol=1e-12, atol=0)
    # Identical points: distance clipped at 0, never above sigma_k^2.
    K = squared_exponential(A, A, 2.5, 4.0)
    assert np.all(K <= 2.5)
    np.testing.assert_allclose(np.diag(K), 2.5, rtol=1e-13)


def test_squared_exponential_validation():
    with pytest.raises(ValueError, match="squared_length_scale"):
        squared_exponential(np.zeros((2, 2)), np.zeros((2, 2)), 1.0, -1.0)
    with pytest.raises(ValueError, match="A contains NaN"):
        squared_exponential(np.full((2, 2), np.nan), np.zeros((2, 2)), 1.0, 1.0)
    with pytest.raises(ValueError, match="same number of features"):
        squared_exponential(np.zeros((2, 2)), np.zeros((2, 3)), 1.0, 1.0)


# ------------------------------------------------------------------ predictions
@pytest.mark.parametrize(
    ("n", "d", "m", "hyper"),
    [
        (40, 1, 1, (1.0, 0.5, 0.01)),
        (60, 2, 2, (2.0, 0.3, 0.05)),
        (50, 3, 4, (0.7, 2.0, 0.2)),
        (30, 5, 1, (5.0, 8.0, 1e-3)),
    ],
)
def test_predict_matches_sklearn(n, d, m, hyper):
    sk2, ell, sn2 = hyper
    X, Y, rng = make_data(n, d, m, seed=n + d)
    ours = GaussianProcess(sk2, ell, sn2, jitter=JITTER).fit(X, Y)
    Q = np.vstack([rng.uniform(-3.0, 3.0, (25, d)), X[:5]])  # includes training inputs
    mu, var = ours.predict(Q, return_var=True)
    ref_mu, ref_std = sk_fixed(sk2, ell, sn2).fit(X, Y).predict(Q, return_std=True)
    ref_mu = ref_mu.reshape(len(Q), m)
    ref_var = (ref_std**2).reshape(len(Q), -1)[:, 0]
    assert mu.shape == (len(Q), m) and var.shape == (len(Q),)
    np.testing.assert_allclose(mu, ref_mu, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(var, ref_var, rtol=1e-8, atol=1e-14)
    # With a WhiteKernel sklearn's std includes the observation noise.
    _, std_w = sk_white(sk2, ell, sn2).fit(X, Y).predict(Q, return_std=True)
    _, var_n = ours.predict(Q, return_var=True, include_noise=True)
    np.testing.assert_allclose(var_n, (std_w**2).reshape(len(Q), -1)[:, 0], rtol=1e-8)


def test_one_dimensional_targets_and_single_point():
    X, Y, rng = make_data(30, 2, 1, seed=3)
    y = Y[:, 0]
    ours = GaussianProcess(1.5, 0.6, 0.02).fit(X, y)
    assert ours.Y_train_.shape == (30,) and ours.alpha_.shape == (30,)
    Q = rng.uniform(-2, 2, (6, 2))
    mu, var = ours.predict(Q, return_var=True)
    assert mu.shape == (6,)
    ref = sk_fixed(1.5, 0.6, 0.02).fit(X, y).predict(Q)
    np.testing.assert_allclose(mu, ref, rtol=1e-8, atol=1e-12)
    m0, v0 = ours.predict(Q[0], return_var=True)
    assert np.ndim(m0) == 0 and isinstance(v0, float)
    assert m0 == pytest.approx(mu[0], rel=1e-12, abs=1e-14)
    assert v0 == pytest.approx(var[0], rel=1e-12, abs=1e-14)


def test_single_point_matches_batch_multi_output():
    X, Y, rng = make_data(50, 3, 3, seed=4)
    ours = GaussianProcess(1.2, 0.8, 0.05).fit(X, Y)
    Q = rng.uniform(-2, 2, (5, 3))
    mu, var = ours.predict(Q, return_var=True)
    for i, q in enumerate(Q):
        m_i, v_i = ours.predict(q, return_var=True)
        assert m_i.shape == (3,)
        np.testing.assert_allclose(m_i, mu[i], rtol=1e-12, atol=1e-14)
        assert v_i == pytest.approx(var[i], rel=1e-10, abs=1e-15)
        np.testing.assert_allclose(ours.predict(q), mu[i], rtol=1e-12, atol=1e-14)
    _, v_noise = ours.predict(Q[0], return_var=True, include_noise=True)
    assert v_noise == pytest.approx(var[0] + 0.05, rel=1e-12)
    assert ours.predict(np.empty((0, 3))).shape == (0, 3)


def test_batch_blocks_match_unblocked(monkeypatch):
    X, Y, rng = make_data(80, 2, 2, seed=5)
    ours = GaussianProcess(1.0, 0.4, 0.05).fit(X, Y)
    Q = rng.uniform(-2, 2, (300, 2))
    mu, var = ours.predict(Q, return_var=True)
    monkeypatch.setattr(gp_module.process, "_BLOCK_ENTRIES", 1)  # forces blocks of _MIN_BLOCK_ROWS
    mu_b, var_b = ours.predict(Q, return_var=True)
    np.testing.assert_allclose(mu_b, mu, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(var_b, var, rtol=1e-10, atol=1e-15)


# ----------------------------------------------------------- marginal likelihood
def test_log_marginal_likelihood_and_gradient_match_sklearn():
    sk2, ell, sn2 = 1.7, 0.8, 0.05
    X, Y, _ = make_data(60, 3, 2, seed=6, noise=0.1)
    ours = GaussianProcess(sk2, ell, sn2, jitter=JITTER).fit(X, Y)
    ref = sk_white(sk2, ell, sn2, fixed=False).fit(X, Y)
    theta = np.log([sk2, ell, sn2])
    ref_lml, ref_grad = ref.log_marginal_likelihood(ref.kernel_.theta, eval_gradient=True)
    assert ours.log_marginal_likelihood() == pytest.approx(ref_lml, rel=1e-10)
    lml, grad = ours.log_marginal_likelihood(theta, eval_gradient=True)
    assert lml == pytest.approx(ref_lml, rel=1e-10)
    # sklearn differentiates w.r.t. log(sqrt(l)) = 0.5 log(l): its length-scale entry is 2x ours.
    np.testing.assert_allclose(grad * np.array([1.0, 2.0, 1.0]), ref_grad, rtol=1e-7)
    lml_none, grad_none = ours.log_marginal_likelihood(eval_gradient=True)
    assert lml_none == pytest.approx(lml, rel=1e-12)
    np.testing.assert_allclose(grad_none, grad, rtol=1e-10)
    # At another theta, still equal to sklearn.
    theta2 = np.log([0.5, 2.0, 0.2])
    ref2 = ref.log_marginal_likelihood(np.log([0.5, math.sqrt(2.0), 0.2]))
    assert ours.log_marginal_likelihood(theta2) == pytest.approx(ref2, rel=1e-10)


def test_log_marginal_likelihood_gradient_finite_differences():
    X, Y, _ = make_data(40, 2, 3, seed=7, noise=0.1)
    ours = GaussianProcess(1.0, 0.5, 0.1).fit(X, Y)
    theta = np.log([1.3, 0.7, 0.08])
    _, grad = ours.log_marginal_likelihood(theta, eval_gradient=True)
    h = 1e-6
    fd = [
        (ours.log_marginal_likelihood(theta + h * e) - ours.log_marginal_likelihood(theta - h * e)) / (2 * h)
        for e in np.eye(3)
    ]
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-6)


def test_log_marginal_likelihood_theta_validation():
    X, Y, _ = make_data(10, 2, 1)
    ours = GaussianProcess().fit(X, Y)
    with pytest.raises(ValueError, match="theta must be 3 finite values"):
        ours.log_marginal_likelihood([0.0, 1.0])


# ------------------------------------------------------------------ incremental
def assert_same_model(a: GaussianProcess, b: GaussianProcess, Q: np.ndarray, tol: float = 1e-10):
    np.testing.assert_allclose(a.X_train_, b.X_train_, rtol=0, atol=0)
    np.testing.assert_allclose(a.L_, b.L_, rtol=0, atol=tol)
    np.testing.assert_allclose(a.alpha_, b.alpha_, rtol=tol, atol=tol)
    mu_a, var_a = a.predict(Q, return_var=True)
    mu_b, var_b = b.predict(Q, return_var=True)
    np.testing.assert_allclose(mu_a, mu_b, rtol=tol, atol=tol)
    np.testing.assert_allclose(var_a, var_b, rtol=tol, atol=tol)
    assert a.log_marginal_likelihood() == pytest.approx(b.log_marginal_likelihood(), rel=tol)


@pytest.mark.parametrize("k", [1, 5, 16])
def test_add_equals_batch_fit_across_capacity_doubling(k):
    X, Y, rng = make_data(70, 2, 2, seed=8)
    Q = rng.uniform(-2.5, 2.5, (40, 2))
    full = GaussianProcess(1.3, 0.5, 0.05).fit(X, Y)
    inc = GaussianProcess(1.3, 0.5, 0.05).fit(X[:k], Y[:k])
    caps = set()
    for i in range(k, len(X)):
        inc.add(X[i], Y[i][None, :] if i % 2 else Y[i])  # (m,) and (1, m) both accepted
        caps.add(inc._cap)
    assert len(caps) >= 2, "the test must cross at least one capacity-doubling boundary"
    assert inc.n_train_ == full.n_train_ == 70
    assert inc.jitter_ == full.jitter_
    assert_same_model(inc, full, Q)


def test_many_adds_do_not_drift_from_batch_fit():
    X, Y, rng = make_data(400, 2, 3, seed=14, noise=0.01)
    inc = GaussianProcess(1.0, 0.2, 1e-3)
    for x, y in zip(X, Y, strict=True):
        inc.add(x, y)
    full = GaussianProcess(1.0, 0.2, 1e-3).fit(X, Y)
    scale = np.abs(full.alpha_).max()
    np.testing.assert_allclose(inc.alpha_, full.alpha_, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(inc.L_, full.L_, rtol=0, atol=1e-10)
    Q = rng.uniform(-2, 2, (50, 2))
    np.testing.assert_allclose(inc.predict(Q), full.predict(Q), rtol=0, atol=1e-10)


def test_add_on_unfitted_model_is_fit_on_one_point():
    X, Y, rng = make_data(25, 3, 2, seed=9)
    Q = rng.uniform(-2, 2, (10, 3))
    a = GaussianProcess(0.9, 1.1, 0.03).add(X[0], Y[0])
    b = GaussianProcess(0.9, 1.1, 0.03).fit(X[:1], Y[:1])
    assert_same_model(a, b, Q, tol=1e-15)
    for i in range(1, 25):
        a.add(X[i][None, :], Y[i])
    assert_same_model(a, GaussianProcess(0.9, 1.1, 0.03).fit(X, Y), Q)
    # Scalar targets -> 1-D model.
    c = GaussianProcess().add(X[0], 0.5).add(X[1], np.float64(-0.2))
    assert c.Y_train_.shape == (2,) and np.ndim(c.predict(X[2])) == 0


def test_add_input_validation():
    X, Y, _ = make_data(10, 2, 2)
    ours = GaussianProcess().fit(X, Y)
    with pytest.raises(ValueError, match=r"x must have shape \(2,\)"):
        ours.add(np.zeros(3), np.zeros(2))
    with pytest.raises(ValueError, match="y must have 2 value"):
        ours.add(np.zeros(2), np.zeros(3))
    with pytest.raises(ValueError, match="x contains NaN"):
        ours.add(np.array([np.nan, 0.0]), np.zeros(2))
    with pytest.raises(ValueError, match="y contains NaN or infinity"):
        ours.add(np.zeros(2), np.array([0.0, np.inf]))
    assert ours.n_train_ == 10


# ------------------------------------------------------------------- duplicates
def test_exact_duplicates_with_tiny_noise_fit_and_add():
    rng = np.random.default_rng(10)
    base = rng.uniform(-1, 1, (15, 2))
    X = np.vstack([base, base, base[:5]])
    Y = np.sin(X) + 0.01 * rng.standard_normal(X.shape)
    ours = GaussianProcess(1.0, 0.5, noise_variance=1e-12).fit(X, Y)
    assert_documented_jitter(ours)
    np.testing.assert_allclose(ours.L_ @ ours.L_.T, dense_cov(ours), atol=1e-12)
    Q = rng.uniform(-1.5, 1.5, (20, 2))
    mu, var = ours.predict(Q, return_var=True)
    assert np.isfinite(mu).all() and np.isfinite(var).all()
    for i in range(5):
        ours.add(base[i], Y[i])
    assert ours.n_train_ == len(X) + 5
    assert_documented_jitter(ours)
    np.testing.assert_allclose(ours.L_ @ ours.L_.T, dense_cov(ours), atol=1e-12)
    mu, var = ours.predict(Q, return_var=True)
    assert np.isfinite(mu).all() and np.isfinite(var).all()
    assert np.all(var >= 0)


def test_jitter_escalation_is_recorded_and_documented():
    x = np.array([[0.1, 0.2], [0.5, -0.3]])
    X = np.vstack([x, x, x])  # exact duplicates, noise below float resolution
    Y = np.arange(6.0).reshape(6, 1)
    ours = GaussianProcess(2.0, 1.0, noise_variance=1e-20, jitter=0.0).fit(X, Y)
    assert ours.jitter_ > 0
    assert_documented_jitter(ours)
    np.testing.assert_allclose(ours.L_ @ ours.L_.T, dense_cov(ours), rtol=0, atol=1e-14)
    assert np.isfinite(ours.predict(X)).all()

    # add() of a duplicate to a model whose jitter cannot regularise it refactorises.
    distinct = GaussianProcess(2.0, 1.0, noise_variance=1e-20, jitter=0.0).fit(x, Y[:2])
    assert distinct.jitter_ == 0.0
    distinct.add(x[0], [7.0])
    assert distinct.n_train_ == 3 and distinct.jitter_ > 0
    assert_documented_jitter(distinct)
    np.testing.assert_allclose(distinct.L_ @ distinct.L_.T, dense_cov(distinct), atol=1e-14)
    assert np.isfinite(distinct.predict(x)).all()


def test_duplicate_with_normal_noise_add_equals_fit():
    X, Y, rng = make_data(20, 2, 2, seed=11)
    Xd = np.vstack([X, X[3], X[3]])
    Yd = np.vstack([Y, Y[3] + 0.1, Y[3] - 0.1])
    inc = GaussianProcess(1.0, 0.5, 0.1).fit(X, Y)
    inc.add(X[3], Y[3] + 0.1).add(X[3], Y[3] - 0.1)
    assert_same_model(inc, GaussianProcess(1.0, 0.5, 0.1).fit(Xd, Yd), rng.uniform(-2, 2, (9, 2)))


def test_factorisation_failure_raises_and_add_leaves_model_unchanged(monkeypatch):
    x = np.array([[0.1, 0.2], [0.5, -0.3]])
    monkeypatch.setattr(gp_module.cholesky, "JITTER_MAX_REL", 1e-30)  # forbid any escalation
    with pytest.raises(np.linalg.LinAlgError, match="jitter"):
        GaussianProcess(2.0, 1.0, noise_variance=1e-20, jitter=0.0).fit(np.vstack([x, x]), [1, 2, 3, 4])
    ours = GaussianProcess(2.0, 1.0, noise_variance=1e-20, jitter=0.0).fit(x, [1.0, 2.0])
    before = ours.predict(x)
    with pytest.raises(np.linalg.LinAlgError, match="jitter"):
        ours.add(x[1], 5.0)
    assert ours.n_train_ == 2 and ours.jitter_ == 0.0
    np.testing.assert_array_equal(ours.predict(x), before)


# --------------------------------------------------------------- optimisation
def test_optimize_hyperparameters_matches_sklearn_optimum():
    X, Y, _ = make_data(80, 2, 2, seed=12, noise=0.1)
    bounds = ((1e-3, 1e3), (1e-3, 1e3), (1e-5, 1e1))
    ours = GaussianProcess(jitter=JITTER).optimize_hyperparameters(
        X, Y, n_restarts=3, bounds=bounds, random_state=0
    )
    kernel = (
        C(1.0, bounds[0])
        * RBF(1.0, tuple(math.sqrt(b) for b in bounds[1]))
        + WhiteKernel(0.1, bounds[2])
    )  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref = GaussianProcessRegressor(kernel, alpha=JITTER, n_restarts_optimizer=3, random_state=0).fit(X, Y)
    ours_lml = ours.log_marginal_likelihood()
    assert ours_lml >= ref.log_marginal_likelihood_value_ - 1e-6 * abs(ours_lml) - 1e-6
    # The result is fitted and consistent with its own hyper-parameters.
    assert ours.n_train_ == 80
    theta = np.log([ours.signal_variance, ours.squared_length_scale, ours.noise_variance])
    assert ours.log_marginal_likelihood(theta) == pytest.approx(ours_lml, rel=1e-12)
    # Deterministic given random_state.
    again = GaussianProcess(jitter=JITTER).optimize_hyperparameters(
        X, Y, n_restarts=3, bounds=bounds, random_state=0
    )
    assert again.get_params() == ours.get_params()


def test_optimize_hyperparameters_respects_bounds_and_validates():
    X, Y, _ = make_data(30, 1, 1, seed=13)
    bounds = ((0.5, 0.6), (1e-2, 1e2), (1e-3, 1e-1))
    ours = GaussianProcess().optimize_hyperparameters(X, Y[:, 0], n_restarts=1, bounds=bounds)
    assert 0.5 * (1 - 1e-12) <= ours.signal_variance <= 0.6 * (1 + 1e-12)
    with pytest.raises(ValueError, match="bounds"):
        ours.optimize_hyperparameters(X, Y, bounds=((1, 2), (1, 2)))
    with pytest.raises(ValueError, match="n_restarts"):
        ours.optimize_hyperparameters(X, Y, n_restarts=-1)
    with pytest.raises(TypeError, match="n_restarts"):
        ours.optimize_hyperparameters(X, Y, n_restarts=1.5)
    with pytest.raises(TypeError, match="callback"):
        ours.optimize_hyperparameters(X, Y, callback="print")


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    ("kwargs", "error", "name"),
    [
        ({"signal_variance": 0.0}, ValueError, "signal_variance"),
        ({"signal_variance": -1.0}, ValueError, "signal_variance"),
        ({"signal_variance": "1.0"}, TypeError, "signal_variance"),
        ({"squared_length_scale": float("nan")}, ValueError, "squared_length_scale"),
        ({"squared_length_scale": 0.0}, ValueError, "squared_length_scale"),
        ({"squared_length_scale": None}, TypeError, "squared_length_scale"),
        ({"noise_variance": float("inf")}, ValueError, "noise_variance"),
        ({"noise_variance": -1e-3}, ValueError, "noise_variance"),
        ({"noise_variance": True}, TypeError, "noise_variance"),
        ({"jitter": -1e-12}, ValueError, "jitter"),
        ({"jitter": "a lot"}, TypeError, "jitter"),
    ],
)
def test_invalid_hyperparameters_are_refused_at_fit(kwargs, error, name):
    X, Y, _ = make_data(10, 2, 1)
    gp = GaussianProcess(**kwargs)  # scikit-learn style: __init__ only stores
    assert gp.get_params()[name] is kwargs[name]
    with pytest.raises(error, match=name):
        gp.fit(X, Y)
    assert not hasattr(gp, "L_")
    with pytest.raises(error, match=name):
        GaussianProcess().set_params(**kwargs).fit(X, Y)
    with pytest.raises(error, match=name):
        GaussianProcess(**kwargs).add(X[0], Y[0])
    with pytest.raises(error, match=name):
        GaussianProcess(**kwargs).optimize_hyperparameters(X, Y, n_restarts=0)
    if name != "jitter":
        with pytest.raises(error, match=name):
            SquaredExponential(**kwargs)


def test_length_scale_was_renamed():
    """The old keyword is refused loudly (it meant the paper's squared l, not scikit-learn's length)."""
    for call in (
        lambda: GaussianProcess(length_scale=0.5),
        lambda: GaussianProcess().set_params(length_scale=0.5),
        lambda: SquaredExponential(length_scale=0.5),
    ):
        with pytest.raises(TypeError, match="length_scale was renamed squared_length_scale") as info:
            call()
        assert "squared_length_scale=length**2" in str(info.value)
    with pytest.raises(TypeError, match="unexpected keyword"):
        GaussianProcess(lengthscale=0.5)
    with pytest.raises(ValueError, match="invalid parameter"):
        GaussianProcess().set_params(alpha=1.0)


def test_fit_input_validation():
    X, Y, _ = make_data(10, 2, 2)
    gp = GaussianProcess()
    bad = X.copy()
    bad[3, 1] = np.nan
    with pytest.raises(ValueError, match="X contains NaN or infinity"):
        gp.fit(bad, Y)
    bad = Y.copy()
    bad[0, 0] = np.inf
    with pytest.raises(ValueError, match="Y contains NaN or infinity"):
        gp.fit(X, bad)
    with pytest.raises(ValueError, match="inconsistent numbers of samples: X has 10, Y has 9"):
        gp.fit(X, Y[:9])
    with pytest.raises(ValueError, match="X is empty"):
        gp.fit(np.empty((0, 2)), np.empty((0, 2)))
    with pytest.raises(ValueError, match="X must be a 2-D array"):
        gp.fit(X[:, 0], Y)
    with pytest.raises(ValueError, match="Y must be 1-D"):
        gp.fit(X, Y[:, :, None])
    with pytest.raises(ValueError, match="X has no features"):
        gp.fit(np.empty((3, 0)), np.zeros(3))
    with pytest.raises(ValueError, match="Y has no output columns"):
        gp.fit(X, np.empty((10, 0)))


def test_predict_validation_and_not_fitted():
    gp = GaussianProcess()
    with pytest.raises(NotFittedError, match="not fitted"):
        gp.predict(np.zeros((1, 2)))
    with pytest.raises(NotFittedError):
        gp.log_marginal_likelihood()
    assert not hasattr(gp, "L_") and not hasattr(gp, "alpha_")
    assert issubclass(NotFittedError, ValueError) and issubclass(NotFittedError, AttributeError)
    X, Y, _ = make_data(10, 2, 2)
    gp.fit(X, Y)
    with pytest.raises(ValueError, match="fitted with d=2"):
        gp.predict(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="fitted with d=2"):
        gp.predict(np.zeros(3))
    with pytest.raises(ValueError, match="X contains NaN"):
        gp.predict(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="X contains NaN"):
        gp.predict(np.array([[0.0, np.inf]]))
    with pytest.raises(ValueError, match="shape"):
        gp.predict(np.zeros((1, 1, 2)))
    # A 1-D input is one point; with d=1, N points must be passed as (N, 1).
    gp1 = GaussianProcess().fit(X[:, :1], Y)
    assert gp1.predict(np.array([0.3])).shape == (2,)
    assert gp1.predict(np.zeros((4, 1))).shape == (4, 2)
    with pytest.raises(ValueError, match="fitted with d=1"):
        gp1.predict(np.zeros(4))


def test_params_repr_and_readonly_attributes():
    gp = GaussianProcess(2.0, 3.0, 0.5, jitter=0.0)
    assert gp.get_params() == {
        "signal_variance": 2.0,
        "squared_length_scale": 3.0,
        "noise_variance": 0.5,
        "jitter": 0.0,
    }
    assert repr(gp) == (
        "GaussianProcess(signal_variance=2.0, squared_length_scale=3.0, noise_variance=0.5, jitter=0.0)"
    )
    X, Y, _ = make_data(8, 2, 1)
    gp.fit(X, Y)
    with pytest.raises(ValueError):
        gp.L_[0, 0] = 1.0  # read-only view into the live factor
    # Parameters changed after fit only take effect at the next fit.
    before = gp.predict(X)
    gp.set_params(squared_length_scale=10.0)
    np.testing.assert_array_equal(gp.predict(X), before)
    # Clone round trip, scikit-learn style.
    clone = GaussianProcess(**gp.get_params())
    assert clone.get_params() == gp.get_params()
    assert gp.kernel_ == SquaredExponential(2.0, 3.0, 0.5)  # hyper-parameters as fitted


# -------------------------------------------------------------------- property
@settings(max_examples=40, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 25),
    d=st.integers(1, 3),
    log_sk2=st.floats(-3, 3),
    log_ell=st.floats(-2, 2),
    log_sn2=st.floats(-8, 0),
)
def test_variance_bounds_and_far_field_reversion(seed, n, d, log_sk2, log_ell, log_sn2):
    sk2, ell, sn2 = 10.0**log_sk2, 10.0**log_ell, 10.0**log_sn2
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (n, d))
    Y = rng.normal(size=(n, 2)) * math.sqrt(sk2)
    gp = GaussianProcess(sk2, ell, sn2).fit(X, Y)
    Q = rng.uniform(-2, 2, (10, d))
    _, var = gp.predict(Q, return_var=True)
    assert np.all(var >= 0) and np.all(var <= sk2)
    # Far from every training input (distance^2 >> 2 l * 745) the kernel underflows:
    # the controller vanishes (u -> 0) and the prior variance is recovered.
    far = np.full(d, 3.0 + 40.0 * math.sqrt(ell))
    mu_far, var_far = gp.predict(far, return_var=True)
    np.testing.assert_allclose(mu_far, 0.0, atol=1e-12 * (1 + np.abs(Y).max()))
    assert var_far == pytest.approx(sk2, rel=1e-12)


# ------------------------------------------------------------------ kernel object
def test_kernel_names_length_and_sklearn_equivalence():
    kern = SquaredExponential(2.5, 4.0, 0.3)
    assert kern.squared_length_scale == kern.l == 4.0
    assert kern.length == 2.0  # sqrt(l): scikit-learn's RBF length_scale
    assert kern.hyperparameters() == {
        "signal_variance": 2.5,
        "squared_length_scale": 4.0,
        "noise_variance": 0.3,
    }
    assert kern.bounds == DEFAULT_BOUNDS
    np.testing.assert_allclose(kern.theta, np.log([2.5, 4.0, 0.3]), rtol=1e-15)
    assert SquaredExponential.from_theta(kern.theta) == kern
    with pytest.raises(AttributeError):
        kern.length = 3.0  # read-only
    with pytest.raises(AttributeError):
        kern.squared_length_scale = 3.0
    rng = np.random.default_rng(2)
    X = rng.normal(size=(9, 2))
    ref = C(2.5) * RBF(kern.length) + WhiteKernel(0.3)
    np.testing.assert_allclose(kern.covariance(X), ref(X), rtol=1e-12)
    np.testing.assert_allclose(kern(X[:4], X[4:]), ref(X[:4], X[4:]), rtol=1e-12)  # no noise off the diagonal
    with pytest.raises(ValueError, match="same number of features"):
        kern(X, X[:, :1])


def test_kernel_gradient_matches_finite_differences_and_sklearn():
    rng = np.random.default_rng(3)
    X = rng.uniform(-1.0, 1.0, (12, 3))
    kern = SquaredExponential(1.7, 0.6, 0.05)
    K, dK = kern.covariance_gradient(X)
    assert dK.shape == (12, 12, 3)
    np.testing.assert_allclose(K, kern.covariance(X), rtol=1e-15)
    h = 1e-6
    for j, e in enumerate(np.eye(3)):
        fd = kern.with_theta(kern.theta + h * e).covariance(X) - kern.with_theta(
            kern.theta - h * e
        ).covariance(X)
        np.testing.assert_allclose(dK[..., j], fd / (2 * h), rtol=1e-7, atol=1e-9)
    # scikit-learn differentiates w.r.t. log(length) = log(l) / 2: its length entry is twice ours.
    _, ref = (C(1.7) * RBF(kern.length) + WhiteKernel(0.05))(X, eval_gradient=True)
    np.testing.assert_allclose(dK * np.array([1.0, 2.0, 1.0]), ref, rtol=1e-10, atol=1e-14)


def test_kernel_with_theta_keeps_bounds_and_bounds_are_checked():
    b = ((1.0, 2.0), (0.1, 0.2), (1e-3, 1e-2))
    kern = SquaredExponential(1.5, 0.15, 5e-3, bounds=b)
    assert kern.with_theta(np.zeros(3)).bounds == b
    np.testing.assert_allclose(kern.log_bounds, np.log(b))
    with pytest.raises(ValueError, match="theta must be 3 values"):
        SquaredExponential.from_theta([0.0, 1.0])


# ----------------------------------------------------------- growing Cholesky
def test_growing_cholesky_append_equals_full_factorisation():
    rng = np.random.default_rng(4)
    X = rng.uniform(-1, 1, (40, 2))
    kern = SquaredExponential(1.3, 0.4, 0.02)
    jitter = 1e-10

    def latent_gram(n):
        return kern(X[:n])

    chol = GrowingCholesky(kern.signal_variance, kern.noise_variance)
    chol.factorize(latent_gram, 5, jitter)
    for i in range(5, 40):
        if chol.n == chol.capacity:
            chol.reserve(2 * chol.capacity)
        row, pivot = chol.append(kern(X[:i], X[i : i + 1])[:, 0], latent_gram)
        assert pivot == chol.L[i, i] and row.shape == (i,)
    assert chol.capacity >= 40 and chol.n == 40
    full = np.linalg.cholesky(kern.covariance(X) + jitter * np.eye(40))
    np.testing.assert_allclose(chol.L, full, rtol=0, atol=1e-12)
    assert np.all(np.triu(chol.L, 1) == 0)
    b = rng.normal(size=40)
    np.testing.assert_allclose(chol.L @ chol.solve_lower(b), b, atol=1e-12)
    np.testing.assert_allclose(chol.L.T @ chol.solve_upper(b), b, atol=1e-12)
    B = rng.normal(size=(40, 3))
    np.testing.assert_allclose(chol.L @ chol.solve_columns(B, lower=True), B, atol=1e-12)
    assert chol.log_det() == pytest.approx(0.5 * np.linalg.slogdet(full @ full.T)[1], rel=1e-12)


def test_growing_cholesky_duplicate_escalates_or_leaves_factor_unchanged(monkeypatch):
    X = np.array([[0.1, 0.2], [0.5, -0.3], [0.1, 0.2]])
    kern = SquaredExponential(2.0, 1.0, 1e-20)

    def latent_gram(n):
        return kern(X[:n])

    chol = GrowingCholesky(2.0, 1e-20)
    chol.factorize(latent_gram, 2, 0.0)
    chol.reserve(3)
    assert chol.jitter == 0.0
    assert chol.append(kern(X[:2], X[2:])[:, 0], latent_gram) is None  # refactorised
    assert chol.n == 3 and chol.jitter == pytest.approx(1e-12 * 2.0)
    np.testing.assert_allclose(chol.L @ chol.L.T, kern(X) + chol.jitter * np.eye(3), atol=1e-14)
    # With escalation forbidden, a failed append leaves the factor as it was.
    chol = GrowingCholesky(2.0, 1e-20)
    chol.factorize(latent_gram, 2, 0.0)
    chol.reserve(3)
    before = chol.L.copy()
    monkeypatch.setattr(gp_module.cholesky, "JITTER_MAX_REL", 1e-30)
    with pytest.raises(np.linalg.LinAlgError, match="jitter"):
        chol.append(kern(X[:2], X[2:])[:, 0], latent_gram)
    assert chol.n == 2
    np.testing.assert_array_equal(chol.L, before)


# --------------------------------------------------------- likelihood functions
def test_likelihood_functions_match_sklearn():
    X, Y, _ = make_data(50, 2, 3, seed=15, noise=0.1)
    theta = np.log([0.9, 0.5, 0.04])
    D = sq_dists(X, X)
    lml, grad = log_marginal_likelihood(theta, D, Y, JITTER, eval_gradient=True)
    ref = sk_white(*np.exp(theta), fixed=False).fit(X, Y)
    ref_lml, ref_grad = ref.log_marginal_likelihood(ref.kernel_.theta, eval_gradient=True)
    assert lml == pytest.approx(ref_lml, rel=1e-10)
    np.testing.assert_allclose(grad * np.array([1.0, 2.0, 1.0]), ref_grad, rtol=1e-7)
    lml0, grad0 = log_marginal_likelihood(theta, D, Y, JITTER)
    assert lml0 == lml and not grad0.any()
    K = SquaredExponential.from_theta(theta).covariance(X) + JITTER * np.eye(50)
    L = np.linalg.cholesky(K)
    assert log_marginal_likelihood_from_factor(L, Y, np.linalg.solve(K, Y)) == pytest.approx(
        ref_lml, rel=1e-10
    )
    # A covariance that is not numerically positive definite gives -inf, not an exception.
    Xd = np.vstack([X[:3], X[:3]])
    bad, g = log_marginal_likelihood(np.log([1.0, 1.0, 1e-300]), sq_dists(Xd, Xd), Y[:6], 0.0, True)
    assert bad == -np.inf and not g.any()


# ------------------------------------------------------------- (1, d) fast path
def test_row_query_takes_the_single_point_path(monkeypatch):
    X, Y, rng = make_data(40, 3, 2, seed=16)
    gp2 = GaussianProcess(1.1, 0.7, 0.02).fit(X, Y)
    gp1 = GaussianProcess(1.1, 0.7, 0.02).fit(X, Y[:, 0])
    Q = rng.uniform(-2, 2, (3, 3))
    batch2, var2 = gp2.predict(Q, return_var=True)
    batch1, var1 = gp1.predict(Q, return_var=True, include_noise=True)

    def no_batch(*args, **kwargs):
        raise AssertionError("a (1, d) query must not take the batch path")

    monkeypatch.setattr(SquaredExponential, "query_rows", no_batch)
    for i in range(3):
        m, v = gp2.predict(Q[i : i + 1], return_var=True)
        assert m.shape == (1, 2) and v.shape == (1,)  # shapes of a batch of one
        np.testing.assert_allclose(m[0], batch2[i], rtol=1e-12, atol=1e-14)
        assert v[0] == pytest.approx(var2[i], rel=1e-10, abs=1e-15)
        assert gp2.predict(Q[i : i + 1]).shape == (1, 2)
        m1, v1 = gp1.predict(Q[i : i + 1], return_var=True, include_noise=True)
        assert m1.shape == (1,) and v1.shape == (1,)
        assert m1[0] == pytest.approx(batch1[i], rel=1e-12, abs=1e-14)
        assert v1[0] == pytest.approx(var1[i], rel=1e-10)
    with pytest.raises(ValueError, match="fitted with d=3"):
        gp2.predict(np.zeros((1, 2)))
    with pytest.raises(ValueError, match="X contains NaN"):
        gp2.predict(np.array([[0.0, np.nan, 0.0]]))


# ------------------------------------------------------- coordinates too large
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")  # |q|^2 of a 1e160 query
def test_huge_coordinates_are_reported_as_too_large_not_as_duplicates():
    X, Y, _ = make_data(20, 2, 2, seed=17)
    huge = X * 1e160
    for call in (
        lambda: GaussianProcess().fit(huge, Y),
        lambda: GaussianProcess().optimize_hyperparameters(huge, Y, n_restarts=0),
    ):
        with pytest.raises(ValueError, match="X coordinates are too large") as info:
            call()
        assert "scale the data" in str(info.value) and "duplicate" not in str(info.value)
        assert f"reaches {np.abs(huge - huge.mean(axis=0)).max():.3g}" in str(info.value)
    # RDS-style bounds derived from the data overflow too; the cause named is still the data scale.
    with np.errstate(over="ignore"):
        extent = float(np.linalg.norm(np.ptp(X * 1e155, axis=0)))  # inf, as in RDS.fit
    derived = ((1e-4, 1e8), ((0.1 * extent) ** 2, (0.3 * extent) ** 2), (1e-6, 1e6))
    with pytest.raises(ValueError, match="coordinates are too large"):
        GaussianProcess().optimize_hyperparameters(X * 1e155, Y, n_restarts=0, bounds=derived)
    # Moderate coordinates that overflow only through a tiny l name the length scale.
    with pytest.raises(ValueError, match="squared_length_scale"):
        GaussianProcess(squared_length_scale=1e-300).fit(X * 1e5, Y)
    # Queries and added points far out in float range are refused the same way.
    gp = GaussianProcess().fit(X, Y)
    for q in (np.array([1e160, 0.0]), np.array([[1e160, 0.0]]), np.array([[1e160, 0.0], [0.0, 0.0]])):
        with pytest.raises(ValueError, match="too large"):
            gp.predict(q)
    with pytest.raises(ValueError, match="too large"):
        gp.add([0.0, 1e160], [0.0, 0.0])
    assert gp.n_train_ == 20


def test_large_but_representable_coordinates_are_scale_invariant():
    """The GP on s X with l s^2 is the GP on X: at s = 1e100 nothing overflows."""
    X, Y, rng = make_data(30, 2, 2, seed=18)
    Q = rng.uniform(-2, 2, (5, 2))
    s = 1e100
    ref = GaussianProcess(1.2, 0.5, 0.01).fit(X, Y)
    big = GaussianProcess(1.2, 0.5 * s**2, 0.01).fit(X * s, Y)
    mu, var = big.predict(Q * s, return_var=True)
    ref_mu, ref_var = ref.predict(Q, return_var=True)
    np.testing.assert_allclose(mu, ref_mu, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(var, ref_var, rtol=1e-6, atol=1e-9)


# ------------------------------------------------------------------ bounds
def test_default_bounds_are_valid_on_varied_data():
    rng = np.random.default_rng(19)
    cases = [
        (rng.uniform(-50, 50, (30, 2)), rng.normal(size=(30, 2)) * 20),  # mm and mm/s
        (rng.uniform(0, 1, (20, 1)), rng.normal(size=20)),  # 1-D targets
        (rng.uniform(0, 1, (20, 2)), np.zeros((20, 2))),  # constant targets
        (rng.uniform(0, 1e6, (20, 2)), rng.normal(size=(20, 2)) * 1e6),
        (np.zeros((1, 2)), np.ones((1, 2))),  # one point
        (np.arange(20).reshape(10, 2), np.arange(10)),  # integers
    ]
    lo, hi = np.array(DEFAULT_BOUNDS).T
    for X, Y in cases:
        for bounds in (None, DEFAULT_BOUNDS, [list(b) for b in DEFAULT_BOUNDS], np.array(DEFAULT_BOUNDS)):
            gp = GaussianProcess().optimize_hyperparameters(X, Y, n_restarts=1, bounds=bounds, random_state=0)
            p = np.array(
                [gp.get_params()[k] for k in ("signal_variance", "squared_length_scale", "noise_variance")]
            )
            assert np.all(p >= lo * (1 - 1e-12)) and np.all(p <= hi * (1 + 1e-12))
            assert gp.kernel_.bounds == DEFAULT_BOUNDS


@pytest.mark.parametrize(
    ("bounds", "error", "match"),
    [
        (((1, 2), (1, 2)), ValueError, "3 \\(low, high\\) pairs, one for each of signal_variance"),
        (
            ((1e-4, 1e8), (1e-4, math.inf), (1e-6, 1e6)),
            ValueError,
            r"bounds\[1\] \(for squared_length_scale\) must be finite.*scale the data",
        ),
        (((1e-4, 1e8), (0.0, 1.0), (1e-6, 1e6)), ValueError, r"bounds\[1\].*0 < low <= high.*underflows"),
        (
            ((1e-4, 1e8), (1e-4, 1e8), (2.0, 1.0)),
            ValueError,
            r"bounds\[2\] \(for noise_variance\).*0 < low <= high",
        ),
        (((1e-4, 1e8), None, (1e-6, 1e6)), ValueError, r"bounds\[1\].*must be a \(low, high\) pair"),
        (((1e-4, 1e8), ("a", 1.0), (1e-6, 1e6)), TypeError, r"bounds\[1\] \(for squared_length_scale\) low"),
        ("wide", TypeError, "bounds must be None or 3"),
    ],
)
def test_bounds_errors_name_the_pair(bounds, error, match):
    X, Y, _ = make_data(10, 2, 1)
    with pytest.raises(error, match=match):
        GaussianProcess().optimize_hyperparameters(X, Y, n_restarts=0, bounds=bounds)


def test_optimized_kernel_records_its_bounds():
    X, Y, _ = make_data(30, 2, 1, seed=20)
    b = ((0.1, 10.0), (0.05, 5.0), (1e-4, 1.0))
    gp = GaussianProcess().optimize_hyperparameters(X, Y, n_restarts=1, bounds=b, random_state=1)
    assert gp.kernel_.bounds == b
    assert gp.kernel_.hyperparameters() == {
        k: gp.get_params()[k] for k in ("signal_variance", "squared_length_scale", "noise_variance")
    }


# ----------------------------------------------------- optimisation size limit
def test_optimisation_refuses_more_points_than_the_limit():
    X, Y, _ = make_data(2001, 2, 2, seed=21)  # default limit 2000: refused before any O(n^3) work
    with pytest.raises(ValueError, match="exceeds max_optimize_points=2000") as info:
        GaussianProcess().optimize_hyperparameters(X, Y)
    msg = str(info.value)
    assert "sub-sample" in msg and "X[::2]" in msg and "max_optimize_points=2001" in msg
    X, Y, _ = make_data(60, 2, 2, seed=21)
    with pytest.raises(ValueError, match="exceeds max_optimize_points=50"):
        GaussianProcess().optimize_hyperparameters(X, Y, max_optimize_points=50)
    GaussianProcess().optimize_hyperparameters(X, Y, n_restarts=0, max_optimize_points=60)
    with pytest.raises(ValueError, match="max_optimize_points"):
        GaussianProcess().optimize_hyperparameters(X, Y, max_optimize_points=0)
    with pytest.raises(TypeError, match="warn_optimize_points"):
        GaussianProcess().optimize_hyperparameters(X, Y, warn_optimize_points="many")


def test_optimisation_warns_logs_and_reports_progress_without_changing_the_result(caplog):
    X, Y, _ = make_data(40, 2, 2, seed=22, noise=0.1)
    bounds = ((1e-3, 1e3), (1e-3, 1e3), (1e-5, 1e1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # below the threshold: silent
        quiet = GaussianProcess().optimize_hyperparameters(X, Y, 2, bounds, random_state=3)
    seen: list[OptimizationProgress] = []
    with (
        pytest.warns(SlowOptimizationWarning, match="one likelihood evaluation took .* s") as record,
        caplog.at_level(logging.INFO, logger="rds_gym.gp"),
    ):
        loud = GaussianProcess().optimize_hyperparameters(
            X, Y, 2, bounds, random_state=3, warn_optimize_points=40, callback=seen.append
        )
    assert record[0].filename == __file__  # points at the caller
    assert loud.get_params() == quiet.get_params()  # the timed first evaluation is reused, not redone
    assert [r.getMessage().split(":")[0] for r in caplog.records] == [f"ML-II start {i}/3" for i in (1, 2, 3)]
    assert seen and {p.start for p in seen} == {0, 1, 2} and all(p.n_starts == 3 for p in seen)
    evals = [p.n_evaluations for p in seen]
    assert evals == sorted(evals) and all(p.elapsed >= 0 for p in seen)
    for p in seen:
        assert p.best_log_marginal_likelihood >= p.log_marginal_likelihood
    assert max(p.best_log_marginal_likelihood for p in seen) == pytest.approx(
        loud.log_marginal_likelihood(), rel=1e-9
    )
    # Iterations restart from 1 at each start.
    assert [p.iteration for p in seen if p.start == 1][0] == 1


def test_optimisation_refuses_targets_whose_likelihood_overflows():
    X, Y, _ = make_data(10, 2, 1)
    with pytest.raises(ValueError, match="Y values are too large"):
        GaussianProcess().optimize_hyperparameters(X, Y * 1e160, n_restarts=0)


# -- hyper-parameters at their bounds -------------------------------------------------------------
def _lasa_reshaping_data(factor: float):
    """RDS's training pairs ``x -> xdot - f(x)``, ``f = -3 x``, of two LASA demonstrations, in mm times
    ``factor``."""
    from rds_gym.data import lasa

    demos = [d.subsample(40).scaled(factor) for d in lasa.load("GShape").demos[:3]]
    X = np.vstack([d.pos for d in demos])
    return X, np.vstack([d.vel for d in demos]) + 3.0 * X


@pytest.mark.parametrize(
    "factor, side",
    [(1e-8, "lower"), (1e3, "upper")],  # data in 1e-8 mm (the variances' lower bound) or in um
)
def test_a_hyperparameter_pinned_at_a_default_bound_is_named(factor, side):
    X, Y = _lasa_reshaping_data(factor)
    with pytest.warns(gp_module.HyperparameterBoundWarning) as record:
        model = GaussianProcess().optimize_hyperparameters(X, Y, n_restarts=1, random_state=0)
    said = set()
    for w in record:
        if issubclass(w.category, gp_module.HyperparameterBoundWarning):
            text = str(w.message)
            name, side = text.split(": ")[1].split(" = ")[0], text.split(" is at its ")[1].split()[0]
            said.add((name, side))
            assert "Rescale the data" in text and "bounds (" in text
            assert w.filename == __file__  # points at the caller
    # The signal variance must be named; the noise may be too (its upper bound at 1e3, depending on
    # where L-BFGS-B stops: it does on Haswell kernels, not on Sandybridge); the length never is.
    assert ("signal_variance", side) in said
    assert said <= {("signal_variance", side), ("noise_variance", "upper")}
    params = model.get_params()
    for name, side in said:  # each named bound is where the value really is
        low, high = gp_module.DEFAULT_BOUNDS[gp_module.HYPERPARAMETER_NAMES.index(name)]
        assert params[name] == pytest.approx(low if side == "lower" else high, rel=1e-3)


def test_no_bound_warning_in_the_datas_own_units_or_at_chosen_bounds():
    X, Y = _lasa_reshaping_data(1.0)
    extent = float(np.ptp(X, axis=0).max())
    # RDS's bounds: the defaults for the variances, the length between 0.1 and 0.3 of the extent.
    rds_bounds = ((1e-4, 1e8), ((0.1 * extent) ** 2, (0.3 * extent) ** 2), (1e-6, 1e6))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        GaussianProcess().optimize_hyperparameters(X, Y, n_restarts=1, bounds=rds_bounds, random_state=0)
        # Bounds the caller chose are intent, not an assumption about units: no warning there.
        tight = ((1e-4, 1e8), (1.0, 2.0), (1e-6, 1e6))
        model = GaussianProcess().optimize_hyperparameters(X, Y, n_restarts=0, bounds=tight)
    assert model.get_params()["squared_length_scale"] == pytest.approx(2.0, rel=1e-3)
