import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from rds_gym.data import Demonstration, synthetic
from rds_gym.ds import LinearDS
from rds_gym.generators.clock import Clock
from rds_gym.generators.rds import RDS

GP = {"signal_variance": 1.0, "squared_length_scale": 0.05, "noise_variance": 1e-3}


def arc_demo(n=60):
    t = np.linspace(0, 1.5, n)
    pos = np.c_[np.cos(2 * t) - 1.2, np.sin(2 * t)]
    return Demonstration(pos=pos, vel=np.gradient(pos, t, axis=0), t=t)


def sk_oracle(X, Y, sk2, ell, sn2):
    kernel = ConstantKernel(sk2, "fixed") * RBF(np.sqrt(ell), "fixed") + WhiteKernel(sn2, "fixed")
    return GaussianProcessRegressor(kernel, optimizer=None).fit(X, Y)


def test_linear_ds():
    f = LinearDS(3.0, goal=np.array([1.0, -1.0]))
    np.testing.assert_allclose(f(np.array([[2.0, 0.0]])), [[-3.0, -3.0]])
    assert f(np.array([1.0, -1.0])).shape == (2,)
    with pytest.raises(ValueError, match="not stable"):
        LinearDS(np.array([[1.0, 0.0], [0.0, -0.5]]))
    with pytest.raises(ValueError, match="positive"):
        LinearDS(0.0)
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        f(np.zeros((4, 3)))
    with pytest.raises(ValueError, match="NaN"):
        f(np.array([np.nan, 0.0]))


def test_clock_closed_form_matches_numerical_integration():
    clk = Clock(alpha=10.0, t_f=1.0, s0=0.3)
    sol = solve_ivp(lambda t, s: clk.rate(s, t), (0, 2.0), [0.3], max_step=1e-3, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(clk.value(sol.t), sol.y[0], atol=1e-6)
    assert clk.value(0.0) == pytest.approx(0.3)
    assert 0.999 * 1e-6 <= clk.value(clk.decayed_by(1e-6)) <= 1e-6
    for bad in ({"alpha": 0}, {"t_f": -1}, {"s0": 1.5}, {"alpha": np.nan}):
        with pytest.raises(ValueError):
            Clock(**{"alpha": 10.0, "t_f": 1.0, **bad})


def test_training_data_is_eq_train_ds():
    f = LinearDS(3.0, dim=2)
    demo = arc_demo()
    X, Y = RDS(f).training_data(demo)
    np.testing.assert_array_equal(X, demo.pos)
    np.testing.assert_allclose(Y, demo.vel - f(demo.pos))


def test_unfitted_rds_is_the_original_ds():
    f = LinearDS(3.0, dim=2)
    model = RDS(f)
    x = np.array([[1.0, 2.0], [-3.0, 0.5]])
    np.testing.assert_array_equal(model.reshaping_input(x), 0.0)
    np.testing.assert_allclose(model.reshaped_velocity(x), f(x))
    roll = model.rollout(x, dt=0.01, duration=2.0)
    # RK4 against the analytic solution goal + (x0 - goal) exp(-3 t)
    exact = x[:, None, :] * np.exp(-3 * roll.t)[None, :, None]
    np.testing.assert_allclose(roll.x, exact, atol=1e-8)


def test_fit_matches_sklearn_and_reproduces_demo_velocities():
    f = LinearDS(3.0, dim=2)
    demo = arc_demo()
    model = RDS(f, **GP).fit(demo)
    X, Y = model.training_data(demo)
    oracle = sk_oracle(X, Y, 1.0, 0.05, 1e-3)
    q = np.random.default_rng(0).normal(size=(25, 2))
    np.testing.assert_allclose(model.reshaping_input(q), oracle.predict(q), rtol=1e-7, atol=1e-9)
    v = model.reshaped_velocity(demo.pos, 1.0)
    assert np.sqrt(np.mean(np.sum((v - demo.vel) ** 2, 1))) < 0.05 * np.abs(demo.vel).max()
    assert model.n_kept_ == model.n_offered_ == 60


def test_partial_fit_sparsity_rule_against_oracle():
    f = LinearDS(3.0, dim=2)
    demo = arc_demo(120)
    model = RDS(f, c_bar=0.05, **GP).partial_fit(demo)
    assert 0 < model.n_kept_ < model.n_offered_ == 120
    X, Y = model.training_data(demo)
    # replay the rule with scikit-learn as the GP: same points must be kept
    kept = [0]
    for i in range(1, len(X)):
        pred = sk_oracle(X[kept], Y[kept], 1.0, 0.05, 1e-3).predict(X[i : i + 1])[0]
        if np.linalg.norm(Y[i] - pred) > 0.05:
            kept.append(i)
    np.testing.assert_array_equal(model.gp_.X_train_, X[kept])
    # a second demonstration adds to the first; c_bar = 0 keeps all its points
    model.c_bar = 0.0
    model.partial_fit(demo.subsample(10))
    assert model.n_kept_ == 10 and model.n_train == len(kept) + 10
    # an infinite threshold keeps nothing and leaves u unchanged
    m2 = RDS(f, c_bar=1e9, **GP).partial_fit(demo)
    assert m2.n_kept_ == 0 and m2.gp_ is None


def test_rollout_shapes_and_clock():
    model = RDS(LinearDS(3.0, dim=2), t_f=1.0, **GP).fit(arc_demo())
    roll = model.rollout(np.array([[-0.2, 0.0], [1.0, 1.0], [0.5, -0.3]]), dt=0.01, duration=5.0)
    T = len(roll.t)
    assert roll.x.shape == (3, T, 2) and roll.xdot.shape == (3, T, 2) and roll.s.shape == (T,)
    assert roll.converged.all()
    np.testing.assert_allclose(roll.s, model.clock.value(roll.t))
    np.testing.assert_allclose(roll.xdot[:, 5], model.reshaped_velocity(roll.x[:, 5], roll.s[5]))
    single = model.rollout(np.array([-0.2, 0.0]), dt=0.01, duration=5.0)
    assert single.x.shape[0] == 1


def test_rollout_follows_demonstration():
    demo = arc_demo(80)
    model = RDS(LinearDS(3.0, dim=2), t_f=5.0, **GP).fit(demo)
    roll = model.rollout(demo.pos[0], dt=0.005)
    path = roll.x[0]
    # every demonstrated point lies close to the reproduced path
    dist = np.min(np.linalg.norm(demo.pos[:, None] - path[None], axis=2), axis=1)
    assert dist.max() < 0.05


def test_highdim_paper_setting_keeps_a_fraction():
    demo = synthetic.highdim_demonstration()
    goal = np.deg2rad(synthetic.HIGHDIM_GOAL_DEG)
    model = RDS(
        LinearDS(3.0, goal=goal),
        signal_variance=0.1,
        squared_length_scale=0.01,
        noise_variance=0.04,
        c_bar=1.0,
    )
    model.partial_fit(demo)
    assert 10 <= model.n_kept_ <= 50  # paper: 26 of 100


def test_spurious_attractor_then_convergence():
    demo = synthetic.spurious_demonstration()
    model = RDS(
        LinearDS(3.0, dim=2), t_f=2.0, signal_variance=1.0, squared_length_scale=0.01, noise_variance=0.01
    )
    model.fit(demo)
    roll = model.rollout(np.array([2.0, 2.0]), dt=0.005, duration=5.0)
    x, t = roll.x[0], roll.t
    at_tf = x[np.searchsorted(t, 1.9)]
    assert np.linalg.norm(at_tf - [0.6, 0.6]) < 0.1  # stalled near the end of the demonstration
    assert np.linalg.norm(x[-1]) < 1e-3  # and converged once the clock switched u off


@st.composite
def stable_systems(draw):
    d = draw(st.integers(1, 4))
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    lam = rng.uniform(0.5, 4.0, d)
    skew = rng.normal(size=(d, d))
    A = np.diag(lam) + 0.5 * (skew - skew.T)  # symmetric part positive definite: no transient growth
    goal = rng.normal(size=d)
    n = int(rng.integers(1, 40))
    X = goal + rng.normal(scale=2.0, size=(n, d))
    # targets that push away from the goal, the worst case for stability
    V = (X - goal) * rng.uniform(0.5, 5.0, size=(n, 1)) + rng.normal(size=(n, d))
    return A, goal, X, V, rng.uniform(0.2, 2.0), rng.normal(scale=3.0, size=(3, d)) + goal


@settings(max_examples=25, deadline=None)
@given(stable_systems())
def test_theorem_1_every_rollout_reaches_the_goal(case):
    A, goal, X, V, t_f, x0 = case
    demo = Demonstration(pos=X, vel=V, t=np.arange(len(X), dtype=float))
    model = RDS(
        LinearDS(A, goal=goal), signal_variance=4.0, squared_length_scale=0.5, noise_variance=0.01, t_f=t_f
    )
    model.fit(demo)
    lam_min = np.linalg.eigvalsh(0.5 * (A + A.T)).min()
    roll = model.rollout(x0, dt=0.01, duration=model.clock.decayed_by() + 25.0 / lam_min, tol=1e-3)
    assert roll.converged.all()
    assert roll.t[-1] > t_f


def test_save_load_roundtrip(tmp_path):
    model = RDS(
        LinearDS(np.array([[3.0, 0.5], [-0.5, 2.0]]), goal=np.array([0.1, 0.2])), c_bar=0.01, t_f=4.0, **GP
    )
    model.partial_fit(arc_demo())
    path = model.save(tmp_path / "model.npz")
    back = RDS.load(path)
    q = np.random.default_rng(1).normal(size=(30, 2))
    v = model.reshaped_velocity(q, 0.7)  # grown point by point; the loaded GP is fitted in one batch
    np.testing.assert_allclose(back.reshaped_velocity(q, 0.7), v, rtol=1e-9, atol=1e-9 * np.abs(v).max())
    assert back.t_f == 4.0 and back.c_bar == 0.01 and back.n_train == model.n_train
    # an unfitted model round-trips too
    RDS.load(RDS(LinearDS(2.0, dim=3)).save(tmp_path / "empty.npz")).reshaping_input(np.zeros(3))


def test_tampered_and_corrupted_files(tmp_path):
    model = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo())
    path = model.save(tmp_path / "m.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["X"] = arrays["X"] + 1e-3
    np.savez(tmp_path / "tampered.npz", **arrays)
    with pytest.raises(ValueError, match="checksum"):
        RDS.load(tmp_path / "tampered.npz")
    import json

    header = json.loads(bytes(arrays["__header__"]).decode())
    header["model"]["config"]["params"]["t_f"] = 99.0
    arrays["X"] = arrays["X"] - 1e-3
    arrays["__header__"] = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez(tmp_path / "tampered_header.npz", **arrays)
    with pytest.raises(ValueError, match="checksum"):
        RDS.load(tmp_path / "tampered_header.npz")
    (tmp_path / "garbage.npz").write_bytes(b"\x00garbage")
    with pytest.raises(ValueError, match="not a valid rds-gym model"):
        RDS.load(tmp_path / "garbage.npz")
    raw = path.read_bytes()
    (tmp_path / "truncated.npz").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(ValueError, match="not a valid"):
        RDS.load(tmp_path / "truncated.npz")
    np.savez(tmp_path / "other.npz", X=np.zeros(3))
    with pytest.raises(ValueError, match="not a valid"):
        RDS.load(tmp_path / "other.npz")


def test_failed_save_keeps_existing_file(tmp_path):
    path = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo()).save(tmp_path / "m.npz")
    before = path.read_bytes()

    class NoConfig:
        goal = np.zeros(2)
        dim = 2

        def __call__(self, x):
            return -x

    with pytest.raises(TypeError, match="registered"):
        RDS(NoConfig()).save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]


def test_validation_messages():
    f = LinearDS(3.0, dim=2)
    with pytest.raises(ValueError, match="c_bar"):
        RDS(f, c_bar=-1)
    with pytest.raises(ValueError, match="alpha"):
        RDS(f, alpha=0)
    with pytest.raises(ValueError, match="t_f"):
        RDS(f, t_f=-2)
    with pytest.raises(ValueError, match="noise_variance"):
        RDS(f, noise_variance=0.0)
    with pytest.raises(ValueError, match="squared_length_scale"):
        RDS(f, squared_length_scale=-1.0)
    with pytest.raises(TypeError, match="renamed"):
        RDS(f, length_scale=1.0)
    with pytest.raises(TypeError, match="pos"):
        RDS(f).fit([object()])
    with pytest.raises(ValueError, match="no demonstrations"):
        RDS(f).fit([])
    bad = Demonstration(np.zeros((5, 3)), np.zeros((5, 3)), np.arange(5.0))
    with pytest.raises(ValueError, match=r"\(N, 2\)"):
        RDS(f).fit(bad)
    with pytest.raises(ValueError, match="dt"):
        RDS(f).rollout(np.zeros(2), dt=0.0)
    with pytest.raises(ValueError, match="x0"):
        RDS(f).rollout(np.array([np.inf, 0.0]))
