"""The reward against the tracer and ten degenerate scripted policies (rds_gym.envs.tasks.probes).

The plans are checked for doing what their one-line descriptions say; the analysis (margins, Spearman,
disagreements) against independent computations; and the environment runs against bands around what
``rds-gym reward-probes`` measured (``results/reward/summary.md``): a few shapes in the default run,
every shape, every start, every probe and both gammas behind the slow marker.
"""

from __future__ import annotations

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import rds_gym  # noqa: F401  (registers the environments)
from rds_gym.bench import reward_probes as rp
from rds_gym.bench import reward_report
from rds_gym.cli import main
from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.envs import task_spec
from rds_gym.envs.tasks import aligned_reference
from rds_gym.envs.tasks.probes import (
    LAG,
    PROBES,
    STOP_FRACTION,
    TRACER,
    Plan,
    plan,
    probe_velocity,
)
from rds_gym.envs.tasks.scoring import reference_steps

DT = 0.025


def _demo(shape: str = "GShape", i: int = 0) -> Demonstration:
    return lasa.load(shape).demos[i]


def _plan(demo: Demonstration, n_steps: int = 700, max_speed: float = 100.0) -> Plan:
    return Plan(demo, DT, n_steps, demo.pos[0], np.zeros(demo.dim), max_speed)


def _arc(pos: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])


# -- the plans do what they say ---------------------------------------------------------------------
def test_every_probe_has_a_one_line_description_and_a_plan_of_the_right_shape():
    assert list(PROBES)[0] == TRACER and len(PROBES) == 11
    p = _plan(_demo())
    for name, probe in PROBES.items():
        assert probe.doc and "\n" not in probe.doc and len(probe.doc) < 300, name
        out = plan(name, p)
        assert out.shape == (701, 2) and np.all(np.isfinite(out)), name
    with pytest.raises(ValueError, match="unknown probe"):
        plan("teleport", p)


def test_a_plan_refuses_bad_input():
    d = _demo()
    with pytest.raises(ValueError, match="start"):
        Plan(d, DT, 10, np.zeros(3), np.zeros(2), 1.0)
    with pytest.raises(ValueError, match="control_dt"):
        Plan(d, 0.0, 10, np.zeros(2), np.zeros(2), 1.0)
    with pytest.raises(ValueError, match="n_steps"):
        Plan(d, DT, 0, np.zeros(2), np.zeros(2), 1.0)


def test_trace_is_the_time_aligned_demonstration():
    d = _demo("Snake", 5)
    np.testing.assert_allclose(plan("trace", _plan(d)), aligned_reference(d, DT, 700), atol=1e-12)


def test_timing_probes_are_the_demonstration_retimed():
    d = _demo("Worm", 2)
    p = _plan(d)
    t = p.times
    ref = aligned_reference(d, DT / 2, 1400)  # r at half-steps
    np.testing.assert_allclose(plan("slow-0.5x", p), ref[: len(t)], atol=1e-9)  # r(t / 2)
    np.testing.assert_allclose(plan("fast-2x-wait", p), aligned_reference(d, 2 * DT, 700), atol=1e-9)
    lag = plan("lag-0.5s", p)
    n_lag = round(LAG / DT)
    np.testing.assert_allclose(lag[:n_lag], np.repeat(d.pos[:1], n_lag, axis=0))
    np.testing.assert_allclose(lag[n_lag:], aligned_reference(d, DT, 700)[: 701 - n_lag], atol=1e-9)
    # 2x reaches the goal at half the duration and waits there; 0.5x only at twice it
    n_ref = reference_steps(d, DT)
    assert np.linalg.norm(plan("fast-2x-wait", p)[n_ref // 2 + 1]) < 1e-9
    assert np.linalg.norm(plan("slow-0.5x", p)[n_ref]) > 1.0


def test_lines_hover_and_stop():
    d = _demo("Zshape", 3)
    p = _plan(d)
    n_ref = reference_steps(d, DT)
    hover = plan("hover", p)
    assert np.all(hover == d.pos[0])
    timed = plan("timed-line", p)
    np.testing.assert_allclose(timed[n_ref:], 0.0, atol=1e-12)
    steps = np.linalg.norm(np.diff(timed[: n_ref + 1], axis=0), axis=1)
    np.testing.assert_allclose(steps, steps[0])  # constant speed
    dash = plan("dash", p)
    v = np.abs(np.diff(dash, axis=0)) / DT
    assert v.max() <= 100.0 + 1e-9 and v.max() > 95.0  # full speed on the slowest axis
    assert np.linalg.norm(dash[-1]) < 1e-12
    htl = plan("hover-then-line", p)
    n_hover = round(0.5 * n_ref)
    assert np.all(htl[: n_hover + 1] == d.pos[0]) and np.linalg.norm(htl[n_ref]) < 1e-12
    assert np.linalg.norm(htl[n_hover + 1] - d.pos[0]) > 0
    stop = plan("stop-90", p)
    arc = _arc(d.pos)
    # it stops where 90 % of the path length is covered, short of the goal
    covered = _arc(stop)[-1]
    assert covered == pytest.approx(STOP_FRACTION * arc[-1], rel=2e-3)
    assert np.linalg.norm(stop[-1]) > 1.0 and np.all(stop[-50:] == stop[-1])


def test_constant_speed_keeps_the_path_and_the_duration():
    d = _demo("Leaf_2", 1)
    p = _plan(d)
    out = plan("constant-speed", p)
    n_ref = reference_steps(d, DT)
    speeds = np.linalg.norm(np.diff(out[: n_ref - 1], axis=0), axis=1)
    assert speeds.std() / speeds.mean() < 0.05  # the same arc length per step (sharp corners aside)
    np.testing.assert_allclose(out[n_ref:], 0.0, atol=1e-9)
    # on the demonstrated path: every point is within a sample spacing of it
    gaps = np.min(np.linalg.norm(out[:, None, :] - d.pos[None, :, :], axis=2), axis=1)
    assert gaps.max() < np.linalg.norm(np.diff(d.pos, axis=0), axis=1).max()


def test_corner_cut_rounds_corners_and_keeps_timing():
    d = _demo("heee", 0)
    p = _plan(d)
    cut, ref = plan("corner-cut-1s", p), plan("trace", p)
    off = np.linalg.norm(cut - ref, axis=1)
    assert off.max() > 2.0  # it leaves the path ...
    n_ref = reference_steps(d, DT)
    np.testing.assert_allclose(cut[n_ref + round(0.5 / DT) :], 0.0, atol=1e-9)  # ... and ends at the goal


def test_probe_velocity_is_feed_forward_plus_feedback_and_one_step_tracking_at_gain_one_over_dt():
    targets = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 3.0]])
    x = np.array([0.5, -0.5])
    np.testing.assert_allclose(probe_velocity(targets, 0, x, DT, gain=2.0), [40 - 1.0, 80 + 1.0])
    np.testing.assert_allclose(probe_velocity(targets, 1, x, DT, gain=1 / DT), (targets[2] - x) / DT)
    np.testing.assert_allclose(probe_velocity(targets, 5, x, DT, gain=2.0), 2.0 * (targets[2] - x))


# -- the analysis -----------------------------------------------------------------------------------
def test_spearman_matches_scipy_with_ties():
    rng = np.random.default_rng(0)
    for _ in range(20):
        a = rng.integers(0, 5, size=11).astype(float)
        b = rng.normal(size=11)
        assert rp.spearman(a, b) == pytest.approx(stats.spearmanr(a, b).statistic, abs=1e-12)
    assert math.isnan(rp.spearman([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match="equal-length"):
        rp.spearman([1.0, 2.0], [1.0])


def _rec(probe: str, ret: float, sea: float) -> rp.Episode:
    return {"shape": "S", "demo": 0, "probe": probe, "return_g1": ret, "return_g0.99": ret, "sea": sea}


def test_margins_and_disagreements():
    group = [_rec(TRACER, 10.0, 100.0), _rec("a", 9.0, 90.0), _rec("b", 8.0, 300.0), _rec("c", 8.4, 105.0)]
    assert rp.margins(group, 1.0) == (1.0, "a")
    pairs = {(a["probe"], b["probe"]) for a, b in rp.disagreements(group, 1.0)}
    # trace beats a (larger SEA by 11 %, return by 1); a beats c? no: a's SEA is smaller. b loses to all.
    assert pairs == {(TRACER, "a")}
    with pytest.raises(ValueError, match="one 'trace' episode"):
        rp.margins(group[1:], 1.0)


# -- the environment, against what was measured --------------------------------------------------------
RESULTS = Path(__file__).resolve().parents[1] / "results" / "reward"
FAST_SHAPES = ("GShape", "Snake", "Zshape")
"""The default run's shapes (each from its :func:`rp.fast_demo` start): GShape and Snake, where the
thinnest margins were found by hand, and Zshape, the fastest demonstrations."""


def _committed(shape: str, demo: int) -> list[rp.Episode]:
    rows = [r for r in rp.read_csv(RESULTS / "probes.csv") if r["shape"] == shape and r["demo"] == demo]
    assert rows, f"results/reward/probes.csv has no {shape} start {demo}: rerun rds-gym reward-probes"
    return rows


def _group(env_id: str, demo: int, **kwargs: object) -> list[rp.Episode]:
    env = gym.make(env_id, **kwargs)
    try:
        return rp.run_group(env, demo)
    finally:
        env.close()


def _check_against(group: list[rp.Episode], committed: list[rp.Episode], label: str) -> None:
    """Same probes as committed; every return and SEA within a band of the committed one; tracing wins
    at both gammas by a margin within a band of the committed margin."""
    by_probe = {r["probe"]: r for r in committed}
    assert [r["probe"] for r in group] == list(by_probe), label
    for r in group:
        c = by_probe[r["probe"]]
        assert r["success"] == c["success"], (label, r["probe"])
        assert r["sea"] == pytest.approx(c["sea"], rel=0.05), (label, r["probe"])
        for g in rp.GAMMAS:
            k = f"return_{rp.gamma_key(g)}"
            assert r[k] == pytest.approx(c[k], rel=0.05, abs=0.05), (label, r["probe"], g)
    for g in rp.GAMMAS:
        margin, _ = rp.margins(group, g)
        expected, _ = rp.margins(committed, g)
        assert margin > 0, (label, g, margin)
        assert margin == pytest.approx(expected, rel=0.25, abs=0.02), (label, g)


@pytest.mark.parametrize("shape", FAST_SHAPES)
def test_tracing_beats_every_probe_by_the_measured_margin(shape):
    demo = rp.fast_demo(shape)
    _check_against(_group(rp.LASA, demo, shape=shape), _committed(shape, demo), f"{shape}/{demo}")


@pytest.mark.slow
@pytest.mark.parametrize("shape", lasa.SINGLE_NAMES)
def test_tracing_beats_every_probe_from_every_start(shape):
    env = gym.make(rp.LASA, shape=shape)
    try:
        for demo in range(rp.N_STARTS):
            _check_against(rp.run_group(env, demo), _committed(shape, demo), f"{shape}/{demo}")
    finally:
        env.close()


@pytest.mark.slow
def test_joint_reshape_tracing_beats_every_probe_but_stop_90_only_by_a_hair():
    """On every JointReshape start, as committed. Stop-90 ends 0.16 rad short of the goal, inside the
    0.27 rad goal tolerance, so it succeeds when the tracer does and the reward barely tells them apart
    (tracing ahead by < 1e-3); every other probe trails by > 2. Regenerate results/reward with
    JointReshape (rds-gym reward-probes) whenever the task changes."""
    env = gym.make(rp.JOINT)
    try:
        for demo in range(len(task_spec(env).references)):
            group = rp.run_group(env, demo)
            _check_against(group, _committed("JointReshape", demo), f"JointReshape/{demo}")
            by = {r["probe"]: r for r in group}
            assert by["stop-90"]["success"] and 0.1 < by["stop-90"]["final_distance"] < 0.27
            for g in rp.GAMMAS:
                k = f"return_{rp.gamma_key(g)}"
                assert 0 < by[TRACER][k] - by["stop-90"][k] < 1e-3
                others = [r[k] for r in group if r["probe"] not in (TRACER, "stop-90")]
                assert by[TRACER][k] - max(others) > 2.0
    finally:
        env.close()


def test_the_committed_summary_is_what_the_committed_episodes_give():
    text = (RESULTS / "summary.md").read_text()
    command = text.split("Command: `", 1)[1].split("`", 1)[0]
    assert command == "rds-gym reward-probes --out results/reward"
    assert reward_report.summary_text(rp.read_csv(RESULTS / "probes.csv"), command) == text


def test_the_command_writes_csv_summary_and_figure(tmp_path):
    out = tmp_path / "reward"
    args = ["--shapes", "Zshape", "--starts", "one", "--no-joint"]
    assert main(["reward-probes", "--out", str(out), *args]) == 0
    rows = rp.read_csv(out / "probes.csv")
    assert [r["probe"] for r in rows] == list(PROBES)
    assert {r["demo"] for r in rows} == {rp.fast_demo("Zshape")}
    text = (out / "summary.md").read_text()
    assert f"`rds-gym reward-probes --out {out} {' '.join(args)}`" in text
    assert (out / "probes.png").stat().st_size > 10_000
    (out / "summary.md").unlink()
    assert main(["reward-probes", "--out", str(out), "--summary-only", *args]) == 0
    assert (out / "summary.md").read_text() == text
