"""Tests of rds_gym.gp against scikit-learn's GaussianProcessRegressor as an oracle."""

from __future__ import annotations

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
from rds_gym.gp import GaussianProcess, NotFittedError, squared_exponential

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
    K = squared_exponential(X, X, gp.signal_variance, gp.length_scale)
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
    with pytest.raises(ValueError, match="length_scale"):
        squared_exponential(np.zeros((2, 2)), np.zeros((2, 2)), 1.0, -1.0)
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
    monkeypatch.setattr(gp_module, "_BLOCK_ENTRIES", 1)  # forces blocks of _MIN_BLOCK_ROWS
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
    monkeypatch.setattr(gp_module, "_JITTER_MAX_REL", 1e-30)  # forbid any escalation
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
    theta = np.log([ours.signal_variance, ours.length_scale, ours.noise_variance])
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


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"signal_variance": 0.0}, "signal_variance"),
        ({"signal_variance": -1.0}, "signal_variance"),
        ({"length_scale": float("nan")}, "length_scale"),
        ({"length_scale": 0.0}, "length_scale"),
        ({"noise_variance": float("inf")}, "noise_variance"),
        ({"noise_variance": -1e-3}, "noise_variance"),
        ({"jitter": -1e-12}, "jitter"),
        ({"jitter": "a lot"}, "jitter"),
    ],
)
def test_invalid_hyperparameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        GaussianProcess(**kwargs)
    with pytest.raises(ValueError, match=name):
        GaussianProcess().set_params(**kwargs)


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
        "length_scale": 3.0,
        "noise_variance": 0.5,
        "jitter": 0.0,
    }
    assert repr(gp) == (
        "GaussianProcess(signal_variance=2.0, length_scale=3.0, noise_variance=0.5, jitter=0.0)"
    )
    X, Y, _ = make_data(8, 2, 1)
    gp.fit(X, Y)
    with pytest.raises(ValueError):
        gp.L_[0, 0] = 1.0  # read-only view into the live factor
    # Parameters changed after fit only take effect at the next fit.
    before = gp.predict(X)
    gp.set_params(length_scale=10.0)
    np.testing.assert_array_equal(gp.predict(X), before)
    with pytest.raises(ValueError, match="invalid parameter"):
        gp.set_params(alpha=1.0)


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
