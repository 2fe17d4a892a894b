"""The reward defines the task: tracing the demonstration beats a straight dash to the goal.

Scripted policies run in the environment itself (so the PyBullet arm's lag behind its set-point is
included): a tracker of the episode's reference, and two straight lines to the goal, one at full
speed and one timed to arrive when the reference ends. On every LASA shape, from several starts,
tracing must earn more, undiscounted and at gamma = 0.99; the same on JointReshape. The full sweep
(all 7 starts of every LASA name) is marked slow; the default run checks one start per name, a
different one from name to name (:func:`_fast_demo`), so that every start is checked on some shape.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import rds_gym  # noqa: F401  (registers the environments)
from rds_gym import metrics
from rds_gym.data import lasa
from rds_gym.envs import make, task_spec
from rds_gym.envs.tasks import aligned_reference

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"
GAMMAS = (1.0, 0.99)
GAIN = 3.0
"""Feedback gain (1/s) of the scripted trackers on the observed position."""


def _returns(rewards: list[float]) -> dict[float, float]:
    r = np.asarray(rewards)
    return {g: float(np.sum(r * g ** np.arange(len(r)))) for g in GAMMAS}


def _track(env: gym.Env, demo: int, targets_of) -> tuple[dict[float, float], dict]:
    """Run one episode following ``targets_of(x0)`` (``(max_steps + 1, d)`` positions): feed-forward
    of the target's velocity plus ``GAIN`` times the observed error. Returns the returns and the last info."""
    spec = task_spec(env)
    obs, _ = env.reset(seed=0, options={"demo": demo})
    x = spec.position(obs)
    target = targets_of(x)
    rewards: list[float] = []
    info: dict = {}
    for k in range(spec.max_steps):
        v = (target[k + 1] - target[k]) / spec.control_dt + GAIN * (target[k] - x)
        obs, r, terminated, truncated, info = env.step(spec.action(v))
        rewards.append(float(r))
        x = spec.position(obs)
        if terminated or truncated:
            break
    return _returns(rewards), info


def _reference_targets(env: gym.Env, demo: int):
    spec = task_spec(env)
    ref = aligned_reference(spec.references[demo], spec.control_dt, spec.max_steps)
    ref[spec.reference_steps(demo) :] = spec.goal  # after the reference: the goal itself
    return lambda x0: ref


def _line_targets(env: gym.Env, demo: int, n_steps: int | None):
    """A straight line from the start to the goal in ``n_steps`` (``None``: at full speed per axis)."""
    spec = task_spec(env)

    def targets(x0: np.ndarray) -> np.ndarray:
        n = n_steps
        if n is None:
            n = max(1, int(np.ceil(np.max(np.abs(spec.goal - x0)) / (spec.max_speed * spec.control_dt))))
        s = np.minimum(np.arange(spec.max_steps + 1) / n, 1.0)[:, None]
        return x0 + s * (spec.goal - x0)

    return targets


def _compare(env: gym.Env, demo: int) -> dict[str, tuple[dict[float, float], dict]]:
    spec = task_spec(env)
    return {
        "trace": _track(env, demo, _reference_targets(env, demo)),
        "dash": _track(env, demo, _line_targets(env, demo, None)),
        "timed line": _track(env, demo, _line_targets(env, demo, spec.reference_steps(demo))),
    }


def _check_tracing_wins(env: gym.Env, demos: tuple[int, ...], label: str) -> None:
    for demo in demos:
        out = _compare(env, demo)
        trace, trace_end = out["trace"]
        assert trace_end["is_success"], f"{label} demo {demo}: the tracker did not succeed"
        for name in ("dash", "timed line"):
            other, other_end = out[name]
            assert other_end["is_success"], f"{label} demo {demo}: the {name} did not reach the goal"
            for g in GAMMAS:
                assert trace[g] > other[g], (
                    f"{label} demo {demo}, gamma {g}: tracing {trace[g]:.3f} <= {name} {other[g]:.3f}"
                )


N_STARTS = 7
"""Demonstrations (starts) per LASA name."""


def _fast_demo(shape: str) -> int:
    """The one start the default run checks on ``shape``: the name's index in ``lasa.NAMES`` modulo 7
    (consecutive names, consecutive starts: every start is checked, on 4 or 5 names)."""
    return lasa.NAMES.index(shape) % N_STARTS


def test_the_default_run_checks_every_start_on_some_shape():
    assert {_fast_demo(s) for s in lasa.NAMES} == set(range(N_STARTS))
    assert all(len(lasa.load(s).demos) == N_STARTS for s in (lasa.NAMES[0], lasa.NAMES[-1]))


@pytest.mark.parametrize("shape", lasa.NAMES)
def test_tracing_the_demonstration_beats_a_straight_line_to_the_goal(shape):
    env = gym.make(LASA, shape=shape)
    try:
        _check_tracing_wins(env, (_fast_demo(shape),), shape)
    finally:
        env.close()


@pytest.mark.slow
@pytest.mark.parametrize("shape", lasa.NAMES)
def test_tracing_beats_a_straight_line_from_every_start(shape):
    env = gym.make(LASA, shape=shape)
    try:
        _check_tracing_wins(env, tuple(range(N_STARTS)), shape)
    finally:
        env.close()


def test_joint_reshape_tracing_beats_a_straight_line():
    env = gym.make(JOINT)
    try:
        _check_tracing_wins(env, (0,), "JointReshape")
    finally:
        env.close()


@pytest.mark.parametrize("env_id", [LASA, JOINT])
def test_an_episode_pays_for_the_whole_reference(env_id):
    """A dash reaches the goal early but the episode runs on to the end of the reference; its summed
    area rewards are minus the aligned SEA of its path against the whole reference."""
    env = gym.make(env_id, **({"shape": "Sshape"} if env_id == LASA else {}))
    try:
        spec = task_spec(env)
        n_ref = spec.reference_steps(0)
        (_, end) = _track(env, 0, _line_targets(env, 0, None))
        first_in = np.nonzero(np.linalg.norm(end["path"] - spec.goal, axis=1) <= spec.goal_tolerance)[0][0]
        assert first_in < n_ref  # it was at the goal well before the reference ended ...
        assert end["is_success"] and len(end["path"]) - 1 == n_ref  # ... and succeeds when it ends
        whole = aligned_reference(spec.references[0], spec.control_dt, n_ref)
        np.testing.assert_array_equal(end["reference"], whole)
        np.testing.assert_array_equal(end["reference"][-1], spec.references[0].pos[-1])
    finally:
        env.close()


def test_lingering_after_the_reference_costs_per_second():
    env = make(LASA, shape="Sshape", max_steps=600)
    try:
        spec = task_spec(env)
        n_ref = spec.reference_steps(0)
        env.reset(seed=0, options={"demo": 0})
        c = spec.reward
        for k in range(1, spec.max_steps + 1):
            _, r, terminated, truncated, info = env.step(np.zeros(2, np.float32))
            expected = -info["area"] / c.area_scale
            if k >= n_ref:
                expected -= c.distance_penalty * info["distance_to_goal"] * spec.control_dt
            assert r == pytest.approx(expected, rel=1e-12, abs=1e-12)
            assert not terminated and truncated == (k == spec.max_steps)
        # standing still, the arm is charged the area the reference sweeps around it
        sea = metrics.swept_error_area(info["path"], info["reference"], resample=None)
        assert sea > 100.0
    finally:
        env.close()
