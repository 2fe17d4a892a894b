"""Theorem 1 on non-linear bases: RDS reshaping a SEDS and a CLF-DM system still converges to the goal.

The paper's Theorem 1 needs only a GAS base ``f`` and ``s_hat = 0`` after ``t_f``. ``tests/test_rds.py``
checks it on linear bases; here the base is a random SEDS (stable linear experts blended by a GMM,
``rds_gym.ds.seds.SEDS.from_gmm``) and a CLF-DM (a GP ``f_orig`` stabilised by a WSAQF control
Lyapunov function, ``rds_gym.ds.clfdm.CLFDM``). The reshaping data push away from the goal (the worst
case for stability, as in the paper's Sec. V-D failure case), so ``u`` can hold the motion away from the
goal while the clock is on; every rollout must still converge, and only after ``t_f``.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rds_gym.data import Demonstration
from rds_gym.ds.clfdm import CLFDM
from rds_gym.ds.seds import SEDS
from rds_gym.ds.wsaqf import wsaqf_from_parameters, wsaqf_parameter_count
from rds_gym.generators.rds import RDS

pytestmark = pytest.mark.numerics  # GP factorisations and long integrations: BLAS-kernel dependent

RDS_GP = {"signal_variance": 4.0, "squared_length_scale": 0.5, "noise_variance": 0.01}


def _pushing_away(rng: np.random.Generator, goal: np.ndarray, n: int) -> Demonstration:
    """``n`` points around the goal whose velocities point away from it (plus noise)."""
    d = goal.size
    X = goal + rng.normal(scale=2.0, size=(n, d))
    V = (X - goal) * rng.uniform(0.5, 5.0, size=(n, 1)) + rng.normal(size=(n, d))
    return Demonstration(pos=X, vel=V, t=np.arange(n, dtype=float))


def _random_seds(rng: np.random.Generator, d: int, k: int, goal: np.ndarray) -> tuple[SEDS, float]:
    """A SEDS of ``k`` experts ``A_j (x - goal)`` with ``A_j + A_j^T`` negative definite, as a joint
    GMM over ``[x; xdot]`` (the toolbox's format); returns it and the slowest experts' contraction rate."""
    priors = rng.dirichlet(np.ones(k))
    means, covs, rates = [], [], []
    for _ in range(k):
        M = rng.normal(size=(d, d))
        skew = rng.normal(scale=2.0, size=(d, d))
        A = -(M @ M.T + rng.uniform(0.3, 2.0) * np.eye(d)) + 0.5 * (skew - skew.T)
        rates.append(-np.linalg.eigvalsh(0.5 * (A + A.T)).max())
        mu = goal + rng.normal(scale=2.0, size=d)
        R = rng.normal(size=(d, d))
        Sx = R @ R.T + 0.5 * np.eye(d)
        Q = 0.1 * np.eye(d)
        means.append(np.r_[mu, A @ (mu - goal)])
        covs.append(np.block([[Sx, Sx @ A.T], [A @ Sx, A @ Sx @ A.T + Q]]))
    return SEDS.from_gmm(priors, np.array(means), np.array(covs), goal=goal), float(min(rates))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    d=st.integers(2, 3),
    k=st.integers(1, 4),
    n=st.integers(1, 30),
    seed=st.integers(0, 2**31 - 1),
    t_f=st.floats(0.2, 2.0),
)
def test_theorem_1_on_a_seds_base(d, k, n, seed, t_f):
    rng = np.random.default_rng(seed)
    goal = rng.normal(size=d)
    seds, rate = _random_seds(rng, d, k, goal)
    # the base alone is GAS: V = |x - goal|² decreases at a rate of at least 2 * rate
    model = RDS(seds, t_f=t_f, **RDS_GP).fit(_pushing_away(rng, goal, n))
    x0 = goal + rng.normal(scale=3.0, size=(3, d))
    roll = model.rollout(x0, dt=0.01, duration=model.clock.decayed_by() + 25.0 / rate, tol=1e-3)
    assert roll.converged.all(), x0[~roll.converged]
    assert roll.t[-1] > t_f  # the run may only end once the clock has switched u off


def _random_clfdm(rng: np.random.Generator, goal: np.ndarray) -> CLFDM:
    """A CLF-DM on a random 2-D GP ``f_orig`` (its own, possibly unstable, velocities) and a random WSAQF."""
    d, k = 2, int(rng.integers(0, 4))
    theta = rng.normal(0.0, 0.5, size=wsaqf_parameter_count(d, k))
    m = d * (d + 1) // 2
    theta[(m - 1) + k * m :] = rng.uniform(-1.5, 1.5, size=k * d)  # the WSAQF centres near the goal
    clf = wsaqf_from_parameters(theta, d, k, goal=goal, scale=1.0)
    t = np.linspace(0.0, 2.0, 25)
    # a demonstration that circles the goal outward: f_orig alone is not stable
    r = 1.0 + 0.5 * t
    pos = goal + np.c_[r * np.cos(2 * t), r * np.sin(2 * t)]
    demo = Demonstration(pos=pos, vel=np.gradient(pos, t, axis=0), t=t)
    return CLFDM(
        signal_variance=1.0,
        squared_length_scale=0.5,
        noise_variance=0.01,
        n_components=k,
        rho0=1.0,
        kappa0=1.0,
        goal=goal,
    ).fit(demo, clf=clf)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n=st.integers(1, 30), seed=st.integers(0, 2**31 - 1), t_f=st.floats(0.2, 2.0))
def test_theorem_1_on_a_clfdm_base(n, seed, t_f):
    rng = np.random.default_rng(seed)
    goal = rng.normal(size=2)
    base = _random_clfdm(rng, goal)
    model = RDS(base, t_f=t_f, **RDS_GP).fit(_pushing_away(rng, goal, n))
    x0 = goal + rng.normal(scale=3.0, size=(3, 2))
    # the CLF makes V fall at least at rho(|x - goal|) |grad V|, rho = 1 - exp(-|x - goal|): after
    # t_f the motion descends V and converges exponentially near the goal
    roll = model.rollout(x0, dt=0.01, duration=model.clock.decayed_by() + 60.0, tol=1e-3)
    assert roll.converged.all(), x0[~roll.converged]
    assert roll.t[-1] > t_f
