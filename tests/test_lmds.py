import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from rds_gym import checks, metrics, persistence
from rds_gym.catalogue import get_method
from rds_gym.data import Demonstration, lasa
from rds_gym.ds import LinearDS
from rds_gym.generators.integrate import rollout
from rds_gym.generators.lmds import LMDS
from rds_gym.generators.rds import RDS
from rds_gym.generators.rotations import rotate, rotation_matrices, rotation_targets

FIXED = {"signal_variance": 1.0, "squared_length_scale": 0.05, "noise_variance": 1e-4}


def modulated_spiral(A: np.ndarray, x0: np.ndarray, t_end: float = 1.2, n: int = 80) -> Demonstration:
    """Exact solution of xdot = A x: a demonstration whose velocity is a constant matrix times x."""
    t = np.linspace(0.0, t_end, n)
    pos = np.stack([expm(A * tk) @ x0 for tk in t])
    return Demonstration(pos=pos, vel=pos @ A.T, t=t)


def rot2(phi: float) -> np.ndarray:
    return np.array([[np.cos(phi), -np.sin(phi)], [np.sin(phi), np.cos(phi)]])


def sk_oracle(X, Y, hp):
    kernel = (
        ConstantKernel(hp["signal_variance"], "fixed") * RBF(np.sqrt(hp["squared_length_scale"]), "fixed")
    ) + WhiteKernel(hp["noise_variance"], "fixed")
    return GaussianProcessRegressor(kernel, optimizer=None).fit(X, Y)


def lasa_protocol(shape: str = "Angle") -> tuple[list[Demonstration], list[Demonstration]]:
    refs = [d.subsample(100) for d in lasa.load(shape).demos[:3]]
    return refs, [d.drop_last(10) for d in refs]


# -- the rotation parametrisation -------------------------------------------------------------------
def test_rotation_targets_2d_recover_the_angle_and_rotate_applies_it():
    rng = np.random.default_rng(0)
    f = rng.normal(size=(50, 2))
    phi = rng.uniform(-np.pi + 1e-6, np.pi, size=50)
    v = np.einsum("nij,nj->ni", np.stack([rot2(p) for p in phi]), f) * rng.uniform(0.1, 3, size=(50, 1))
    np.testing.assert_allclose(rotation_targets(f, v)[:, 0], phi, atol=1e-12)
    np.testing.assert_allclose(
        rotate(phi[:, None], f),
        v / np.linalg.norm(v, axis=1, keepdims=True) * np.linalg.norm(f, axis=1, keepdims=True),
        atol=1e-12,
    )
    np.testing.assert_allclose(rotation_matrices(phi[:, None], 2)[3], rot2(phi[3]), atol=1e-15)


def test_rotation_3d_matches_scipy_and_targets_align_directions():
    rng = np.random.default_rng(1)
    r = rng.normal(size=(40, 3)) * rng.uniform(0, 3, size=(40, 1))
    r[0] = 0.0
    r[1] = [1e-9, 0.0, 0.0]
    v = rng.normal(size=(40, 3))
    np.testing.assert_allclose(rotate(r, v), Rotation.from_rotvec(r).apply(v), atol=1e-12)
    np.testing.assert_allclose(rotation_matrices(r, 3), Rotation.from_rotvec(r).as_matrix(), atol=1e-12)
    f = rng.normal(size=(40, 3))
    target = rotation_targets(f, v)
    assert np.all(np.linalg.norm(target, axis=1) <= np.pi + 1e-12)
    unit = lambda a: a / np.linalg.norm(a, axis=1, keepdims=True)  # noqa: E731
    np.testing.assert_allclose(unit(rotate(target, f)), unit(v), atol=1e-10)
    # rotation axis perpendicular to both; antiparallel and parallel vectors
    np.testing.assert_allclose(np.einsum("ij,ij->i", target, f), 0.0, atol=1e-10)
    anti = rotation_targets(np.array([[1.0, 2.0, 0.5]]), np.array([[-2.0, -4.0, -1.0]]))
    assert np.linalg.norm(anti) == pytest.approx(np.pi)
    np.testing.assert_allclose(rotate(anti, np.array([[1.0, 2.0, 0.5]])), [[-1.0, -2.0, -0.5]], atol=1e-12)
    np.testing.assert_allclose(rotation_targets(np.ones((1, 3)), 2 * np.ones((1, 3))), 0.0)


# -- analytic cases ---------------------------------------------------------------------------------
def test_constant_rotation_and_scaling_is_recovered_at_the_data_and_vanishes_far_away():
    phi, c = 0.6, 1.5
    f = LinearDS(1.0, dim=2)
    A = -c * rot2(phi)  # xdot = c R(phi) f(x)
    demo = modulated_spiral(A, np.array([2.0, 1.0]), t_end=1.0)
    model = LMDS(f, optimize_hyperparameters=False, **{**FIXED, "squared_length_scale": 0.2}).fit(demo)
    X = demo.pos[5:-5]  # the GP mean is exact in the interior, less so at the data's ends
    np.testing.assert_allclose(model.rotation(X)[:, 0], phi, atol=2e-3)
    np.testing.assert_allclose(model.speed_scaling(X), c, rtol=2e-3)
    np.testing.assert_allclose(model.modulation(X[3]), c * rot2(phi), atol=5e-3)
    np.testing.assert_allclose(model.modulated_velocity(X), demo.vel[5:-5], rtol=5e-3, atol=5e-3)
    far = np.array([[40.0, -30.0], [-25.0, 60.0]])
    np.testing.assert_allclose(model.modulation(far), np.broadcast_to(np.eye(2), (2, 2, 2)), atol=1e-12)
    np.testing.assert_allclose(model.modulated_velocity(far), f(far), atol=1e-10)


def test_3d_axis_angle_case():
    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    r0, c = 0.8 * axis, 0.7
    R0 = Rotation.from_rotvec(r0).as_matrix()
    f = LinearDS(2.0, dim=3)
    hp = {**FIXED, "squared_length_scale": 0.1}
    # motion in the plane perpendicular to the axis: the minimal rotation from f to xdot is R0 itself
    x0 = np.cross(axis, [1.0, 0.0, 0.0])
    demo = modulated_spiral(-2.0 * c * R0, 2.0 * x0 / np.linalg.norm(x0), t_end=1.0)
    model = LMDS(f, optimize_hyperparameters=False, **hp).fit(demo)
    X = demo.pos[5:-5]
    np.testing.assert_allclose(model.rotation(X), np.broadcast_to(r0, X.shape), atol=3e-3)
    np.testing.assert_allclose(model.modulation(X[10]), c * R0, atol=5e-3)
    np.testing.assert_allclose(model.modulated_velocity(X), demo.vel[5:-5], rtol=1e-2, atol=1e-2)
    assert model.rotation(X).shape == (X.shape[0], 3)
    np.testing.assert_allclose(model.modulation(np.full(3, 50.0)), np.eye(3), atol=1e-12)
    # out of that plane LMDS learns the minimal rotation (axis f x xdot), which still gives xdot
    demo = modulated_spiral(-2.0 * c * R0, np.array([1.0, -0.5, 0.8]), t_end=1.0)
    model = LMDS(f, optimize_hyperparameters=False, **hp).fit(demo)
    X = demo.pos[5:-5]
    np.testing.assert_allclose(np.einsum("ij,ij->i", model.rotation(X), f(X)), 0.0, atol=2e-2)
    np.testing.assert_allclose(model.modulated_velocity(X), demo.vel[5:-5], rtol=1e-2, atol=1e-2)


def test_angles_are_unwrapped_along_a_demonstration():
    # Required rotation sweeps through +-pi: f = -x, xdot turning from 150 deg to 210 deg off f.
    f = LinearDS(1.0, dim=2)
    n = 40
    t = np.linspace(0, 1, n)
    pos = np.c_[np.linspace(3.0, 2.0, n), np.linspace(1.0, 2.0, n)]
    phis = np.linspace(np.radians(150), np.radians(210), n)
    vel = np.stack([rot2(p) @ (-x) for p, x in zip(phis, pos, strict=True)])
    model = LMDS(f, optimize_hyperparameters=False, **{**FIXED, "squared_length_scale": 0.1})
    _, R, _ = model.training_data(Demonstration(pos, vel, t))
    np.testing.assert_allclose(R[:, 0], phis, atol=1e-10)  # median 180 deg lies on the [-pi, pi] branch
    # a second demonstration of the same motion lands on the same branch
    _, R2, _ = model.training_data([Demonstration(pos, vel, t), Demonstration(pos + 0.01, vel, t)])
    np.testing.assert_allclose(R2[n:, 0], R[:, 0], atol=0.02)
    model.fit(Demonstration(pos, vel, t))
    np.testing.assert_allclose(model.modulated_velocity(pos[3:-3]), vel[3:-3], rtol=2e-2, atol=2e-2)


# -- the GPs against scikit-learn -------------------------------------------------------------------
def test_gps_match_sklearn_on_fixed_hyperparameters():
    _, demos = lasa_protocol("GShape")
    hp = {"signal_variance": 2.0, "squared_length_scale": 60.0, "noise_variance": 0.05}
    f = LinearDS(3.0, dim=2)
    model = LMDS(f, optimize_hyperparameters=False, **hp).fit(demos)
    X, R, S = model.training_data(demos)
    assert X.shape == (270, 2) and R.shape == (270, 1) and S.shape == (270,)
    # targets: angle from f to xdot (mod 2 pi) and the clipped log speed ratio
    pos = np.concatenate([d.pos for d in demos])
    vel = np.concatenate([d.vel for d in demos])
    F = f(pos)
    ang = np.arctan2(F[:, 0] * vel[:, 1] - F[:, 1] * vel[:, 0], np.sum(F * vel, axis=1))
    np.testing.assert_allclose(np.angle(np.exp(1j * (R[:, 0] - ang))), 0.0, atol=1e-10)
    ratio = np.linalg.norm(vel, axis=1) / np.linalg.norm(F, axis=1)
    np.testing.assert_allclose(S, np.log(np.clip(ratio, 0.01, 100.0)), atol=1e-12)
    Q = np.random.default_rng(2).uniform(X.min(0) - 10, X.max(0) + 10, size=(30, 2))
    np.testing.assert_allclose(model.rotation(Q)[:, 0], sk_oracle(X, R[:, 0], hp).predict(Q), atol=1e-8)
    np.testing.assert_allclose(np.log(model.speed_scaling(Q)), sk_oracle(X, S, hp).predict(Q), atol=1e-8)


def test_optimised_hyperparameters_respect_the_bounds():
    _, demos = lasa_protocol("CShape")
    model = LMDS(LinearDS(3.0, dim=2)).fit(demos)
    X, _, _ = model.training_data(demos)
    extent = np.linalg.norm(np.ptp(X, axis=0))
    for gp, sv_max in ((model.rotation_gp_, np.pi**2), (model.speed_gp_, np.log(100.0) ** 2)):
        p = gp.get_params()
        assert (0.1 * extent) ** 2 * 0.999 <= p["squared_length_scale"] <= (0.3 * extent) ** 2 * 1.001
        assert p["signal_variance"] <= sv_max * 1.001
    # bounded prior: the rotation stays within a few radians everywhere around the data
    grid = np.stack(np.meshgrid(np.linspace(-60, 20, 41), np.linspace(-20, 60, 41)), -1).reshape(-1, 2)
    assert np.abs(model.rotation(grid)).max() < 8.0


# -- guards ----------------------------------------------------------------------------------------
def test_points_where_f_vanishes_are_skipped_and_zero_speed_is_clipped():
    f = LinearDS(1.0, dim=2)
    pos = np.array([[2.0, 0.0], [1.5, 0.2], [1.0, 0.1], [0.0, 0.0]])
    vel = np.array([[0.0, 0.0], [-1.0, 0.0], [-1.0, -0.1], [0.0, 0.0]])
    demo = Demonstration(pos, vel, np.arange(4.0))
    model = LMDS(f, optimize_hyperparameters=False, speed_ratio_bounds=(0.05, 20.0)).fit(demo)
    assert (model.n_kept_, model.n_skipped_, model.n_offered_) == (3, 1, 4)
    X, R, S = model.training_data(demo)
    np.testing.assert_array_equal(X, pos[:3])
    assert S[0] == pytest.approx(np.log(0.05))  # |xdot| = 0: the ratio's lower bound
    assert np.all(model.speed_scaling(np.random.default_rng(0).normal(size=(20, 2)) * 3) > 0)
    with pytest.raises(ValueError, match="no usable training point"):
        LMDS(f).fit(Demonstration(np.zeros((3, 2)), np.ones((3, 2)), np.arange(3.0)))


def test_failed_fit_leaves_the_model_unchanged():
    f = LinearDS(1.0, dim=2)
    demo = modulated_spiral(-1.2 * rot2(0.3), np.array([2.0, 1.0]))
    model = LMDS(f, optimize_hyperparameters=False, **FIXED).fit(demo)
    before = model.modulated_velocity(demo.pos)
    with pytest.raises(ValueError):
        model.fit(Demonstration(np.zeros((3, 2)), np.ones((3, 2)), np.arange(3.0)))
    np.testing.assert_array_equal(model.modulated_velocity(demo.pos), before)


# -- incremental learning ---------------------------------------------------------------------------
def test_partial_fit_sparsity_rule():
    f = LinearDS(1.0, dim=2)
    demo = modulated_spiral(-1.5 * rot2(0.6), np.array([2.0, 1.0]))
    full = LMDS(f, optimize_hyperparameters=False, **FIXED).fit(demo)
    inc = LMDS(f, optimize_hyperparameters=False, **FIXED).partial_fit(demo)  # c_bar = 0: every point
    assert inc.n_kept_ == inc.n_offered_ == demo.n_samples
    Q = demo.pos + 0.05
    np.testing.assert_allclose(inc.modulated_velocity(Q), full.modulated_velocity(Q), atol=1e-8)
    sparse = LMDS(f, optimize_hyperparameters=False, c_bar=0.05, **FIXED).partial_fit(demo)
    assert 1 <= sparse.n_kept_ < demo.n_samples // 2
    err = np.linalg.norm(sparse.modulated_velocity(demo.pos) - demo.vel, axis=1)
    assert np.median(err) < 0.05
    sparse.partial_fit(demo)  # the same demonstration again: (almost) nothing new to keep
    assert sparse.n_kept_ <= 2 and sparse.n_offered_ == demo.n_samples


def test_partial_fit_is_atomic():
    f = LinearDS(1.0, dim=2)
    demo = modulated_spiral(-1.5 * rot2(0.6), np.array([2.0, 1.0]))
    model = LMDS(f, optimize_hyperparameters=False, **FIXED).partial_fit(demo)
    n = model.n_train

    class Boom(Exception):
        pass

    calls = {"n": 0}
    add = model.speed_gp_.add

    def failing_add(x, y):
        calls["n"] += 1
        if calls["n"] == 5:
            raise Boom
        return add(x, y)

    model.speed_gp_.add = failing_add
    with pytest.raises(Boom):
        model.partial_fit(Demonstration(demo.pos + 0.3, demo.vel, demo.t))
    assert model.rotation_gp_.n_train_ == model.speed_gp_.n_train_ == n


# -- the motion-generator protocol and conformance --------------------------------------------------
def test_generator_base_state_passes_through():
    demo = modulated_spiral(-1.5 * rot2(0.6), np.array([2.0, 1.0]))
    rds = RDS(LinearDS(1.0, dim=2), t_f=2.0, **FIXED).fit(demo)
    model = LMDS(rds, optimize_hyperparameters=False, **FIXED).fit(demo)
    x = demo.pos[::10]
    st = model.initial_state(x)
    assert st.shape == (x.shape[0], 1)
    st = model.advance(st, 3.0, x)
    np.testing.assert_allclose(model.phase(st), rds.phase(st))
    M = model.modulation(x)
    np.testing.assert_allclose(
        model.velocity(x, st), np.einsum("nij,nj->ni", M, rds.velocity(x, st)), atol=1e-12
    )
    assert model.off_time == rds.off_time
    # training targets with the base at its initial state (s = 1)
    np.testing.assert_allclose(model.base_velocity(x), rds.reshaped_velocity(x, 1.0))


def test_conformance_on_lasa_angle():
    _, demos = lasa_protocol("Angle")
    method = get_method("Linear+LMDS")
    assert method.name == "Linear+LMDS" and method.incremental
    gen = checks.check_learner(lambda: method.build(2, np.zeros(2), **method.params()), demos)
    # a band around the measured reproduction error (SEA 328 / 239 / 182 mm², tol 0.1 mm)
    refs, _ = lasa_protocol("Angle")
    roll = rollout(gen, np.stack([d.pos[0] for d in demos]), dt=0.01, duration=13.4, tol=0.1)
    sea = [metrics.swept_error_area(roll.x[i], refs[i].pos) for i in range(3)]
    assert roll.converged.all()
    np.testing.assert_allclose(sea, [328, 239, 182], rtol=0.1)


def test_save_load_round_trip(tmp_path):
    _, demos = lasa_protocol("Angle")
    model = LMDS(
        LinearDS(3.0, dim=2),
        c_bar=1.5,
        speed_ratio_bounds=(0.02, 50.0),
        n_restarts=1,
        random_state=4,
        relative_length_bounds=(0.12, 0.25),
    )
    model.fit(demos[:2]).partial_fit(demos[2])
    path = model.save(tmp_path / "lmds.npz")
    back = LMDS.load(path)
    assert back.get_params().keys() == model.get_params().keys()
    for key, value in model.get_params().items():
        if key != "base_ds":
            assert back.get_params()[key] == value, key
    np.testing.assert_array_equal(back.base_ds.A, model.base_ds.A)
    assert (back.n_kept_, back.n_offered_, back.n_skipped_) == (
        model.n_kept_,
        model.n_offered_,
        model.n_skipped_,
    )
    assert back.rotation_gp_.get_params() == model.rotation_gp_.get_params()
    assert back.speed_gp_.get_params() == model.speed_gp_.get_params()
    Q = np.concatenate([d.pos for d in demos]) + 1.0
    np.testing.assert_allclose(back.modulated_velocity(Q), model.modulated_velocity(Q), rtol=1e-9, atol=1e-9)
    unfitted = LMDS.load(LMDS(LinearDS(3.0, dim=3)).save(tmp_path / "u.npz"))
    assert unfitted.rotation_gp_ is None and unfitted.dim == 3
    with pytest.raises(TypeError, match="expected RDS"):
        persistence.load(path, RDS)


def test_seds_lmds_fits_its_base_first(tmp_path):
    _, demos = lasa_protocol("Angle")
    method = get_method("SEDS+LMDS")
    assert method.name == "SEDS+LMDS"
    learner = method.build(
        2, np.zeros(2), **method.params(seds={"n_components": 2, "n_restarts": 1}, n_restarts=1)
    )
    with pytest.raises(ValueError, match="fit"):
        learner.modulated_velocity(np.zeros(2))
    seds = learner.base_ds
    learner.fit(demos)
    assert learner.base_ds is not seds and not seds._fitted  # the caller's object is not touched
    np.testing.assert_allclose(learner.base_velocity(demos[0].pos), learner.base_ds(demos[0].pos))
    before = learner.modulated_velocity(demos[0].pos)
    with pytest.raises(ValueError):  # a demonstration at the goal: refused, and nothing changes
        learner.fit(Demonstration(np.zeros((5, 2)), np.ones((5, 2)), np.arange(5.0)))
    np.testing.assert_array_equal(learner.modulated_velocity(demos[0].pos), before)
    roll = rollout(learner, np.stack([d.pos[0] for d in demos]), dt=0.01, duration=15.0, tol=0.1)
    assert roll.converged.all()
    back = LMDS.load(learner.save(tmp_path / "seds_lmds.npz"))
    assert back.fit_base and type(back.base_ds).__name__ == "SEDS"
    np.testing.assert_allclose(
        back.velocity(demos[0].pos, back.initial_state(demos[0].pos)),
        learner.modulated_velocity(demos[0].pos),
        rtol=1e-9,
        atol=1e-9,
    )
    inc = method.build(2, np.zeros(2), **method.params(seds={"n_components": 2, "n_restarts": 1}, c_bar=5.0))
    inc.partial_fit(demos[0])  # fits the base on the first demonstration, then modulates
    assert inc.base is not None and 0 < inc.n_kept_ < inc.n_offered_


# -- bad input --------------------------------------------------------------------------------------
def test_bad_input():
    f = LinearDS(1.0, dim=2)
    for d in (1, 4, 6):
        with pytest.raises(ValueError, match="2-D .* and 3-D"):
            LMDS(LinearDS(1.0, dim=d))
        with pytest.raises(ValueError, match="2-D .* and 3-D"):
            get_method("Linear+LMDS").build(d, np.zeros(d), **get_method("Linear+LMDS").params())
    model = LMDS(f, optimize_hyperparameters=False)
    with pytest.raises(ValueError, match="no demonstrations"):
        model.fit([])
    with pytest.raises(ValueError, match="2-D .* and 3-D"):
        model.fit(Demonstration(np.ones((5, 4)), np.ones((5, 4)), np.arange(5.0)))
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        model.fit(Demonstration(np.ones((5, 3)), np.ones((5, 3)), np.arange(5.0)))
    with pytest.raises(ValueError, match="NaN"):
        model.modulated_velocity(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        model.velocity(np.zeros((2, 3)), np.zeros((2, 0)))
    with pytest.raises(ValueError, match="one row per point"):
        model.velocity(np.zeros((3, 2)), np.zeros((2, 0)))
    with pytest.raises(TypeError):
        LMDS("not a ds")
    bad_kwargs = [
        ({"c_bar": -1.0}, ValueError, "c_bar"),
        ({"speed_ratio_bounds": (2.0, 3.0)}, ValueError, "speed_ratio_bounds"),
        ({"speed_ratio_bounds": 0.5}, TypeError, "speed_ratio_bounds"),
        ({"relative_length_bounds": (0.3, 0.1)}, ValueError, "relative_length_bounds"),
        ({"signal_variance": 0.0}, ValueError, "signal_variance"),
        ({"noise_variance": "0.1"}, TypeError, "noise_variance"),
        ({"optimize_hyperparameters": "yes"}, TypeError, "optimize_hyperparameters"),
        ({"n_restarts": 1.5}, TypeError, "n_restarts"),
        ({"length_scale": 1.0}, TypeError, "squared_length_scale"),
        ({"lengthscale": 1.0}, TypeError, "unexpected"),
        ({"fit_base": True}, TypeError, "fit_base"),
    ]
    for kwargs, exc, match in bad_kwargs:
        with pytest.raises(exc, match=match):
            LMDS(f, **kwargs)


@pytest.mark.slow
def test_table_i_linear_lmds_band():
    """Paper Table I protocol on the 26 LASA shapes; bands around our measured numbers (SEA
    116 / 46 / 334 mm², V_rmse 3.0 / 1.8 / 5.8 mm/s; the paper's row: 233 / 44 / 842, 6.6 / 3.2 / 32.4)."""
    method = get_method("Linear+LMDS")
    sea, vr = [], []
    for shape in lasa.SINGLE_NAMES:
        refs, demos = lasa_protocol(shape)
        model = method.build(2, np.zeros(2), **method.params()).fit(demos)
        starts = np.stack([d.pos[0] for d in demos])
        roll = rollout(model, starts, dt=0.01, duration=1.2 * max(d.duration for d in refs) + 10.0, tol=0.1)
        sea += [metrics.swept_error_area(roll.x[i], refs[i].pos) for i in range(3)]
        vr += [metrics.velocity_rmse(model.modulated_velocity(d.pos), d.vel) for d in demos]
    np.testing.assert_allclose(metrics.summary(sea), (116, 46, 334), rtol=0.15)
    np.testing.assert_allclose(metrics.summary(vr), (3.0, 1.8, 5.8), rtol=0.15)
