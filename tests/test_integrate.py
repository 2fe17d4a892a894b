"""The integrator under extreme arguments: named limits, and RK4 steps beyond their stability limit."""

import numpy as np
import pytest

from rds_gym.data import Demonstration
from rds_gym.ds import LinearDS
from rds_gym.generators.integrate import (
    MAX_BYTES,
    RK4_STABILITY_LIMIT,
    DivergenceError,
    StepSizeError,
    rollout,
)
from rds_gym.generators.rds import RDS
from rds_gym.validation import ResourceLimitError

GP = {"signal_variance": 1.0, "squared_length_scale": 0.05, "noise_variance": 1e-3}


def rk4_amplification(z: complex) -> float:
    """|R(z)| of classical RK4 on ``x' = lambda x``, ``z = lambda dt``: the analytic stability oracle."""
    return abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def arc_demo(n=40):
    t = np.linspace(0, 1.5, n)
    pos = np.c_[np.cos(2 * t) - 1.2, np.sin(2 * t)]
    return Demonstration(pos=pos, vel=np.gradient(pos, t, axis=0), t=t)


@pytest.mark.parametrize(
    "kwargs, says",
    [
        ({"dt": 1e-320}, "needs inf steps"),  # subnormal dt: duration / dt overflows
        ({"duration": 1e308}, "needs inf steps"),
        ({"duration": 1e300, "dt": 1e-10}, "needs inf steps"),
        ({"duration": 1e6, "dt": 1e-3}, "needs 1e\\+09 steps, above max_steps=10000000"),
    ],
)
def test_extreme_duration_or_dt_is_a_named_limit(kwargs, says):
    with pytest.raises(ResourceLimitError, match=says) as info:
        rollout(LinearDS(3.0), np.ones(2), **kwargs)
    assert info.value.limit_name == "max_steps" and "pass a larger max_steps" in str(info.value)


def test_t_f_1e308_is_a_named_limit_not_an_overflow():
    model = RDS(LinearDS(3.0, dim=2), t_f=1e308, **GP).fit(arc_demo())
    with pytest.raises(ResourceLimitError, match="max_steps"):
        model.rollout(np.array([-0.2, 0.1]))  # default duration t_f + 10 s
    roll = model.rollout(np.array([-0.2, 0.1]), duration=0.05)  # an explicit duration is fine
    assert roll.t[-1] == pytest.approx(0.05)


def test_a_huge_max_steps_is_bounded_by_memory_before_anything_runs():
    # max_steps=10**12 lifts the step cap: the result's size is then what refuses, at once.
    with pytest.raises(ResourceLimitError, match=r"would need about .* GiB, above max_bytes") as info:
        rollout(LinearDS(3.0), np.ones((10, 2)), dt=1e-3, duration=1e9, max_steps=10**12)
    assert info.value.limit_name == "max_bytes" and info.value.limit == MAX_BYTES
    with pytest.raises(ResourceLimitError, match="max_bytes=1000 "):
        rollout(LinearDS(3.0), np.ones(2), dt=0.01, duration=1.0, max_bytes=1000)
    assert rollout(LinearDS(3.0), np.ones(2), dt=0.01, duration=1.0, max_bytes=10**6).x.shape[1] > 1


def test_an_infinite_off_time_needs_an_explicit_duration():
    class Forever:
        goal = np.zeros(2)
        dim = 2
        off_time = float("inf")

        def initial_state(self, x0):
            return np.zeros((len(x0), 1))

        def velocity(self, x, state):
            return -3.0 * x

        def advance(self, state, dt, x=None):
            return state + dt

        def phase(self, state):
            return np.ones(len(state))

    with pytest.raises(ValueError, match="off_time is inf.*pass duration"):
        rollout(Forever(), np.ones(2))
    assert rollout(Forever(), np.ones(2), duration=1.0).t[-1] == pytest.approx(1.0)


def test_linear_ds_3_at_dt_1_is_refused_although_it_stays_inside_the_scale_check():
    x0 = np.array([1.0, -0.5])
    # Before: 10 steps growing x1.375 each (24x in all, inside the 1000x scale check), returned silently.
    assert rk4_amplification(-3.0) ** 10 < 1e3
    with pytest.raises(StepSizeError, match=r"beyond RK4's stability limit.*about 3 1/s") as info:
        rollout(LinearDS(3.0), x0, dt=1.0)
    assert isinstance(info.value, DivergenceError)
    assert info.value.rate == pytest.approx(3.0)
    assert info.value.max_stable_dt == pytest.approx(RK4_STABILITY_LIMIT / 3.0)


@pytest.mark.parametrize("z", [0.5, 2.0, 2.6, 2.75, 2.80, 2.9, 3.5, 6.0])
def test_step_size_error_iff_rk4_is_unstable_for_a_scalar_rate(z):
    dt = 0.5
    gain = z / dt
    unstable = rk4_amplification(-z) > 1.0
    if unstable:
        with pytest.raises(StepSizeError):
            rollout(LinearDS(gain), np.array([1.0, 2.0]), dt=dt, duration=40 * dt, tol=1e-300)
    else:
        roll = rollout(LinearDS(gain), np.array([1.0, 2.0]), dt=dt, duration=40 * dt, tol=1e-300)
        assert np.linalg.norm(roll.x[0, -1]) < np.linalg.norm(roll.x[0, 0])


@pytest.mark.parametrize("angle_deg", [95.0, 122.0, 150.0])
@pytest.mark.parametrize("radius", [2.55, 2.7, 2.9, 3.1])
def test_step_size_error_iff_rk4_is_unstable_for_a_rotating_rate(angle_deg, radius):
    # A = a I + w J is normal with eigenvalues a +- i w; z = -dt (a +- i w) at the given angle/radius.
    dt = 0.1
    z = radius * np.exp(1j * np.deg2rad(angle_deg))
    lam = -z / dt
    A = np.array([[lam.real, lam.imag], [-lam.imag, lam.real]])
    amp = rk4_amplification(z)
    if abs(amp - 1.0) < 2e-3:
        pytest.skip("on the stability boundary: growth too slow to call either way")
    run = lambda: rollout(LinearDS(A), np.array([1.0, 0.0]), dt=dt, duration=60 * dt, tol=1e-300)  # noqa: E731
    if amp > 1.0:
        with pytest.raises(StepSizeError):
            run()
    else:
        run()


def test_a_learned_rds_at_ordinary_steps_is_not_flagged():
    model = RDS(LinearDS(3.0, dim=2), t_f=3.0, **GP).fit(arc_demo())
    starts = np.array([[-0.2, 0.0], [-0.3, 0.3], [0.4, -0.2]])
    for dt in (0.005, 0.02, 0.05):
        roll = model.rollout(starts, dt=dt, duration=6.0, tol=1e-2)
        assert roll.converged.all()


def test_step_size_error_survives_pickling_so_a_worker_pool_reports_it():
    import pickle

    err = StepSizeError("dt too large", dt=1.0, rate=3.0)
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is StepSizeError
    assert str(back) == "dt too large"
    assert (back.dt, back.rate, back.max_stable_dt) == (err.dt, err.rate, err.max_stable_dt)
