"""The architecture: generators, the one integrator, persistence, the registry, and the reliability fixes."""

import io
import json
import os
import stat
import zipfile

import numpy as np
import pytest

from rds_gym import checks, metrics, persistence, validation
from rds_gym.catalogue import TABLE_I, fit_method, get_method, make_learner, method_names, register_method
from rds_gym.data import Demonstration, lasa
from rds_gym.ds import DynamicalSystem, LinearDS
from rds_gym.ds.clfdm import CLFDM
from rds_gym.ds.seds import SEDS
from rds_gym.generators.base import (
    DSGenerator,
    MotionGenerator,
    as_generator,
    is_dynamical_system,
    is_motion_generator,
)
from rds_gym.generators.integrate import DivergenceError, rollout
from rds_gym.generators.rds import RDS
from rds_gym.gp import NotFittedError
from rds_gym.learner import IncrementalLearner, Learner
from rds_gym.registry import Method, Registry

GP = {"signal_variance": 1.0, "squared_length_scale": 0.05, "noise_variance": 1e-3}


def arc_demo(n=60, offset=0.0):
    t = np.linspace(0, 1.5, n)
    pos = np.c_[np.cos(2 * t) - 1.2, np.sin(2 * t) + offset]
    return Demonstration(pos=pos, vel=np.gradient(pos, t, axis=0), t=t)


# -- protocols ------------------------------------------------------------------------------------


def test_rds_is_a_generator_not_a_dynamical_system():
    model = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo())
    assert isinstance(model, MotionGenerator)
    assert not isinstance(model, DynamicalSystem)
    assert isinstance(LinearDS(3.0), DynamicalSystem) and not isinstance(LinearDS(3.0), MotionGenerator)
    assert as_generator(model) is model
    assert isinstance(as_generator(LinearDS(3.0)), DSGenerator)
    with pytest.raises(TypeError, match="neither"):
        as_generator(object())


def test_protocols_are_decided_by_declared_attributes_without_running_properties():
    # An unfitted learner's goal / base raise (NotFittedError, ValueError); Python 3.11's isinstance on
    # a runtime protocol evaluates them, 3.12's does not: the predicates look the attributes up statically.
    clfdm = CLFDM()
    assert is_dynamical_system(clfdm) and not is_motion_generator(clfdm)
    seds_rds = RDS(SEDS(), fit_base=True)
    assert is_motion_generator(seds_rds) and not is_dynamical_system(seds_rds)
    assert as_generator(seds_rds) is seds_rds
    with pytest.raises(NotFittedError, match="not fitted"):
        as_generator(clfdm).velocity(np.zeros((1, 2)), np.zeros((1, 0)))
    assert not is_dynamical_system(object()) and not is_motion_generator(LinearDS(3.0))


def test_generator_state_is_per_instance():
    model = RDS(LinearDS(3.0, dim=2), t_f=1.0, **GP).fit(arc_demo())
    x = np.array([[-0.2, 0.0], [0.3, 0.4]])
    st = model.initial_state(x)
    assert st.shape == (2, 1)
    late = st.copy()
    late[1, 0] = 5.0  # the second instance is long past t_f: u is off there
    v = model.velocity(x, late)
    np.testing.assert_allclose(v[0], model.reshaped_velocity(x[0], 1.0))
    np.testing.assert_allclose(v[1], LinearDS(3.0)(x[1]), atol=1e-12)
    np.testing.assert_allclose(model.advance(st, 0.1), st + 0.1)
    np.testing.assert_allclose(model.phase(late), [1.0, model.clock.value(5.0)])


def test_reshaping_an_rds_again_through_the_protocol():
    inner = RDS(LinearDS(3.0, dim=2), t_f=3.0, **GP).fit(arc_demo())
    outer = RDS(inner, t_f=3.0, **GP).fit(arc_demo(offset=0.2))
    X, Y = outer.training_data(arc_demo(offset=0.2))
    np.testing.assert_allclose(Y, arc_demo(offset=0.2).vel - inner.reshaped_velocity(X, 1.0))
    assert outer.initial_state(np.zeros((3, 2))).shape == (3, 2)  # [t_outer, t_inner]
    roll = outer.rollout(np.array([-0.2, 0.2]), dt=0.01)
    assert roll.converged.all()


def test_conformance_of_every_registered_method():
    demos = [d.subsample(60).drop_last(6) for d in lasa.load("Angle").demos[:2]]
    for name in method_names():
        method = get_method(name)
        gen = checks.check_learner(lambda m=method: make_learner(m.name, 2, demos=demos), demos)
        assert isinstance(gen, MotionGenerator)


def test_check_dynamical_system_on_linear_ds_and_a_failing_one():
    checks.check_dynamical_system(LinearDS(np.array([[2.0, 1.0], [-1.0, 1.0]]), goal=np.array([1.0, 2.0])))

    class Unstable:
        goal = np.zeros(2)
        dim = 2

        def __call__(self, x):
            x, single = validation.points(x, 2)
            v = 0.5 * x
            return v[0] if single else v

    with pytest.raises((AssertionError, DivergenceError)):
        checks.check_dynamical_system(Unstable())


# -- the integrator -------------------------------------------------------------------------------


def test_rollout_of_a_ds_is_rk4_exact():
    x0 = np.array([[1.0, 2.0]])
    roll = rollout(LinearDS(3.0), x0, dt=0.01, duration=1.0)
    np.testing.assert_allclose(roll.x[0], x0 * np.exp(-3 * roll.t)[:, None], atol=1e-8)


def test_rollout_refuses_a_step_count_above_the_cap():
    with pytest.raises(ValueError, match="max_steps"):
        rollout(LinearDS(3.0), np.ones(2), dt=1e-9, duration=20.0)
    r = rollout(LinearDS(3.0), np.ones(2), dt=0.5, duration=1.0, max_steps=2)
    assert len(r.t) <= 3


def test_rollout_detects_finite_divergence():
    with pytest.raises(DivergenceError, match="diverged|NaN"):
        rollout(LinearDS(3.0), np.ones(2), dt=1.0, duration=200.0)


def test_rollout_bad_arguments_are_named():
    with pytest.raises(TypeError, match="dt"):
        rollout(LinearDS(3.0), np.ones(2), dt="0.01")
    with pytest.raises(ValueError, match="duration"):
        rollout(LinearDS(3.0), np.ones(2), duration=-1.0)
    with pytest.raises(ValueError, match="x0"):
        rollout(LinearDS(3.0), np.ones(3))


def test_stop_at_first_arrival():
    model = RDS(LinearDS(3.0, dim=2), t_f=5.0, **GP).fit(arc_demo())
    full = model.rollout(np.array([-0.2, 0.0]), dt=0.01, tol=1e-3, arrival_tol=0.05)
    early = model.rollout(np.array([-0.2, 0.0]), dt=0.01, tol=1e-3, arrival_tol=0.05, stop_at_arrival=True)
    k = int(full.arrival_index[0])
    assert k > 0 and np.linalg.norm(full.x[0, k]) < 0.05 <= np.linalg.norm(full.x[0, k - 1])
    assert early.x.shape[1] == k + 1
    np.testing.assert_allclose(early.x[0], full.x[0, : k + 1])
    np.testing.assert_allclose(full.until_arrival(0), early.x[0])


# -- RDS reliability ------------------------------------------------------------------------------


def test_velocity_refuses_nan_or_out_of_range_clock():
    model = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo())
    for bad in (np.nan, 1.5, -0.1):
        with pytest.raises(ValueError, match="s"):
            model.reshaped_velocity(np.zeros(2), bad)


def test_string_and_nan_hyperparameters_are_named():
    f = LinearDS(3.0, dim=2)
    with pytest.raises(TypeError, match="c_bar"):
        RDS(f, c_bar="abc")
    with pytest.raises(ValueError, match="c_bar"):
        RDS(f, c_bar=np.nan)
    with pytest.raises(TypeError, match="n_restarts"):
        RDS(f, n_restarts=2.5)
    with pytest.raises(ValueError, match="relative_length_bounds"):
        RDS(f, relative_length_bounds=(0.3, 0.1))


def test_partial_fit_is_atomic(monkeypatch):
    model = RDS(LinearDS(3.0, dim=2), c_bar=0.0, **GP).partial_fit(arc_demo(40))
    before_X = np.array(model.gp_.X_train_)
    q = np.random.default_rng(0).normal(size=(5, 2))
    before_u = model.reshaping_input(q)
    counters = (model.n_kept_, model.n_offered_)
    gp = model.gp_
    original_add = type(gp).add
    calls = {"n": 0}

    def failing_add(self, x, y):
        calls["n"] += 1
        if calls["n"] == 20:
            raise np.linalg.LinAlgError("simulated failure at point 20")
        return original_add(self, x, y)

    monkeypatch.setattr(type(gp), "add", failing_add)
    with pytest.raises(np.linalg.LinAlgError):
        model.partial_fit(arc_demo(60, offset=0.3))
    monkeypatch.undo()
    np.testing.assert_array_equal(model.gp_.X_train_, before_X)
    # the rollback refits the kept points in one batch (another summation order than point by point)
    np.testing.assert_allclose(
        model.reshaping_input(q), before_u, rtol=1e-9, atol=1e-9 * np.abs(before_u).max()
    )
    assert (model.n_kept_, model.n_offered_) == counters


# -- persistence ----------------------------------------------------------------------------------


def test_every_parameter_and_counter_round_trips(tmp_path):
    model = RDS(
        LinearDS(np.array([[3.0, 0.5], [-0.5, 2.0]]), goal=np.array([0.1, 0.2])),
        c_bar=0.01,
        t_f=4.0,
        alpha=7.0,
        s0=0.9,
        optimize_hyperparameters=True,
        n_restarts=1,
        random_state=5,
        relative_length_bounds=(0.05, 0.4),
        **GP,
    )
    model.fit(arc_demo())
    model.partial_fit(arc_demo(50, offset=0.1))
    back = RDS.load(model.save(tmp_path / "m.npz"))
    p, q = model.get_params(), back.get_params()
    assert {k: v for k, v in p.items() if k != "base_ds"} == {k: v for k, v in q.items() if k != "base_ds"}
    np.testing.assert_array_equal(back.base_ds.A, model.base_ds.A)
    assert (back.n_kept_, back.n_offered_) == (model.n_kept_, model.n_offered_)
    assert back.gp_.get_params() == model.gp_.get_params()
    x = np.random.default_rng(2).normal(size=(9, 2))
    np.testing.assert_allclose(back.reshaping_input(x), model.reshaping_input(x), rtol=1e-7, atol=1e-9)


def test_nested_rds_round_trips(tmp_path):
    inner = RDS(LinearDS(3.0, dim=2), t_f=3.0, **GP).fit(arc_demo())
    outer = RDS(inner, t_f=2.0, **GP).fit(arc_demo(offset=0.2))
    back = persistence.load(persistence.save(outer, tmp_path / "n.npz"), RDS)
    x = np.random.default_rng(3).normal(size=(4, 2))
    st = outer.initial_state(x)
    np.testing.assert_allclose(back.velocity(x, st), outer.velocity(x, st), rtol=1e-9, atol=1e-12)
    with pytest.raises(TypeError, match="expected LinearDS"):
        persistence.load(tmp_path / "n.npz", LinearDS)


def _forged_large_file(path, n_points):
    """A model file with n_points training points that compresses to almost nothing."""
    model = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo(5))
    config, arrays = persistence.pack(model)
    arrays["X"] = np.zeros((n_points, 2))
    arrays["Y"] = np.zeros((n_points, 2))
    header = {
        "format": persistence.FORMAT,
        "version": persistence.FORMAT_VERSION,
        "model": config,
        "metadata": {},
        "shapes": {k: [list(a.shape), a.dtype.str] for k, a in arrays.items()},
    }
    header["sha256"] = persistence._digest(header, arrays)
    blob = np.frombuffer(json.dumps(header).encode(), dtype=np.uint8)
    np.savez_compressed(path, __header__=blob, **arrays)


def test_oversized_file_is_refused_before_reading(tmp_path):
    path = tmp_path / "forged.npz"
    _forged_large_file(path, 30_000)
    assert path.stat().st_size < 20_000
    with pytest.raises(ValueError, match="max_rows"):
        RDS.load(path)
    with pytest.raises(ValueError, match="max_bytes"):
        RDS.load(path, max_bytes=1000, max_rows=10**6)


def test_save_refuses_a_symlink_keeps_permissions_and_leaves_no_temp(tmp_path):
    from rds_gym.validation import SymlinkError

    model = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo())
    target = tmp_path / "real.npz"
    model.save(target)
    os.chmod(target, 0o640)
    before = target.read_bytes()
    link = tmp_path / "link.npz"
    link.symlink_to(target)
    model.partial_fit(arc_demo(20, offset=0.5))
    with pytest.raises(SymlinkError, match="symbolic link"):
        model.save(link)  # would replace the link's target
    assert link.is_symlink() and os.readlink(link) == str(target) and target.read_bytes() == before
    model.save(target)
    assert stat.S_IMODE(os.stat(target).st_mode) == 0o640
    assert RDS.load(link).n_train == model.n_train  # reading through a link is fine
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.npz", "real.npz"]


def test_save_refuses_to_replace_what_is_not_a_regular_file(tmp_path):
    model = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo())
    (tmp_path / "adir").mkdir()
    with pytest.raises(ValueError, match="not a regular file"):
        model.save(tmp_path / "adir")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    with pytest.raises(ValueError, match="not a regular file"):
        model.save(fifo)
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    with pytest.raises(ValueError, match="not a regular file"):
        model.save("/dev/null")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "fifo"]


def test_failed_write_keeps_the_old_file(tmp_path, monkeypatch):
    model = RDS(LinearDS(3.0, dim=2), **GP).fit(arc_demo())
    path = model.save(tmp_path / "m.npz")
    before = path.read_bytes()

    def broken_fsync(fd):
        raise OSError("disk full (simulated)")

    monkeypatch.setattr(os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="disk full"):
        model.partial_fit(arc_demo(10, offset=0.4)).save(path)
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.npz"]


def test_pickled_or_foreign_npz_is_refused(tmp_path):
    buf = io.BytesIO()
    np.savez(buf, __header__=np.array([{"format": "rds-gym/model"}], dtype=object))
    (tmp_path / "p.npz").write_bytes(buf.getvalue())
    with pytest.raises(ValueError, match="not a valid"):
        persistence.load(tmp_path / "p.npz")
    with zipfile.ZipFile(tmp_path / "z.npz", "w") as zf:
        zf.writestr("X.npy", b"junk")
    with pytest.raises(ValueError, match="no header"):
        persistence.load(tmp_path / "z.npz")
    with pytest.raises(FileNotFoundError):
        persistence.load(tmp_path / "missing.npz")


# -- the registry ---------------------------------------------------------------------------------


def test_registry_names_and_errors():
    assert "Linear+RDS" in method_names()
    with pytest.raises(ValueError, match="Linear\\+RDS"):
        get_method("Linear+RSD")
    with pytest.raises(ValueError, match="no setting"):
        make_learner("Linear+RDS", 2, t_ff=3.0)
    with pytest.raises(ValueError, match="already registered"):
        register_method(Method("Linear+RDS", "dup", build=lambda dim, goal: LinearDS(3.0)))


def test_catalogue_order_and_learner_protocol():
    assert method_names()[: len(TABLE_I)] == TABLE_I
    assert TABLE_I[0] == "Linear+RDS" and TABLE_I[-1] == "Linear+RDS-gated"
    for name in method_names():
        method = get_method(name)
        learner = make_learner(name, 2, demos=[arc_demo()])
        assert isinstance(learner, Learner)
        assert isinstance(learner, IncrementalLearner) == method.incremental, name
    registry = Registry()
    liar = registry.register(
        Method("liar", "says incremental", build=lambda dim, goal: SEDS(), incremental=True)
    )
    with pytest.raises(TypeError, match="without partial_fit"):
        liar.learner(2)
    assert registry.names() == ("liar",) and "liar" in registry and "Linear+RDS" not in registry


def test_fit_method_applies_the_t_f_rule():
    demos = [arc_demo(), arc_demo(80)]
    gen = fit_method("Linear+RDS", demos, optimize_hyperparameters=False, **GP)
    assert gen.t_f == pytest.approx(1.2 * 1.5)
    gen2 = fit_method("Linear+RDS", demos, t_f=9.0, optimize_hyperparameters=False, **GP)
    assert gen2.t_f == 9.0


# -- data and metrics -----------------------------------------------------------------------------


def test_lasa_arrays_cannot_be_edited_through_the_cache():
    demo = lasa.load("GShape")[0]
    with pytest.raises(ValueError, match="read-only"):
        demo.pos[:] /= 1000
    assert np.abs(lasa.load("GShape")[0].pos).max() > 1.0


def test_demonstration_copies_what_it_validates():
    pos = np.zeros((4, 2))
    demo = Demonstration(pos, np.zeros((4, 2)), np.arange(4.0))
    pos[2] = np.nan
    assert np.isfinite(demo.pos).all()


def test_resample_refuses_absurd_sizes():
    with pytest.raises(ValueError, match="MAX_RESAMPLE_POINTS"):
        metrics.resample_path(np.zeros((3, 2)), 10**9)
    with pytest.raises(TypeError, match="n_points"):
        metrics.resample_path(np.zeros((3, 2)), 2.5)


def test_shape_error_is_zero_for_a_perfect_reproduction():
    demo = lasa.load("Sshape")[0].subsample(100)
    assert metrics.shape_error(demo.pos, demo) == pytest.approx(0.0, abs=1e-9)
    assert metrics.swept_error_area(demo.pos, demo) > 10.0  # the paper's SEA has a floor
    shifted = demo.pos + np.array([1.0, 0.0])
    assert metrics.shape_error(shifted, demo) > 1.0
