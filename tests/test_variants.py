"""GatedRDS (rds_gym.generators.gated): no equilibrium but the goal in its ball, Theorem 1, conformance."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rds_gym import catalogue, checks, metrics, persistence
from rds_gym.data import Demonstration, synthetic
from rds_gym.ds import LinearDS
from rds_gym.experiments import accuracy, equilibria
from rds_gym.generators.gated import GatedRDS, smoothstep
from rds_gym.generators.rds import RDS

K = 3.0


def _spurious_pair():
    """The paper's Sec. V-D case: a demonstration from the goal outward creates u = -f near it."""
    demo = synthetic.spurious_demonstration()
    params = {"signal_variance": 1.0, "squared_length_scale": 0.01, "noise_variance": 0.01, "t_f": 2.0}
    paper = RDS(LinearDS(K, dim=2), **params).fit(demo)
    gated = GatedRDS(LinearDS(K, dim=2), gate_radius=1.0, spare_demonstrations=False, **params).fit(demo)
    return paper, gated


@pytest.fixture(scope="module")
def pair():
    return _spurious_pair()


@pytest.fixture(scope="module")
def lasa_gated():
    demos = accuracy.training_demos("GShape")
    return accuracy.fit_learner("Linear+RDS", demos), accuracy.fit_learner("Linear+RDS-gated", demos)


def test_smoothstep_is_a_c1_step():
    z = np.linspace(-0.5, 1.5, 2001)
    s = smoothstep(z)
    assert s[0] == 0 and s[-1] == 1 and np.all(np.diff(s) >= 0)
    slope = np.gradient(s, z)
    assert abs(slope[z.searchsorted(0.0)]) < 1e-2 and abs(slope[z.searchsorted(1.0) - 1]) < 1e-2


def test_paper_rds_has_a_spurious_equilibrium_the_variant_removes_inside_its_ball(pair):
    paper, gated = pair
    # The paper's Fig. 5: a stable spurious equilibrium near [0.6, 0.6] (0.85-0.95 from the goal).
    eq_paper = equilibria.find_equilibria(equilibria.clock_on_field(paper), np.zeros(2), 1.0, n_grid=7)
    stable = [e for e in eq_paper if e.stable and e.distance > 1e-6]
    assert stable and all(0.8 < e.distance < 1.0 for e in stable)
    eq_gated = equilibria.find_equilibria(equilibria.clock_on_field(gated), np.zeros(2), 1.0, n_grid=7)
    # Only the goal, which is now an equilibrium with the clock on (u_g(goal) = 0).
    assert len(eq_gated) == 1 and eq_gated[0].distance < 1e-6
    assert np.linalg.norm(gated.reshaping_input(np.zeros(2))) == 0.0
    assert np.linalg.norm(paper.reshaping_input(np.zeros(2))) > 0.5


@settings(max_examples=60, deadline=None)
@given(
    r=st.floats(0.01, 0.999),
    ang=st.floats(0, 2 * np.pi),
    s=st.floats(0.0, 1.0),
)
def test_inward_radial_speed_in_the_ball_for_every_clock_value(r, ang, s):
    # The module's argument: e·(f + s u_g) <= β a (a = e·f = -k ρ), so the field never vanishes there.
    _, gated = _GATED_FOR_PROPERTY
    x = r * np.array([np.cos(ang), np.sin(ang)])
    v = gated.reshaped_velocity(x, s)
    e = x / np.linalg.norm(x)
    assert e @ v <= gated.gate_inward * (-K * r) + 1e-9
    # ... and Theorem 1's premise: the gated input stays bounded by twice the paper's.
    assert np.linalg.norm(gated.reshaping_input(x)) <= 2 * np.linalg.norm(gated.ungated_input(x)) + 1e-12


_GATED_FOR_PROPERTY = _spurious_pair()


def test_gated_motion_from_the_spurious_case_does_not_stall(pair):
    paper, gated = pair
    start = np.array([2.0, 2.0])
    rp = paper.rollout(start, dt=0.005, tol=1e-3)
    rg = gated.rollout(start, dt=0.005, tol=1e-3)
    # the paper's detection of the spurious attractor (rds-gym reproduce spurious's instrument, not the
    # bench's stall measure): the velocity vanishes (< 0.01) away from the goal (> 0.05)
    stalls = lambda r: metrics.stall_intervals(r.t, r.x[0], r.xdot[0], np.zeros(2), 1e-2, 0.05)  # noqa: E731
    # The paper's RDS rests at about [0.65, 0.65] until t_f (Fig. 5); the gated one keeps moving in.
    (t0, t1, x_stall), *_ = stalls(rp)
    assert t1 >= paper.t_f - 0.05 and 0.8 < np.linalg.norm(x_stall) < 1.0
    assert stalls(rg) == []
    i_tf = int(np.searchsorted(rg.t, gated.t_f))
    assert np.linalg.norm(rg.x[0, i_tf]) < 0.8 * np.linalg.norm(rp.x[0, i_tf])
    assert rg.converged[0] and rp.converged[0]


def test_gate_leaves_u_alone_outside_its_blend_and_where_motion_heads_inward(lasa_gated):
    paper, gated = lasa_gated
    R = gated.gate_radius_
    far = np.array([[R * (1 + gated.gate_width) * 1.01, 0.0], [0.0, -3 * R]])
    np.testing.assert_array_equal(gated.reshaping_input(far), paper.reshaping_input(far))
    assert gated.gate_weight(np.array([0.5 * R, 0.0])) == 1.0
    # fitted on the same data with the same hyper-parameters: the GPs agree
    x = accuracy.training_demos("GShape")[0].pos
    np.testing.assert_allclose(gated.ungated_input(x), paper.reshaping_input(x), rtol=1e-10, atol=1e-10)


def test_spared_demonstrations_are_reproduced_exactly(lasa_gated):
    paper, gated = lasa_gated
    X = np.asarray(gated.gp_.X_train_)
    np.testing.assert_allclose(gated.reshaping_input(X), paper.reshaping_input(X), rtol=1e-12, atol=1e-12)
    assert (
        0 < gated.gate_radius_ <= gated.gate_lengths * np.sqrt(gated.gp_.get_params()["squared_length_scale"])
    )


def test_the_spurious_demonstration_is_spared_when_asked():
    # A demonstration that itself leaves the goal outward: sparing it keeps R from touching it.
    demo = synthetic.spurious_demonstration()
    params = {"signal_variance": 1.0, "squared_length_scale": 0.01, "noise_variance": 0.01, "t_f": 2.0}
    gated = GatedRDS(LinearDS(K, dim=2), gate_radius=1.0, **params).fit(demo)
    assert gated.gate_radius_ < np.linalg.norm(demo.pos[1]) / (1 + gated.gate_width) + 1e-12


def test_lasa_gated_has_no_spurious_equilibrium_inside_R(lasa_gated):
    paper, gated = lasa_gated
    R = gated.gate_radius_
    found = {
        name: [e for e in equilibria.find_equilibria(equilibria.clock_on_field(m), np.zeros(2), R, n_grid=9)
               if e.distance > 1e-6]
        for name, m in (("paper", paper), ("gated", gated))
    }  # fmt: skip
    eq_p, eq_g = found["paper"], found["gated"]
    assert any(e.stable for e in eq_p)  # GShape: a stable one about 10 mm from the goal (equilibria.md)
    assert eq_g == []


def test_theorem_1_gated_rds_converges_from_anywhere(lasa_gated):
    _, gated = lasa_gated
    rng = np.random.default_rng(3)
    starts = rng.uniform(-60, 60, size=(6, 2))
    roll = gated.rollout(starts, dt=0.01, tol=0.1)
    assert roll.converged.all()
    assert roll.t[-1] > gated.t_f  # ... after the clock switched u off, not only by the gate


def test_conformance_and_persistence():
    demos = accuracy.training_demos("Worm")
    method = catalogue.get_method("Linear+RDS-gated")
    make = lambda: method.build(2, np.zeros(2), **method.params(demos))  # noqa: E731
    gen = checks.check_learner(make, demos)
    assert isinstance(gen, GatedRDS)
    cfg, arrays = persistence.pack(gen)
    back = persistence.unpack(cfg, arrays)
    assert isinstance(back, GatedRDS) and back.get_params()["gate_lengths"] == gen.gate_lengths
    x = demos[1].pos
    np.testing.assert_allclose(
        back.reshaped_velocity(x, 1.0), gen.reshaped_velocity(x, 1.0), rtol=1e-9, atol=1e-9
    )


def test_method_entry_shares_linear_rds_settings():
    variant = dict(catalogue.get_method("Linear+RDS-gated").defaults)
    paper = dict(catalogue.get_method("Linear+RDS").defaults)
    for key in ("gate_radius", "gate_lengths", "gate_width", "gate_inward", "spare_demonstrations"):
        variant.pop(key)
    t_variant, t_paper = variant.pop("t_f"), paper.pop("t_f")
    assert variant == paper
    demos = accuracy.training_demos("Line")
    assert t_variant(demos) == t_paper(demos)


@pytest.mark.parametrize(
    "kwargs, exc",
    [
        ({"gate_radius": 0.0}, ValueError),
        ({"gate_radius": -1.0}, ValueError),
        ({"gate_lengths": float("nan")}, ValueError),
        ({"gate_width": 0.0}, ValueError),
        ({"gate_inward": 0.0}, ValueError),
        ({"gate_inward": 1.5}, ValueError),
        ({"gate_width": "0.5"}, TypeError),
        ({"spare_demonstrations": 1}, TypeError),
    ],
)
def test_bad_gate_settings_are_refused(kwargs, exc):
    with pytest.raises(exc):
        GatedRDS(LinearDS(K, dim=2), **kwargs)


def test_unfitted_gate_is_inert():
    g = GatedRDS(LinearDS(K, dim=2))
    assert g.gate_radius_ == 0.0
    np.testing.assert_array_equal(g.reshaping_input(np.ones((3, 2))), np.zeros((3, 2)))
    d = Demonstration(np.ones((3, 2)), np.zeros((3, 2)), np.arange(3.0))
    assert g.partial_fit(d).n_train >= 1
