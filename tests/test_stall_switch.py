"""StallSwitchRDS (rds_gym.generators.stall_switch), the stall metric and the stall experiment."""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rds_gym import checks, metrics, persistence
from rds_gym.catalogue import fit_method, get_method, make_learner
from rds_gym.data import lasa, synthetic
from rds_gym.ds import LinearDS
from rds_gym.generators.integrate import rollout
from rds_gym.generators.rds import RDS
from rds_gym.generators.stall_switch import StallSwitchRDS, switched_clock_value

# The paper's Sec. V-D case (rds_gym.experiments.spurious): xdot = -3 x from [2, 2], a demonstration
# from the goal out to [0.6, 0.6]; the GP of the paper's figure.
SPURIOUS_GP = {"signal_variance": 1.0, "squared_length_scale": 0.01, "noise_variance": 0.01}
START = np.array([2.0, 2.0])
T_F = 2.0


def spurious(cls: type = StallSwitchRDS, **kw) -> RDS:
    return cls(LinearDS(3.0, dim=2), t_f=T_F, **SPURIOUS_GP, **kw).fit(synthetic.spurious_demonstration())


def _stalls(model: RDS, roll) -> list:
    # the paper's detection (metrics.stall_intervals, rds-gym reproduce spurious's instrument, not the
    # stall measure of the bench): the velocity vanishes (< 0.01 m/s) away from the goal (> 0.05 m)
    return metrics.stall_intervals(roll.t, roll.x[0], roll.xdot[0], model.goal, 1e-2, 0.05)


# -- the analytic case ----------------------------------------------------------------------------
def test_spurious_case_rds_waits_until_t_f_the_variant_leaves_after_the_dwell():
    paper, variant = spurious(RDS), spurious()
    r_paper = paper.rollout(START, dt=0.005, duration=T_F + 3.0, tol=1e-3)
    r_var = variant.rollout(START, dt=0.005, duration=T_F + 3.0, tol=1e-3)
    (a0, b0, p0), *_ = _stalls(paper, r_paper)
    (a1, b1, p1), *_ = _stalls(variant, r_var)
    # the same spurious equilibrium near the demonstration's end [0.6, 0.6] (measured: [0.65, 0.65])
    np.testing.assert_allclose(p0, [0.65, 0.65], atol=0.03)
    np.testing.assert_allclose(p1, p0, atol=0.03)
    assert a1 == pytest.approx(a0, abs=0.02)  # the motion is the paper's until it stands
    assert b0 == pytest.approx(T_F, abs=0.05)  # the paper's RDS stands until t_f (measured 2.00 s)
    # the variant: about tau (0.5 s) of standing below its v_stall, then s decays (measured end 1.04 s)
    assert b1 - a1 < variant.stall_dwell + 0.2
    t_paper = metrics.convergence_time(r_paper.t, r_paper.x[0], paper.goal, 1e-2)  # measured 3.64 s
    t_var = metrics.convergence_time(r_var.t, r_var.x[0], variant.goal, 1e-2)  # measured 2.68 s
    assert t_paper > 3.4 and t_var < 3.0 and t_paper - t_var > 0.7
    assert r_var.converged[0] and r_paper.converged[0]


def test_thresholds_from_the_demonstrations_and_fixed_ones():
    demo = synthetic.spurious_demonstration()
    model = spurious()
    speed = np.linalg.norm([0.6, 0.6]) / 1.0  # the demonstration's path speed (m/s)
    assert model.demo_speed_ == pytest.approx(speed)
    assert model.stall_speed_ == pytest.approx(0.05 * speed)
    assert model.arrival_radius_ == pytest.approx(0.0)  # it starts at the goal
    model.partial_fit(synthetic.spurious_demonstration(end=(1.2, 0.0), duration=2.0))
    assert model.demo_speed_ == pytest.approx((speed + 0.6) / 2)
    assert model.arrival_radius_ == pytest.approx(0.0)
    fixed = StallSwitchRDS(LinearDS(3.0, dim=2), stall_speed=0.3, arrival_radius=0.2).fit(demo)
    assert (fixed.stall_speed_, fixed.arrival_radius_) == (0.3, 0.2)
    assert StallSwitchRDS(LinearDS(3.0, dim=2)).stall_speed_ is None  # before any demonstration


def test_bad_settings_and_calls_raise_named_errors():
    with pytest.raises(ValueError, match="stall_dwell"):
        StallSwitchRDS(LinearDS(3.0, dim=2), stall_dwell=0.0)
    with pytest.raises(ValueError, match="stall_fraction"):
        StallSwitchRDS(LinearDS(3.0, dim=2), stall_fraction=-1.0)
    with pytest.raises(TypeError, match="unexpected"):
        StallSwitchRDS(LinearDS(3.0, dim=2), stall_seconds=1.0)
    model = spurious()
    state = model.initial_state(START)
    with pytest.raises(ValueError, match="needs the positions"):
        model.advance(state, 0.01)
    with pytest.raises(ValueError, match="one row per point"):
        model.velocity(np.zeros((2, 2)), state)
    still = StallSwitchRDS(LinearDS(3.0, dim=2))
    demo = synthetic.spurious_demonstration()
    bad = type(demo)(np.ones((5, 3)), np.ones((5, 3)), np.arange(5.0))  # the wrong dimension
    with pytest.raises(ValueError):
        still.fit(bad)
    assert still.gp_ is None and still.demo_speed_ is None  # nothing changed


def test_state_is_explicit_per_instance_and_latched():
    model = spurious()
    x = np.array([[0.65, 0.65], [2.0, 2.0]])  # at the spurious equilibrium / moving fast
    state = model.initial_state(x)
    np.testing.assert_array_equal(state[:, 1], [T_F, T_F])
    dt = 0.01
    for _ in range(int(round(model.stall_dwell / dt)) + 1):
        before = state.copy()
        state = model.advance(state, dt, x)
        np.testing.assert_array_equal(before, before.copy())  # pure
    assert model.switched(state).tolist() == [True, False]
    t_switch = state[0, 1]
    assert t_switch == pytest.approx(model.stall_dwell, abs=2 * dt)
    # latched: moving again never raises the switch time, the dwell no longer counts
    state = model.advance(state, dt, np.array([[2.0, 2.0], [2.0, 2.0]]))
    assert state[0, 1] == t_switch
    s = model.phase(state)
    assert s[0] < s[1] == pytest.approx(1.0)


def test_agent_loop_drives_a_batch_unchanged():
    from rds_gym.agents.ds_agent import DSAgent
    from rds_gym.envs.tasks.observation import ObservationLayout

    spec = SimpleNamespace(
        dim=2, position_slice=slice(0, 2), max_speed=100.0, control_dt=0.025, env_id="test", shape=None,
        observation_layout=ObservationLayout(2),
    )  # fmt: skip
    agent = DSAgent(spurious(), spec, "spurious")
    x = np.array([[0.65, 0.65], [2.0, 2.0]])
    obs = np.hstack([x, np.zeros((2, 3))])
    _, state = agent.predict(obs)
    for _ in range(30):
        _, state = agent.predict(obs, state)
    assert agent.generator.switched(state).tolist() == [True, False]
    _, state = agent.predict(obs, state, episode_start=np.array([True, False]))
    assert agent.generator.switched(state).tolist() == [False, False]  # a reset row starts over


# -- Theorem 1 ----------------------------------------------------------------------------------------
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    x0=st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
    stall_speed=st.floats(1e-3, 20.0),
    dwell=st.floats(1e-3, 1.0),
    arrival=st.floats(1e-3, 1.0),
)
def test_theorem_1_the_switch_latches_by_t_f_and_every_motion_converges(x0, stall_speed, dwell, arrival):
    model = spurious(stall_speed=stall_speed, stall_dwell=dwell, arrival_radius=arrival)
    x = np.asarray(x0, dtype=float)
    state = model.initial_state(x)
    dt = 0.02
    previous = state[0, 1]
    for _ in range(int((T_F + 0.5) / dt)):
        state = model.advance(state, dt, x)
        assert state[0, 1] <= min(previous, T_F)  # T only decreases and never exceeds t_f
        previous = state[0, 1]
        x = x + dt * model.velocity(x[None], state)[0]
    roll = model.rollout(np.asarray(x0, dtype=float), dt=0.01, duration=T_F + 4.0, tol=1e-3)
    after = roll.t > T_F
    # s after t_f is below the paper's envelope exp(-alpha (t - t_f))
    assert np.all(roll.s[after] <= np.exp(-model.alpha * (roll.t[after] - T_F)) + 1e-12)
    assert roll.converged[0]


def test_switched_clock_is_the_papers_clock_when_never_switched():
    model = spurious()
    t = np.linspace(0.0, 4.0, 41)
    np.testing.assert_allclose(
        switched_clock_value(model.clock, t, np.full_like(t, T_F)), model.clock.value(t)
    )
    s = switched_clock_value(model.clock, t, np.full_like(t, 1.0))
    np.testing.assert_allclose(s[t > 1.0], np.exp(-model.alpha * (t[t > 1.0] - 1.0)))


# -- no change where nothing stalls ------------------------------------------------------------------
def test_identical_to_linear_rds_where_nothing_stalls():
    # GShape: measured, the switch never latches from its training starts (on Angle it does, at a
    # near-goal spurious equilibrium 1.7 mm from the goal; paths then differ by up to 1.1 mm).
    demos = [d.subsample(100).drop_last(10) for d in lasa.load("GShape").demos[:3]]
    paper = fit_method("Linear+RDS", demos)
    variant = fit_method("Linear+RDS-switch", demos)
    starts = np.stack([d.pos[0] for d in demos])
    r0 = rollout(paper, starts, dt=0.01, duration=paper.off_time + 3.0)
    r1 = rollout(variant, starts, dt=0.01, duration=variant.off_time + 3.0)
    # Measured: the paths agree to rounding (max difference 0).
    np.testing.assert_allclose(r1.x, r0.x, rtol=0, atol=1e-6)
    for i, demo in enumerate(demos):
        assert metrics.swept_error_area(r1.x[i], demo.pos) == pytest.approx(
            metrics.swept_error_area(r0.x[i], demo.pos), abs=1e-3
        )


# -- conformance and persistence ------------------------------------------------------------------------
def test_conformance_and_round_trip(tmp_path):
    model = spurious()
    checks.check_motion_generator(model, starts=np.array([[2.0, 2.0], [-1.0, 0.5], [0.65, 0.65]]), scale=2.0)
    path = persistence.save(model, tmp_path / "switch.npz")
    back = persistence.load(path, StallSwitchRDS)
    assert back.get_params().keys() == model.get_params().keys()
    assert (back.stall_speed_, back.arrival_radius_, back.demo_speed_) == (
        model.stall_speed_,
        model.arrival_radius_,
        model.demo_speed_,
    )
    r0 = model.rollout(START, dt=0.01, duration=4.0)
    r1 = back.rollout(START, dt=0.01, duration=4.0)
    np.testing.assert_allclose(r1.x, r0.x, rtol=0, atol=1e-9)


def test_registered_methods_build_the_variant():
    for name in ("Linear+RDS-switch", "SEDS+RDS-switch"):
        method = get_method(name)
        assert method.incremental
        learner = make_learner(name, 2, demos=[synthetic.spurious_demonstration()])
        assert isinstance(learner, StallSwitchRDS)
        assert learner.stall_dwell == 0.5 and learner.stall_fraction == 0.05


# -- the stall metric ---------------------------------------------------------------------------------
def _stop_and_go(pause: float, at: tuple[float, float] = (50.0, 0.0), t: np.ndarray | None = None):
    """An analytic path from (100, 0) to the goal (0, 0) at 50 mm/s that stands still for ``pause`` s at
    ``at``, sampled at the times ``t`` (default every 0.01 s). Returns ``(t, path, (t_arrive, t_leave))``."""
    start, at_ = np.array([100.0, 0.0]), np.asarray(at, dtype=float)
    t_arrive = np.linalg.norm(at_ - start) / 50.0
    t_leave = t_arrive + pause
    t_end = t_leave + np.linalg.norm(at_) / 50.0
    if t is None:
        t = 0.01 * np.arange(int(round(t_end / 0.01)) + 1)
    knots, points = [0.0, t_arrive, t_leave, t_end], np.array([start, at_, at_, np.zeros(2)])
    path = np.stack([np.interp(t, knots, points[:, k]) for k in range(2)], axis=1)
    return t, path, (t_arrive, t_leave)


def test_a_pause_away_from_the_goal_is_one_stall_of_the_analytic_length():
    # Reference speed 50 mm/s: a 1 s window stalls if it moves less than 0.05 * 50 * 1 = 2.5 mm, so the
    # windows starting from 0.05 s before the pause to 0.05 s before its end stall, and the covered
    # interval runs from 0.05 s before the pause to 0.05 s after it.
    for pause in (1.0, 1.5, 4.0):
        t, path, (arrive, leave) = _stop_and_go(pause)
        found = metrics.stalls(t, path, np.zeros(2), reference_speed=50.0, goal_tolerance=1.0)
        assert len(found) == 1
        a, b, p = found[0]
        assert a == pytest.approx(arrive - 0.05, abs=0.011) and b == pytest.approx(leave + 0.05, abs=0.011)
        np.testing.assert_allclose(p, [50.0, 0.0], atol=0.2)
        assert metrics.stalled(t, path, np.zeros(2), 50.0, 1.0)
    # two pauses are two stalls
    t1, p1, _ = _stop_and_go(1.5)
    t2, p2, _ = _stop_and_go(2.0, at=(20.0, 0.0))
    path = np.concatenate([p1[: int(np.argmax(p1[:, 0] < 30.0))], p2[int(np.argmax(p2[:, 0] < 30.0)) :]])
    found = metrics.stalls(0.01 * np.arange(len(path)), path, np.zeros(2), 50.0, 1.0)
    assert len(found) == 2
    np.testing.assert_allclose([found[0][2], found[1][2]], [[50.0, 0.0], [20.0, 0.0]], atol=0.2)
    assert [round(b - a, 1) for a, b, _ in found] == [1.6, 2.1]


def test_no_stall_when_the_pause_is_short_or_at_the_goal():
    assert not metrics.stalled(*_stop_and_go(0.5)[:2], np.zeros(2), 50.0, 1.0)  # shorter than 1 s
    assert not metrics.stalled(*_stop_and_go(0.9)[:2], np.zeros(2), 50.0, 1.0)
    assert not metrics.stalled(*_stop_and_go(3.0, at=(3.0, 0.0))[:2], np.zeros(2), 50.0, 1.0)  # within 5 mm
    assert metrics.stalled(*_stop_and_go(3.0, at=(6.0, 0.0))[:2], np.zeros(2), 50.0, 1.0)  # beyond 5 mm
    # a path that ends before a whole window away from the goal has passed has no stall
    t, path, _ = _stop_and_go(0.0)
    assert metrics.stalls(t[:50], path[:50] * 0 + 50.0, np.zeros(2), 50.0, 1.0) == []
    assert metrics.stalls(t[:1], path[:1], np.zeros(2), 50.0, 1.0) == []


def test_stalls_on_non_uniform_sample_times():
    rng = np.random.default_rng(3)
    _, _, (arrive, leave) = _stop_and_go(1.5)
    t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.002, 0.02, 400))])
    t = t[t <= leave + 1.0]
    t, path, _ = _stop_and_go(1.5, t=t)
    (a, b, p), *rest = metrics.stalls(t, path, np.zeros(2), 50.0, 1.0)
    assert rest == []
    # a window ends at the sample nearest to 1 s later: within half a step (<= 0.01 s) of 1 s
    assert a == pytest.approx(arrive - 0.05, abs=0.03) and b == pytest.approx(leave + 0.05, abs=0.03)
    np.testing.assert_allclose(p, [50.0, 0.0], atol=0.5)
    t, path, _ = _stop_and_go(0.5, t=t)
    assert not metrics.stalled(t, path, np.zeros(2), 50.0, 1.0)


def _old_protocol_stalled(
    path, goal, control_dt, reference_speed, goal_tolerance, seconds, fraction, radius_factor
):
    """The bench's stall as it scored every committed bench record (``rds_gym.bench.protocol.stalled``
    before the stall had one home), copied verbatim as the oracle."""
    path = np.asarray(path, dtype=float)
    w = max(1, int(round(seconds / control_dt)))
    if len(path) <= w:
        return False
    far = np.linalg.norm(path - np.asarray(goal, dtype=float), axis=1) > radius_factor * goal_tolerance
    moved = np.linalg.norm(path[w:] - path[:-w], axis=1)
    # every point of the window [i, i + w] far from the goal: a running count of near points
    near = np.concatenate([[0], np.cumsum(~far)])
    window_far = (near[w + 1 :] - near[: len(path) - w]) == 0
    return bool(np.any(window_far & (moved < fraction * reference_speed * seconds)))


def _random_stop_and_go(seed: int, n: int, dt: float, seconds: float, speed: float, radius: float):
    """Runs of standing (tiny jitter) and moving (random velocity up to 2 ``speed``), each up to 2
    windows long, and a goal placed near a random sample (0-3 ``radius`` away)."""
    rng = np.random.default_rng(seed)
    steps, longest = [], max(2, int(2 * seconds / dt))
    while len(steps) < n:
        k = int(rng.integers(1, longest + 1))
        if rng.random() < 0.5:
            steps.extend(rng.normal(0.0, 1e-3 * speed * dt, (k, 2)))
        else:
            steps.extend(np.repeat(rng.normal(0.0, speed, (1, 2)) * dt, k, axis=0))
    path = np.cumsum(np.array(steps[:n]), axis=0)
    goal = path[rng.integers(n)] + rng.normal(0.0, radius, 2)
    return path, goal


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.filter_too_much])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 300),
    dt=st.floats(0.002, 0.4),
    seconds=st.floats(0.01, 2.0),
    fraction=st.floats(0.01, 0.5),
    radius_factor=st.floats(0.5, 10.0),
    speed=st.floats(0.5, 100.0),
    tol=st.floats(0.1, 5.0),
)
def test_stalled_on_uniform_times_is_the_old_bench_definition(
    seed, n, dt, seconds, fraction, radius_factor, speed, tol
):
    from hypothesis import assume, event

    steps = seconds / dt
    assume(abs(steps - np.floor(steps) - 0.5) > 1e-6)  # round() of an exact half step is a tie either way
    path, goal = _random_stop_and_go(seed, n, dt, seconds, speed, radius_factor * tol)
    t = dt * np.arange(n)
    old = _old_protocol_stalled(path, goal, dt, speed, tol, seconds, fraction, radius_factor)
    event(f"stalled: {old}")
    assert metrics.stalled(t, path, goal, speed, tol, seconds, fraction, radius_factor) == old
    found = metrics.stalls(t, path, goal, speed, tol, seconds, fraction, radius_factor)
    assert bool(found) == old
    w = max(1, int(round(steps)))
    far = np.linalg.norm(path - goal, axis=1) > radius_factor * tol
    for a, b, p in found:
        assert b - a >= w * dt - 1e-9  # each stall covers at least one window ...
        assert np.all(far[(t >= a) & (t <= b)])  # ... lying wholly away from the goal
        assert p.shape == (2,)
    assert all(nxt[0] > prev[1] for prev, nxt in zip(found, found[1:], strict=False))  # disjoint, in order


def test_stall_metric_refuses_bad_input():
    t, path, _ = _stop_and_go(1.5)
    with pytest.raises(ValueError, match="reference_speed"):
        metrics.stalled(t, path, np.zeros(2), 0.0, 1.0)
    with pytest.raises(ValueError, match="goal_tolerance"):
        metrics.stalls(t, path, np.zeros(2), 50.0, -1.0)
    with pytest.raises(ValueError, match="seconds"):
        metrics.stalled(t, path, np.zeros(2), 50.0, 1.0, seconds=0.0)
    with pytest.raises(ValueError, match="increase"):
        metrics.stalled(t[::-1], path, np.zeros(2), 50.0, 1.0)
    with pytest.raises(ValueError, match="one time per sample"):
        metrics.stalled(t[:-1], path, np.zeros(2), 50.0, 1.0)
    with pytest.raises(ValueError, match="NaN"):
        metrics.stalled(np.where(t > 1.0, np.nan, t), path, np.zeros(2), 50.0, 1.0)
    with pytest.raises(ValueError, match="dimension"):
        metrics.stalled(t, path, np.zeros(3), 50.0, 1.0)
    with pytest.raises(ValueError, match=r"\(T, d\)"):
        metrics.stalled(t, path[:, 0], np.zeros(2), 50.0, 1.0)


def test_no_lasa_demonstration_stalls():
    # The stall definition must not fire on what was demonstrated (all 26 shapes, all 7 demonstrations),
    # at the recorded sampling and sub-sampled to 100 points.
    for name in lasa.SINGLE_NAMES:
        for demo in lasa.load(name).demos:
            for d in (demo, demo.subsample(100)):
                assert not metrics.stalled(d.t, d.pos, d.pos[-1], metrics.path_speed(d), 1.0), name


def test_path_speed():
    t, path, _ = _stop_and_go(1.5)
    assert metrics.path_speed(path, t) == pytest.approx(100.0 / t[-1])


# -- the experiment ---------------------------------------------------------------------------------
def test_stall_experiment_writes_its_outputs(tmp_path):
    from rds_gym.experiments import stall

    rows = stall.run(
        tmp_path,
        figures=True,
        shapes=("Angle",),
        agents=("Linear+RDS", "Linear+RDS-switch"),
        offsets=(0.0, 5.0),
        draws=2,
        workers=1,
    )
    assert len(rows) == 2 * 3 * (1 + 2)
    assert {r["agent"] for r in rows} == {"Linear+RDS", "Linear+RDS-switch"}
    assert all(r["arrived"] for r in rows)
    md = (tmp_path / "stall.md").read_text()
    assert "rds-gym reproduce stall" in md and "Stall rate" in md
    timing = r"\n18 reproductions \(refused ones included\); wall time \d+ s with 1 worker process\(es\)\.\n"
    assert re.search(timing, md)
    assert (tmp_path / "stall.png").stat().st_size > 0
    assert (tmp_path / "stall.csv").read_text().count("\n") == len(rows) + 1


def test_a_start_rk4_refuses_is_left_out_and_the_rest_kept():
    from rds_gym import validation
    from rds_gym.experiments import stall

    class StiffAcross:
        """xdot = -diag(1, 300) x: RK4 at dt = 0.01 s is unstable for the second coordinate's mode."""

        goal = np.zeros(2)
        dim = 2

        def __call__(self, x):
            pts, single = validation.points(x, 2)
            v = -pts * np.array([1.0, 300.0])
            return v[0] if single else v

    x0 = np.array([[1.0, 0.0], [1.0, 1.0], [2.0, 0.0]])  # only the second start excites the stiff mode
    roll, kept = stall._integrate(StiffAcross(), x0, dt=0.01, duration=2.0)
    assert kept.tolist() == [0, 2] and roll.x.shape[0] == 2


@pytest.mark.parametrize("first_point", ["threshold", "always"])
def test_partial_fit_takes_the_first_point_rule_as_rds_does(first_point):
    demo = synthetic.spurious_demonstration()
    # c_bar above every target: the paper's rule keeps nothing, the authors' keeps the first point
    kw = {**SPURIOUS_GP, "c_bar": 1e6}
    variant = StallSwitchRDS(LinearDS(3.0, dim=2), **kw).partial_fit(demo, first_point=first_point)
    paper = RDS(LinearDS(3.0, dim=2), **kw).partial_fit(demo, first_point=first_point)
    assert variant.n_kept_ == paper.n_kept_ == (1 if first_point == "always" else 0)
    with pytest.raises(ValueError, match="first_point"):
        StallSwitchRDS(LinearDS(3.0, dim=2), **kw).partial_fit(demo, first_point="sometimes")
