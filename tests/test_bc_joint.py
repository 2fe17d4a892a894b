"""Behaviour cloning from demonstrations (``bc``) on both environments.

LasaDraw's pairs are pinned bit for bit (hashes computed on the code before ``bc`` was opened to
JointReshape). JointReshape's pairs are checked against the environment itself: the observation the
pairs hold is the one the environment shows an arm driven by the same teacher along the same
demonstration (position within the arm's tracking error, the phase exactly, the whole observation as
:func:`~rds_gym.agents.bc_demos.demo_observation` builds it at the arm's own state), inside the
environment's observation space; the noise is the section's scaled by the task's top speed; the
agent trains, acts in the environment, and the teaching learner updates from a real teaching episode.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rds_gym  # noqa: F401
from rds_gym.agents import bc_demos
from rds_gym.agents.bc import teacher_action
from rds_gym.agents.learned import LearnedAgent
from rds_gym.agents.training import plain_env, train
from rds_gym.agents.variant import get_variant
from rds_gym.envs import task_spec
from rds_gym.envs.tasks.scoring import aligned_reference

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"


def _digest(obs: np.ndarray, acts: np.ndarray) -> str:
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(obs).tobytes())
    h.update(np.ascontiguousarray(acts).tobytes())
    return h.hexdigest()


def _bc_section(env_id: str) -> dict:
    v = get_variant("bc")
    return dict(v.plan(v.load_config(env_id)).sections["bc"])


# -- LasaDraw: unchanged, bit for bit -----------------------------------------------------------------
def test_lasa_pairs_are_bit_for_bit_those_before_joint_reshape() -> None:
    """Digests computed with the LasaDraw-only implementation (same machine, numpy's PCG64)."""
    cfg = get_variant("bc").load_config(LASA)
    section = _bc_section(LASA)
    kwargs = {**cfg["env_kwargs"], "shape": "Sshape"}
    obs, acts = bc_demos.demonstration_pairs(LASA, kwargs, section, 0)
    assert obs.shape == (6012, 13) and obs.dtype == acts.dtype == np.float32
    assert _digest(obs, acts) == "989e3f4585233bea4eac137bf31a2c01dff49c511bd27753dbc59e31a1514dcf"
    base = {**bc_demos.BC_DEMO_DEFAULTS, "noisy_copies": 1}
    obs, acts = bc_demos.demonstration_pairs(LASA, {"shape": "Sshape"}, base, 3)
    assert _digest(obs, acts) == "29d95061d8d0f77346c4ac8821ba58740db34bd77447637d4b3c4c8670c9c927"
    extra = task_spec(LASA, shape="Sshape").demonstrations[5]
    obs, acts = bc_demos.demonstration_pairs(LASA, kwargs, {**section, "noisy_copies": 1}, 1, extra=extra)
    assert _digest(obs, acts) == "30882b2de4ec77878b3d997f4e8854781c182dcfa6e0bb74daa35059033c78a6"


# -- the noise's units ----------------------------------------------------------------------------------
def test_noise_is_the_sections_on_lasa_and_scaled_by_the_top_speed_elsewhere() -> None:
    section = _bc_section(LASA)
    lasa = task_spec(LASA, shape="Sshape")
    assert bc_demos.task_noise(lasa, section) == (section["position_noise"], section["velocity_noise"])
    joint = task_spec(JOINT)
    assert joint.max_speed == 2.0 and bc_demos.NOISE_MAX_SPEED == 100.0
    pos, vel = bc_demos.task_noise(joint, {"position_noise": 1.0, "velocity_noise": 20.0})
    assert pos == pytest.approx(0.02) and vel == pytest.approx(0.4)  # DART's 0.2 of 2 rad/s
    fast = task_spec(LASA, shape="Sshape", max_speed=200.0)
    assert bc_demos.task_noise(fast, {"position_noise": 1.0, "velocity_noise": 20.0}) == (2.0, 40.0)
    for key in ("position_noise", "velocity_noise"):
        with pytest.raises(ValueError, match=key):
            bc_demos.task_noise(joint, {**section, key: -1.0})


def test_joint_noisy_copies_spread_by_the_scaled_noise() -> None:
    """The perturbation of a noisy copy's position is the scaled position noise (0.02 rad per mm)."""
    section = {**bc_demos.BC_DEMO_DEFAULTS, "noisy_copies": 4}
    spec = task_spec(JOINT)
    obs, _ = bc_demos.demonstration_pairs(JOINT, {}, section, 0)
    demo = spec.demonstrations[0]
    n = int(np.ceil((demo.duration + section["tail_s"]) / spec.control_dt)) + 1
    track = aligned_reference(demo, spec.control_dt, n - 1)
    deviation = obs[n : 5 * n, :7] - np.tile(track, (4, 1))  # demo 0's four noisy copies
    assert np.std(deviation) == pytest.approx(0.02, rel=0.1)


# -- JointReshape: what the environment observes ----------------------------------------------------------
@pytest.mark.parametrize("offsets", [None, (0, 5, 20)])
def test_joint_pairs_are_what_the_env_shows_an_arm_on_the_demonstration(
    offsets: tuple[int, ...] | None,
) -> None:
    kwargs = {} if offsets is None else {"reference_offsets": list(offsets)}
    section = {**bc_demos.BC_DEMO_DEFAULTS, "noisy_copies": 0}
    pairs, actions = bc_demos.demonstration_pairs(JOINT, kwargs, section, 0)
    env = gym.make(JOINT, **kwargs)
    try:
        spec = task_spec(env)
        space = env.observation_space
        assert pairs.shape[1:] == space.shape and actions.shape[1:] == env.action_space.shape
        assert np.all(pairs >= space.low) and np.all(pairs <= space.high)
        demo_index = 1
        demo = spec.demonstrations[demo_index]
        n = int(np.ceil((demo.duration + section["tail_s"]) / spec.control_dt)) + 1
        rows = pairs[demo_index * n : (demo_index + 1) * n]  # training demos 0, 1, 2 in order, n steps each
        phase = (np.arange(n) * spec.control_dt / demo.duration).astype(np.float32)
        np.testing.assert_array_equal(rows[:, spec.phase_index], phase)
        obs, _ = env.reset(seed=0, options={"demo": demo_index})
        steps = 0
        for k in range(n):
            np.testing.assert_allclose(spec.position(obs), rows[k, spec.position_slice], atol=0.05)  # rad
            assert obs[spec.phase_index] == rows[k, spec.phase_index]
            built = bc_demos.demo_observation(spec, demo_index, k, spec.position(obs), spec.velocity(obs))
            np.testing.assert_allclose(np.clip(built, space.low, space.high), obs, atol=1e-5)
            if offsets is not None:  # the reference points ahead: the demonstration's own
                ahead = spec.reference_slice
                np.testing.assert_allclose(obs[ahead], rows[k, ahead], atol=0.05)
            a = teacher_action(demo, k * spec.control_dt, spec.position(obs), spec, section["tracking_gain"])
            obs, _, terminated, truncated, _ = env.step(a.astype(np.float32))
            steps += 1
            if terminated or truncated:
                break
        assert steps >= spec.reference_steps(demo_index)  # the arm followed the whole demonstration
    finally:
        env.close()


def test_bc_trains_on_joint_reshape_and_acts_in_the_env(tmp_path: Path) -> None:
    cfg = {"bc": {"epochs": 2, "noisy_copies": 1}}
    result = train("bc", JOINT, None, 1, 0, tmp_path / "bc", config=cfg, eval_starts="none")
    assert result.env_steps == 0
    agent = LearnedAgent.load(result.path)
    assert (agent.env_id, agent.variant) == (JOINT, "bc") and agent.meta["bc"]["pairs"] > 0
    env = plain_env(JOINT, None, agent.observation_kwargs)
    try:
        obs, _ = env.reset(seed=0, options={"demo": 0})
        assert agent.n_obs == obs.shape[0] == 15
        first = task_spec(env).position(obs)
        for _ in range(20):
            action, _ = agent.predict(obs[None], deterministic=True)
            assert action.shape == (1, 7) and np.all(np.abs(action) <= 1.0)
            obs, *_ = env.step(action[0])
        assert np.linalg.norm(task_spec(env).position(obs) - first) > 0.01  # it moved the arm
    finally:
        env.close()


def test_the_bc_learner_updates_from_a_joint_teaching_episode() -> None:
    from rds_gym.teach.learners import make_learner
    from rds_gym.teach.teacher import teach_episode

    learner = make_learner("bc", JOINT, None, 0, config={"bc": {"epochs": 2}})
    size = learner.dataset_size()
    agent = learner.policy()
    env = gym.make(JOINT, **learner.env_kwargs())
    try:
        spec = task_spec(env)
        ep = teach_episode(env, agent, 3, seed=0)  # a held-out start, a barely fitted policy
    finally:
        env.close()
    segments, pairs = ep.segments(spec), ep.pairs()
    assert ep.interventions >= 1 and len(segments) == len(pairs) >= 1
    assert all(o.shape[1] == 15 and a.shape[1] == 7 for o, a in pairs)
    rec = learner.update(segments, pairs, transitions=ep.transitions)
    offered = sum(len(o) for o, _ in pairs)
    assert rec.means == "hg-dagger" and rec.points_kept == offered
    assert rec.dataset_size == size + offered and learner.policy() is not agent
    np.testing.assert_array_equal(learner.obs[size:], np.concatenate([o for o, _ in pairs]))
