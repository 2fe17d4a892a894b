import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rds_gym import checks, metrics
from rds_gym.catalogue import get_method
from rds_gym.data import Demonstration, lasa
from rds_gym.generators.dmp import DMP, time_indexed_velocity_rmse
from rds_gym.generators.integrate import rollout


def curved_demo(T: float = 2.0, n: int = 401, y0=(1.0, -0.5), g=(0.2, 0.3)) -> Demonstration:
    """A minimum-jerk reach with a sideways bump: starts and ends at rest, ends at ``g``."""
    t = np.linspace(0.0, T, n)
    s = t / T
    y0, g = np.asarray(y0), np.asarray(g)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    mjd = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
    bump = np.sin(np.pi * s) ** 3
    bumpd = 3 * np.sin(np.pi * s) ** 2 * np.cos(np.pi * s) * np.pi / T
    pos = y0 + (g - y0) * mj[:, None] + np.c_[0.3 * bump, -0.2 * bump]
    vel = (g - y0) * mjd[:, None] + np.c_[0.3 * bumpd, -0.2 * bumpd]
    return Demonstration(pos, vel, t)


def lasa_protocol(shape: str = "Angle"):
    refs = [d.subsample(100) for d in lasa.load(shape).demos[:3]]
    return refs, [d.drop_last(10) for d in refs]


def reference_solution(dmp: DMP, x0: np.ndarray, t_eval: np.ndarray) -> np.ndarray:
    d = x0.size

    def rhs(t, z):
        y, v = z[:d][None, :], z[d:][None, :]
        return np.r_[v[0], dmp.acceleration(np.array([t]), y, v)[0]]

    sol = solve_ivp(rhs, (0.0, t_eval[-1]), np.r_[x0, np.zeros(d)], t_eval=t_eval, rtol=1e-11, atol=1e-12)
    return sol.y[:d].T


# -- against movement_primitives --------------------------------------------------------------------
def test_weights_and_open_loop_match_movement_primitives():
    mp = pytest.importorskip("movement_primitives.dmp")
    demo = curved_demo()
    ref = mp.DMP(2, execution_time=demo.duration, dt=0.001, n_weights_per_dim=20, int_dt=1e-5)
    ref.imitate(demo.t, demo.pos)
    # same velocity estimate as movement_primitives (finite differences of the positions)
    ours = DMP(20, goal=demo.pos[-1]).fit(Demonstration.from_positions(demo.pos, demo.dt))
    np.testing.assert_allclose(ours.centers_, ref.forcing_term.centers, rtol=1e-12)
    np.testing.assert_allclose(ours.widths_, ref.forcing_term.widths, rtol=1e-9)
    # The forcing term agrees to 1e-4; the weights of the late basis functions (where z ~ 0.01 makes
    # them ill-determined) differ by up to 3 % because movement_primitives zeroes the last velocity
    # and acceleration samples, so compare the weights of the first half only.
    f_ref = ref.forcing_term(demo.t).T
    np.testing.assert_allclose(ours.forcing_term(demo.t), f_ref, atol=1e-4 * np.abs(f_ref).max())
    np.testing.assert_allclose(ours.weights_[:10], ref.forcing_term.weights_.T[:10], rtol=1e-4)
    # open loop: their Euler at 1e-5 s against our batch generator under rds_gym.generators.integrate.rollout
    T, Y = ref.open_loop(step_function="euler-cython")
    roll = rollout(ours, demo.pos[0], dt=0.01, duration=demo.duration)
    Yi = np.stack([np.interp(roll.t, T, Y[:, k]) for k in range(2)], axis=1)
    np.testing.assert_allclose(roll.x[0], Yi, atol=1e-4)
    assert np.abs(roll.x[0] - Yi).max() > 1e-8  # two different integrators, not the same numbers


# -- the generator reproduces its own open-loop trajectory ------------------------------------------
@pytest.mark.parametrize("feedback_gain", [0.0, 5.0])
def test_rollout_is_the_dmp_open_loop_trajectory(feedback_gain):
    _, demos = lasa_protocol("GShape")
    dmp = DMP(15, goal=np.zeros(2), feedback_gain=feedback_gain).fit(demos)
    x0 = demos[1].pos[0] + np.array([3.0, -2.0])
    roll = rollout(dmp, x0, dt=0.01, duration=dmp.off_time + 3.0)
    exact = reference_solution(dmp, x0, roll.t)
    np.testing.assert_allclose(roll.x[0], exact, atol=1e-6 * np.abs(exact).max())
    # and the phase the rollout reports is the canonical phase at the rollout's times
    np.testing.assert_allclose(roll.s, np.exp(-dmp.alpha_z * roll.t / dmp.off_time), rtol=1e-12)


def test_feedback_gain_pulls_a_perturbed_position_back():
    dmp = DMP(10, goal=np.zeros(2), feedback_gain=4.0).fit(curved_demo(g=(0.0, 0.0)))
    st = dmp.advance(dmp.initial_state(np.array([[1.0, -0.5]])), 0.5)
    y, yd = st[0, 1:3], st[0, 3:]
    x = y + np.array([0.1, -0.2])
    np.testing.assert_allclose(dmp.velocity(x, st), yd + 4.0 * (y - x))
    open_loop = DMP(10, goal=np.zeros(2)).fit(curved_demo(g=(0.0, 0.0)))
    np.testing.assert_allclose(open_loop.velocity(x, st), yd)


# -- learning ---------------------------------------------------------------------------------------
def test_averaged_weights_equal_fitting_the_time_normalised_mean():
    # two demonstrations on the same normalised-time grid, different durations
    a, b = curved_demo(T=2.0, n=200), curved_demo(T=3.0, n=200, y0=(1.2, -0.3), g=(0.1, 0.3))
    u = np.linspace(0, 1, 200)
    dy = [np.gradient(d.pos, u, axis=0) for d in (a, b)]  # dy/du
    demo_a = Demonstration(a.pos, dy[0] / 2.0, 2.0 * u)
    demo_b = Demonstration(b.pos, dy[1] / 3.0, 3.0 * u)
    mean = Demonstration((a.pos + b.pos) / 2, (dy[0] + dy[1]) / 2 / 2.5, 2.5 * u)
    g = np.array([0.15, 0.3])
    both = DMP(12, goal=g).fit([demo_a, demo_b])
    one = DMP(12, goal=g).fit(mean)
    np.testing.assert_allclose(both.weights_, one.weights_, rtol=1e-9, atol=1e-9 * np.abs(one.weights_).max())
    assert both.off_time == pytest.approx(2.5) and both.n_demos_ == 2


def test_reproduces_a_single_demonstration_from_its_start():
    demo = lasa.load("Sshape").demos[0].subsample(100)
    dmp = DMP(goal=np.zeros(2)).fit(demo)
    roll = rollout(dmp, demo.pos[0], dt=0.01, duration=dmp.off_time + 10, tol=0.1)
    assert roll.converged[0]
    sea = metrics.swept_error_area(roll.x[0], demo.pos)
    # measured 56 mm²; the demonstration scored against itself gives 58 mm² (the SEA's sampling floor)
    assert 45 < sea < 70
    assert metrics.swept_error_area(demo.pos, demo.pos) == pytest.approx(57.5, abs=0.5)
    assert time_indexed_velocity_rmse(dmp, demo) < 7.0  # measured 5.7 mm/s
    with_more = DMP(40, goal=np.zeros(2)).fit(demo)
    assert time_indexed_velocity_rmse(with_more, demo) < time_indexed_velocity_rmse(dmp, demo)


def test_other_starts_converge_to_the_goal_and_instances_are_independent():
    demo = lasa.load("Angle").demos[0].subsample(100)
    dmp = DMP(goal=np.zeros(2)).fit(demo)
    starts = demo.pos[0] + np.array([[0.0, 0.0], [15.0, -10.0], [-30.0, 20.0]])
    roll = rollout(dmp, starts, dt=0.01, duration=dmp.off_time + 10, tol=0.05)
    assert roll.converged.all()
    alone = rollout(dmp, starts[1:2], dt=0.01, duration=roll.t[-1] + 0.005, tol=0.05)
    scale = np.abs(roll.x[1]).max()  # a batch and a single instance: equal up to rounding, not bit for bit
    np.testing.assert_allclose(alone.x[0], roll.x[1], rtol=1e-9, atol=1e-9 * scale)
    # an instance started later is the same motion shifted in time
    st = dmp.initial_state(starts[:2])
    st[1] = dmp.advance(dmp.initial_state(starts[1:2]), 0.7)[0]
    later = dmp.advance(st, 0.3)
    np.testing.assert_allclose(later[1], dmp.advance(dmp.initial_state(starts[1:2]), 1.0)[0], rtol=1e-5)
    np.testing.assert_allclose(dmp.phase(later), np.exp(-dmp.alpha_z * np.array([0.3, 1.0]) / dmp.off_time))


def test_goal_defaults_to_the_mean_end_point():
    _, demos = lasa_protocol("Angle")
    dmp = DMP().fit(demos)
    np.testing.assert_allclose(dmp.goal, np.mean([d.pos[-1] for d in demos], axis=0))
    np.testing.assert_allclose(DMP(goal=np.zeros(2)).fit(demos).goal, 0.0)
    assert dmp.phase(dmp.initial_state(demos[0].pos[0]))[0] == 1.0
    assert dmp.canonical_phase(dmp.off_time) == pytest.approx(0.01)


def test_time_indexed_velocity_rmse_vanishes_on_the_dmps_own_motion():
    _, demos = lasa_protocol("Worm")
    dmp = DMP(goal=np.zeros(2)).fit(demos)
    t = np.arange(0, 300) * 0.01
    st = dmp.initial_state(demos[0].pos[0])
    pos, vel = [st[0, 1:3]], [st[0, 3:]]
    for _ in t[1:]:
        st = dmp.advance(st, 0.01)
        pos.append(st[0, 1:3])
        vel.append(st[0, 3:])
    own = Demonstration(np.array(pos), np.array(vel), t)
    assert time_indexed_velocity_rmse(dmp, own) < 1e-12


# -- conformance, persistence, bad input ------------------------------------------------------------
def test_conformance_on_lasa_angle():
    _, demos = lasa_protocol("Angle")
    method = get_method("DMP")
    assert method.name == "DMP" and not method.incremental
    gen = checks.check_learner(lambda: method.build(2, np.zeros(2), **method.params()), demos)
    refs, _ = lasa_protocol("Angle")
    roll = rollout(gen, np.stack([d.pos[0] for d in demos]), dt=0.01, duration=13.4, tol=0.1)
    sea = [metrics.swept_error_area(roll.x[i], refs[i].pos) for i in range(3)]
    np.testing.assert_allclose(sea, [57, 158, 220], rtol=0.1)  # measured SEA (mm²)


def test_save_load_round_trip(tmp_path):
    _, demos = lasa_protocol("Angle")
    dmp = DMP(
        17,
        30.0,
        7.5,
        final_phase=0.02,
        overlap=0.7,
        regularization=1e-3,
        feedback_gain=2.0,
        max_substep=0.004,
    ).fit(demos)
    back = DMP.load(dmp.save(tmp_path / "dmp.npz"))
    assert back.get_params().keys() == dmp.get_params().keys()
    for key, value in dmp.get_params().items():
        assert (
            np.array_equal(back.get_params()[key], value)
            if key == "goal"
            else back.get_params()[key] == value
        )
    np.testing.assert_array_equal(back.weights_, dmp.weights_)
    np.testing.assert_array_equal(back.goal, dmp.goal)
    assert back.off_time == dmp.off_time and back.n_demos_ == 3
    x0 = np.stack([d.pos[0] for d in demos])
    st = dmp.advance(dmp.initial_state(x0), 0.8)
    np.testing.assert_array_equal(back.advance(st, 0.3), dmp.advance(st, 0.3))
    unfitted = DMP.load(DMP(goal=np.ones(3)).save(tmp_path / "u.npz"))
    assert unfitted.weights_ is None
    np.testing.assert_array_equal(unfitted.get_params()["goal"], np.ones(3))


def test_bad_input():
    demo = curved_demo()
    for kwargs, exc, match in [
        ({"n_weights_per_dim": 1}, ValueError, "n_weights_per_dim"),
        ({"n_weights_per_dim": 2.5}, TypeError, "n_weights_per_dim"),
        ({"alpha_y": -1.0}, ValueError, "alpha_y"),
        ({"beta_y": "6"}, TypeError, "beta_y"),
        ({"final_phase": 1.0}, ValueError, "final_phase"),
        ({"overlap": 0.0}, ValueError, "overlap"),
        ({"regularization": -1e-3}, ValueError, "regularization"),
        ({"feedback_gain": np.nan}, ValueError, "feedback_gain"),
        ({"max_substep": 0.0}, ValueError, "max_substep"),
        ({"goal": [np.nan, 0.0]}, ValueError, "goal"),
    ]:
        with pytest.raises(exc, match=match):
            DMP(**kwargs)
    with pytest.raises(ValueError, match="not fitted"):
        DMP().initial_state(np.zeros(2))
    with pytest.raises(ValueError, match="no demonstrations"):
        DMP().fit([])
    with pytest.raises(ValueError, match="goal has 3"):
        DMP(goal=np.zeros(3)).fit(demo)
    with pytest.raises(ValueError, match="different dimensions"):
        DMP().fit([demo, Demonstration(np.ones((5, 3)), np.ones((5, 3)), np.arange(5.0))])
    with pytest.raises(ValueError, match="at least 2 samples"):
        DMP().fit(Demonstration(np.ones((1, 2)), np.ones((1, 2)), np.zeros(1)))
    dmp = DMP().fit(demo)
    st = dmp.initial_state(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="NaN"):
        dmp.velocity(np.array([[np.nan, 0.0], [0.0, 0.0]]), st)
    with pytest.raises(ValueError, match=r"state must have shape \(2, 5\)"):
        dmp.velocity(np.zeros((2, 2)), st[:, :3])
    with pytest.raises(ValueError, match=r"shape \(N, 2\)"):
        dmp.initial_state(np.zeros((1, 3)))
    with pytest.raises(ValueError, match="dt"):
        dmp.advance(st, -0.1)
    with pytest.raises(TypeError, match="dt"):
        dmp.advance(st, "0.01")


@pytest.mark.slow
def test_table_i_protocol_band():
    """The accuracy protocol on the 26 LASA shapes; bands around our measured numbers (SEA
    114 / 59 / 243 mm², time-indexed V_rmse 6.1 / 3.4 / 11.3 mm/s)."""
    method = get_method("DMP")
    sea, vr = [], []
    for shape in lasa.SINGLE_NAMES:
        refs, demos = lasa_protocol(shape)
        dmp = method.build(2, np.zeros(2), **method.params()).fit(demos)
        starts = np.stack([d.pos[0] for d in demos])
        roll = rollout(dmp, starts, dt=0.01, duration=1.2 * max(d.duration for d in refs) + 10.0, tol=0.1)
        assert roll.converged.all()
        sea += [metrics.swept_error_area(roll.x[i], refs[i].pos) for i in range(3)]
        vr += [time_indexed_velocity_rmse(dmp, d) for d in demos]
    np.testing.assert_allclose(metrics.summary(sea), (114, 59, 243), rtol=0.15)
    np.testing.assert_allclose(metrics.summary(vr), (6.1, 3.4, 11.3), rtol=0.15)


@pytest.mark.parametrize("first", ["rds_gym.generators.dmp", "rds_gym.generators.lmds", "rds_gym.catalogue"])
def test_catalogue_entries_import_in_any_order(first):
    import subprocess
    import sys

    code = (
        f"import {first}\n"
        "from rds_gym import catalogue\n"
        "from rds_gym.generators.dmp import DMP\n"
        "from rds_gym.generators.lmds import LMDS\n"
        "assert isinstance(catalogue.make_learner('DMP', 2), DMP)\n"
        "assert isinstance(catalogue.make_learner('SEDS+LMDS', 2), LMDS)\n"
        "assert catalogue.method_names()[:7] == catalogue.TABLE_I\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
