"""Teaching an RL learner (sac-demo): the teacher's steps into its demonstration buffer, its own into its
replay, its environment samples counted; all or nothing; both environments."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from rds_gym.teach.learners import make_learner
from rds_gym.teach.rl_learner import RLLearner

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"
FIT, UPDATE = 300, 200
TINY = {"learning_starts": 50, "batch_size": 32, "demo": {"rollouts_per_demo": 1}}
"""A small sac-demo: one teacher rollout per training demonstration, gradient steps from step 50."""
FAST_RDS = {"optimize_hyperparameters": False, "squared_length_scale": 100.0}


def _learner(env_id: str = LASA, shape: str | None = "Angle") -> RLLearner:
    learner = make_learner(
        "sac-demo", env_id, shape, 0, fit_timesteps=FIT, update_timesteps=UPDATE, config=TINY
    )
    assert isinstance(learner, RLLearner)
    return learner


def _episode(learner: Any, demo: int, env_id: str = LASA) -> Any:
    import gymnasium as gym

    from rds_gym.teach.teacher import teach_episode

    env = gym.make(env_id, **learner.env_kwargs())
    try:
        return teach_episode(env, learner.policy(), demo, seed=0), env.unwrapped.task_spec
    finally:
        env.close()


def _state(learner: RLLearner) -> dict[str, Any]:
    """Everything an update may change, copied."""
    vn = learner.normalizer
    return {
        "weights": {k: v.clone() for k, v in learner.model.policy.state_dict().items()},
        "demo": (learner.demo_buffer.size(), learner.demo_buffer.pos),
        "online": (learner.online_buffer.size(), learner.online_buffer.pos),
        "online_obs": learner.online_buffer.observations.copy(),
        "rms": (vn.obs_rms.mean.copy(), vn.obs_rms.var.copy(), vn.obs_rms.count),
        "counters": (learner.n_updates, learner.update_env_samples, int(learner.model.num_timesteps)),
        "dataset": learner.dataset_size(),
        "agent": learner.policy(),
    }


def _assert_same(a: dict[str, Any], b: dict[str, Any]) -> None:
    assert a["weights"].keys() == b["weights"].keys()
    assert all(np.array_equal(a["weights"][k].numpy(), b["weights"][k].numpy()) for k in a["weights"])
    assert (a["demo"], a["online"], a["counters"], a["dataset"]) == (
        b["demo"],
        b["online"],
        b["counters"],
        b["dataset"],
    )
    assert np.array_equal(a["online_obs"], b["online_obs"])
    assert all(np.array_equal(x, y) for x, y in zip(a["rms"], b["rms"], strict=True))
    assert a["agent"] is b["agent"]


def test_update_puts_the_teachers_steps_in_the_demo_buffer_and_its_own_in_its_replay() -> None:
    learner = _learner()
    try:
        assert learner.fit_env_samples == learner.meta["demo"]["demo_steps"] + FIT
        assert learner.demo_buffer.size() == learner.meta["demo"]["transitions"]
        assert learner.online_buffer.size() == FIT
        ep, spec = _episode(learner, 3)
        tr = ep.transitions
        n_teacher = int(tr.teacher.sum())
        n_own = len(tr) - n_teacher
        assert len(tr) == ep.steps and np.array_equal(tr.teacher, ep.teacher_steps[1:])
        assert n_teacher == sum(t.steps for t in ep.take_overs) > 0 and n_own > 0  # both drove
        assert np.allclose(tr.next_obs[:-1], tr.obs[1:])  # one step's next observation is the next's
        assert tr.terminated[-1] or tr.truncated[-1]
        demo0, online0 = learner.demo_buffer.size(), learner.online_buffer.size()
        online_pos = learner.online_buffer.pos
        before = learner.policy()
        rec = learner.update(ep.segments(spec), ep.pairs(), transitions=tr)
        assert (rec.means, rec.points_offered, rec.points_kept) == ("demo-replay", len(tr), len(tr))
        assert rec.env_samples == UPDATE == learner.update_env_samples
        assert learner.demo_buffer.size() == demo0 + n_teacher
        assert learner.online_buffer.size() == online0 + n_own + UPDATE
        assert rec.dataset_size == learner.dataset_size() == demo0 + online0 + len(tr) + UPDATE
        # The teacher's transitions, in order, at the demonstration buffer's end (raw observations).
        demo = learner.demo_buffer
        assert np.array_equal(demo.observations[demo0 : demo0 + n_teacher, 0], tr.obs[tr.teacher])
        assert np.array_equal(demo.actions[demo0 : demo0 + n_teacher, 0], tr.actions[tr.teacher])
        assert np.array_equal(demo.dones[demo0 : demo0 + n_teacher, 0], tr.terminated[tr.teacher])
        # The learner's own, then its SAC steps, in the online buffer, with SB3's timeout flags.
        own = learner.online_buffer
        rows = slice(online_pos, online_pos + n_own)
        assert np.array_equal(own.observations[rows, 0], tr.obs[~tr.teacher])
        assert np.array_equal(own.next_observations[rows, 0], tr.next_obs[~tr.teacher])
        assert np.array_equal(own.rewards[rows, 0], tr.rewards[~tr.teacher])
        assert np.array_equal(own.dones[rows, 0], (tr.terminated | tr.truncated)[~tr.teacher])
        assert np.array_equal(own.timeouts[rows, 0], (tr.truncated & ~tr.terminated)[~tr.teacher])
        assert learner.n_updates == 1 and learner.policy() is not before
        assert learner.policy().meta["env_steps"] == learner.fit_env_samples + UPDATE
    finally:
        learner.close()


def test_a_failed_update_leaves_weights_buffers_statistics_and_counters(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from stable_baselines3 import SAC

    learner = _learner()
    try:
        ep, spec = _episode(learner, 3)
        before = _state(learner)
        original = SAC.train
        calls = []

        def flaky(self: Any, *args: Any, **kwargs: Any) -> Any:
            calls.append(1)
            if len(calls) == 5:  # after some gradient steps and env steps of the update
                raise RuntimeError("simulated failure inside SAC.train")
            return original(self, *args, **kwargs)

        with monkeypatch.context() as m:
            m.setattr(SAC, "train", flaky)
            with pytest.raises(RuntimeError, match="simulated"):
                learner.update(ep.segments(spec), ep.pairs(), transitions=ep.transitions)
        assert len(calls) == 5
        _assert_same(before, _state(learner))
        # Segments without transitions (a drawn stroke) are refused, and change nothing either.
        with pytest.raises(ValueError, match="transitions"):
            learner.update(ep.segments(spec))
        _assert_same(before, _state(learner))
        assert learner.update([]).means == "none"
        # The next update works (from a reset of the training environment the failed one had stepped).
        rec = learner.update(ep.segments(spec), ep.pairs(), transitions=ep.transitions)
        assert rec.env_samples == UPDATE and learner.n_updates == 1
        assert learner.dataset_size() == before["dataset"] + len(ep.transitions) + UPDATE
        with pytest.raises(ValueError, match="observations of"):
            bad = ep.transitions
            from rds_gym.teach.teacher import Transitions

            learner.update([], transitions=Transitions(bad.obs[:, :3], bad.actions, bad.rewards,
                                                       bad.next_obs[:, :3], bad.terminated, bad.truncated,
                                                       bad.teacher))  # fmt: skip
    finally:
        learner.close()


def test_the_policy_observes_what_it_trained_on_and_passes_the_skill_track() -> None:
    import gymnasium as gym

    from rds_gym.bench.protocol import InformationError, check_information

    learner = _learner()
    try:
        agent = learner.policy()
        assert check_information(agent, "skill", (0, 1, 2)) == ("state", "goal", "time", "training reference")
        kwargs = learner.env_kwargs()
        assert kwargs["demos"] == [0, 1, 2] and kwargs["reference_offsets"] == [0, 5, 10, 20]
        env = gym.make(LASA, **kwargs)
        try:
            assert env.observation_space.shape == learner.model.observation_space.shape
            obs, _ = env.reset(seed=0, options={"demo": 5})
            a1, _ = agent.predict(obs[None], deterministic=True)
            a2, _ = agent.predict(obs[None], deterministic=True)
            assert np.array_equal(a1, a2) and a1.shape == (1, 2)
        finally:
            env.close()
        with pytest.raises(InformationError):  # the check can fail: an agent observing the scored demo
            check_information(type("A", (), {"observation_kwargs": {"demos": [5]}})(), "skill", (0, 1, 2))
    finally:
        learner.close()


def test_ds_learners_ignore_the_transitions() -> None:
    from rds_gym.teach.correction import correction_from_path

    plain = make_learner("Linear+RDS", LASA, "Angle", 0, c_bar=20.0, **FAST_RDS)
    given = make_learner("Linear+RDS", LASA, "Angle", 0, c_bar=20.0, **FAST_RDS)
    ep, spec = _episode(plain, 3)
    segs = ep.segments(spec)
    if not segs:  # the DS learner needed no correction from this start: teach a stroke beside the shape
        d = spec.demonstrations[0]
        segs = [correction_from_path(d.pos[:30:3] + 15.0, spec.control_dt, spec)]
    a = plain.update(segs, ep.pairs() or None)
    b = given.update(segs, ep.pairs() or None, transitions=ep.transitions)
    assert (a.points_offered, a.points_kept, a.dataset_size, a.env_samples, a.means) == (
        b.points_offered, b.points_kept, b.dataset_size, b.env_samples, b.means,
    )  # fmt: skip
    x = spec.demonstrations[1].pos[::20]
    ga, gb = plain.policy().generator, given.policy().generator
    assert np.array_equal(ga.velocity(x, ga.initial_state(x)), gb.velocity(x, gb.initial_state(x)))
    assert not hasattr(plain, "fit_env_samples")


def test_a_session_on_joint_reshape_counts_fit_and_update_samples() -> None:
    from rds_gym.teach.session import SessionPlan, run_session
    from rds_gym.teach.summary import session_row

    opts = {"fit_timesteps": FIT, "update_timesteps": UPDATE, "config": TINY}
    rec = run_session("sac-demo", JOINT, None, 0, SessionPlan(episodes=1, eval_every=1), opts)
    update = rec["episodes"][0]["update"]
    assert update["error"] is None and update["means"] == "demo-replay"
    assert update["env_samples"] == UPDATE == rec["env_samples"]
    assert update["points_kept"] == rec["episodes"][0]["steps"]  # every step of the episode was kept
    assert rec["fit_env_samples"] > FIT  # the demonstration rollouts and the SAC steps
    row = session_row(rec)
    assert row["fit_env_samples"] == rec["fit_env_samples"] and row["env_samples"] == UPDATE
    assert [ev["after_episodes"] for ev in rec["evaluations"]] == [0, 1]
    assert rec["evaluations"][1]["dataset_size"] == rec["evaluations"][0]["dataset_size"] + (
        rec["episodes"][0]["steps"] + UPDATE
    )
