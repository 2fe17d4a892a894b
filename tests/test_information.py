"""What agents observe: the skill track's rule that no observation carries the scored demonstration.

The independent truth is the counterfactual: at a held-out start, replacing the held-out
demonstration by another curve (same start point, another path and duration) must change no agent's
observations or actions, only the score. An agent that does observe it (the scripted tracker, the
ceiling) must change — the test would catch a leak.
"""

from __future__ import annotations

import numpy as np
import pytest

import rds_gym  # noqa: F401
from rds_gym.agents.references import TrackerAgent, ZeroAgent, base_ds_agent
from rds_gym.bench.evaluate import env_kwargs
from rds_gym.bench.protocol import (
    SKILL_TEST_SHAPES,
    InformationError,
    check_information,
    skill_test_shapes,
)
from rds_gym.data import Demonstration
from rds_gym.envs import make, observed_information, task_spec
from rds_gym.protocol import TRAIN_DEMOS

HELD_OUT = 4
SHAPE = "Sshape"


class _Follower:
    """A learned-agent stand-in: follows whatever reference its observation carries (5 steps ahead)."""

    def __init__(self, spec, source: str = "training") -> None:
        self.spec = spec
        self.observation_kwargs = {"reference_offsets": [5], "reference_source": source, "demos": [0, 1, 2]}

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        d = self.spec.dim
        a = obs[2 * d + 1 : 3 * d + 1] / (5 * self.spec.control_dt * self.spec.max_speed)
        return np.clip(a + 0.01 * obs[2 * d], -1, 1).astype(np.float32), None  # uses the phase too


def _other_curve(demo: Demonstration) -> Demonstration:
    """Another path from the same start: half as large about the start, turned by 90°, 30 % slower."""
    turn = np.array([[0.0, -1.0], [1.0, 0.0]])
    pos = demo.pos[0] + 0.5 * (demo.pos - demo.pos[0]) @ turn.T
    return Demonstration(pos, 0.5 * demo.vel @ turn.T / 1.3, demo.t[0] + 1.3 * (demo.t - demo.t[0]))


def _episode(agent, swap: bool, steps: int = 120):
    env = make("rds_gym/LasaDraw-v0", **env_kwargs(agent, SHAPE, TRAIN_DEMOS), max_steps=steps)
    try:
        task = env.unwrapped.task
        if swap:
            refs = list(task.references)
            refs[HELD_OUT] = _other_curve(refs[HELD_OUT])
            task.references = tuple(refs)
        obs, _ = env.reset(seed=3, options={"demo": HELD_OUT})
        observations, actions, state = [obs], [], None
        info = {}
        for k in range(steps):
            action, state = agent.predict(obs, state, np.array([k == 0]), deterministic=True)
            actions.append(action)
            obs, _, terminated, truncated, info = env.step(action)
            observations.append(obs)
            if terminated or truncated:
                break
        return np.array(observations), np.array(actions), info.get("sea")
    finally:
        env.close()


@pytest.fixture(scope="module")
def spec():
    env = make("rds_gym/LasaDraw-v0", shape=SHAPE)
    try:
        return task_spec(env)
    finally:
        env.close()


def _agents(spec):
    from rds_gym.agents.ds_agent import DSAgent

    return {
        "zero": ZeroAgent(spec),
        "base-ds": base_ds_agent(spec),
        "Linear+RDS": DSAgent.from_spec(spec, "Linear+RDS"),
        "follower": _Follower(spec),
    }


def test_replacing_the_held_out_demonstration_changes_only_the_score(spec) -> None:
    for name, agent in _agents(spec).items():
        obs_a, act_a, sea_a = _episode(agent, swap=False)
        obs_b, act_b, sea_b = _episode(agent, swap=True)
        assert np.array_equal(obs_a, obs_b), name
        assert np.array_equal(act_a, act_b), name
        assert sea_a != pytest.approx(sea_b, rel=1e-3), name  # the score does see the swap


def test_an_agent_observing_the_scored_demonstration_is_caught(spec) -> None:
    for agent in (TrackerAgent(spec), _Follower(spec, source="scored")):
        obs_a, act_a, _ = _episode(agent, swap=False)
        obs_b, act_b, _ = _episode(agent, swap=True)
        assert not np.array_equal(obs_a, obs_b)
        assert not np.array_equal(act_a, act_b)


def test_the_guide_is_the_nearest_training_demonstration(spec) -> None:
    env = make("rds_gym/LasaDraw-v0", shape=SHAPE, demos=[0, 1, 2], reference_offsets=[0])
    try:
        task = env.unwrapped.task
        for demo in range(7):
            env.reset(seed=0, options={"demo": demo})
            d = np.linalg.norm(task.starts[:3] - task.score.path[0], axis=1)
            assert task.guide == int(np.argmin(d))
            assert task.guide in TRAIN_DEMOS
    finally:
        env.close()


def test_observed_information_and_the_skill_track_check(spec) -> None:
    assert observed_information({}, TRAIN_DEMOS) == ("state", "goal", "time")
    assert observed_information({"reference_offsets": [5]}, TRAIN_DEMOS)[-1] == "training reference"
    assert observed_information({"reference_offsets": [5], "demos": [0, 1, 2, 4]}, TRAIN_DEMOS)[-1] == (
        "scored reference"
    )
    assert observed_information({"reference_source": "scored"}, TRAIN_DEMOS)[-1] == "scored reference"
    with pytest.raises(InformationError, match="scored demonstration"):
        check_information(_Follower(spec, source="scored"), "skill", TRAIN_DEMOS)
    assert check_information(_Follower(spec, source="scored"), None, TRAIN_DEMOS)[-1] == "scored reference"
    assert check_information(TrackerAgent(spec), "skill", TRAIN_DEMOS)[-1] == "scored reference"  # ceiling
    assert check_information(_Follower(spec), "skill", TRAIN_DEMOS)[-1] == "training reference"


def test_skill_test_shapes_follow_their_rule() -> None:
    assert skill_test_shapes() == SKILL_TEST_SHAPES


def test_reference_agents_act_in_the_action_space(spec) -> None:
    obs = np.zeros(2 * spec.dim + 1, dtype=np.float32)
    assert np.array_equal(ZeroAgent(spec).predict(obs)[0], np.zeros(spec.dim, dtype=np.float32))
    tracker_obs = np.concatenate([obs, [1e6, -1e6]]).astype(np.float32)
    assert np.array_equal(TrackerAgent(spec).predict(tracker_obs)[0], np.array([1, -1], dtype=np.float32))
    with pytest.raises(ValueError, match="observation must have shape"):
        ZeroAgent(spec).predict(np.zeros(3))
    with pytest.raises(ValueError, match="finite|NaN"):
        TrackerAgent(spec).predict(np.full(2 * spec.dim + 1 + spec.dim, np.nan))


def test_score_refuses_an_agent_that_observes_the_scored_demonstration(spec) -> None:
    from rds_gym.bench import score_agent

    with pytest.raises(InformationError, match="scored demonstration"):
        score_agent(_Follower(spec, source="scored"), shape=SHAPE)
    with pytest.raises(ValueError, match="needs the agent's shape"):
        score_agent(ZeroAgent(spec))
    with pytest.raises(TypeError, match="no predict"):
        score_agent(object(), shape=SHAPE)


def test_score_places_the_base_system_at_zero_in_joint_space() -> None:
    """The base system scored as a user's agent lands at 0, by construction (up to the spread of its
    starts about the per-shape floor): a real evaluation end to end (the two reference agents' runs and
    the agent's) on JointReshape, the fast task."""
    from rds_gym.bench import score_agent

    env = make("rds_gym/JointReshape-v0")
    try:
        joint = task_spec(env)
    finally:
        env.close()
    report = score_agent(base_ds_agent(joint), env_id="rds_gym/JointReshape-v0", name="mine")
    assert [r["split"] for r in report.rows] == ["seen", "held-out"]
    # the floor is per shape and the seven starts' SEAs scatter about it (measured |median| < 0.001,
    # intervals about ±0.01): the base system lands at 0, inside every interval
    assert all(abs(r["median"]) < 0.005 and r["median_low"] < 0 < r["median_high"] for r in report.rows)
    assert report.rows[0]["observes"] == "state+goal+time"
    assert "| seen |" in report.markdown()


@pytest.mark.slow
def test_score_on_a_lasa_shape_every_split(spec) -> None:
    from rds_gym.bench import score_agent

    report = score_agent(base_ds_agent(spec), shape=SHAPE, name="mine", quick=True)
    assert [r["split"] for r in report.rows] == ["seen", "held-out", "offset"]
    # rliable's median is over shapes of each shape's mean over runs: with one shape, the seen split's
    # value is the mean of its 3 normalised episodes, computed here by hand from the reference runs
    sea = {
        a: [e["sea"] for e in report.episodes if e["agent"] == a and _is_seen(e)]
        for a in ("mine", "base-ds", "tracker")
    }
    assert sea["mine"] == sea["base-ds"]  # the same system, the same episodes
    floor, top = float(np.median(sea["base-ds"])), float(np.median(sea["tracker"]))
    by_hand = float(np.mean([(floor - x) / (floor - top) for x in sea["mine"]]))
    assert report.rows[0]["median"] == pytest.approx(by_hand, rel=1e-9)
    assert abs(by_hand) < 0.05  # the base system is the floor
    for r in report.rows:
        assert r["median_low"] <= 0.0 <= r["median_high"]


def _is_seen(episode: dict) -> bool:
    from rds_gym.bench.aggregate import episode_split

    return episode_split(episode) == "seen"
