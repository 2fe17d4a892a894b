"""The DS agent: SB3's predict contract, closed-loop success, incremental correction, persistence."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.evaluation import evaluate_policy

import rds_gym  # noqa: F401
from rds_gym.agents.ds_agent import DSAgent, training_demonstrations
from rds_gym.agents.episodes import run_episode
from rds_gym.bench.evaluate import CONDITIONS, evaluate_agent
from rds_gym.catalogue import method_names
from rds_gym.envs import task_spec

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"


@pytest.fixture(scope="module")
def sshape_agent():
    env = gym.make(LASA, shape="Sshape")
    agent = DSAgent.from_env(env, "Linear+RDS")
    env.close()
    return agent


def test_rds_agent_reaches_the_goal_from_all_seven_starts(sshape_agent):
    rows = evaluate_agent(sshape_agent, LASA, "Sshape", conditions=CONDITIONS[:1])
    assert [r["demo"] for r in rows] == list(range(7))
    assert all(r["success"] for r in rows), [(r["demo"], r["final_distance"]) for r in rows]
    seen = [r["sea"] for r in rows if r["split"] == "seen"]
    held = [r["sea"] for r in rows if r["split"] == "held-out"]
    # measured: seen 99-214 mm², held-out 330-2100 mm² (Sshape's held-out starts are the hardest)
    assert 50 < np.median(seen) < 400 and 200 < np.median(held) < 4000
    assert all(r["sea_floor"] < r["sea"] for r in rows)


@pytest.mark.parametrize("env_id,kwargs", [(LASA, {"shape": "Angle"}), (JOINT, {})])
def test_evaluate_policy_runs_every_ds_agent_on_vector_envs(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    spec = task_spec(env)
    env.close()
    names = method_names() if env_id == LASA else ("Linear+RDS",)
    for name in names:
        agent = DSAgent.from_spec(spec, name, demos=tuple(range(min(3, len(spec.demonstrations)))))
        venv = make_vec_env(env_id, n_envs=2, env_kwargs=kwargs)
        rewards, lengths = evaluate_policy(agent, venv, n_eval_episodes=2, return_episode_rewards=True)
        venv.close()
        assert len(rewards) == 2 and all(np.isfinite(rewards))
        if not name.startswith("GP+CLFDM"):
            # The multi-model GP+CLFDM systems creep at rho_0 = 1 mm/s where their GP has no data:
            # they run here, but need not arrive within the 17.5 s limit (measured in the bench).
            assert all(n < spec.max_steps for n in lengths), f"{name} on {env_id} did not reach the goal"


def test_predict_contract_batches_and_resets_rows(sshape_agent):
    spec = sshape_agent.spec
    x = np.stack([spec.starts[0], spec.starts[4]])
    obs = np.zeros((2, 5), dtype=np.float32)
    obs[:, spec.position_slice] = x
    a, st = sshape_agent.predict(obs)
    assert a.shape == (2, 2) and a.dtype == np.float32 and np.all(np.abs(a) <= 1)
    assert st.shape[0] == 2 and np.all(st[:, 0] == pytest.approx(spec.control_dt))
    a1, st1 = sshape_agent.predict(obs, state=st, episode_start=np.array([False, True]))
    assert st1[0, 0] == pytest.approx(2 * spec.control_dt) and st1[1, 0] == pytest.approx(spec.control_dt)
    np.testing.assert_allclose(a1[1], a[1])
    single, _ = sshape_agent.predict(obs[0])
    np.testing.assert_allclose(single, a[0])
    with pytest.raises(ValueError, match="one row per environment"):
        sshape_agent.predict(obs, state=st[:1])
    with pytest.raises(ValueError, match="NaN"):
        sshape_agent.predict(np.full(5, np.nan))


def test_a_correction_lowers_sea_on_the_corrected_start():
    env = gym.make(LASA, shape="Sshape")
    agent = DSAgent.from_env(env, "Linear+RDS", c_bar=5.0)
    before = run_episode(env, agent, demo=6, seed=0)
    held = training_demonstrations(agent.spec, (6,))[0]
    agent.add_demonstration(held)
    after = run_episode(env, agent, demo=6, seed=0)
    env.close()
    assert agent.learner.n_kept_ > 0
    assert after["sea"] < 0.5 * before["sea"], (before["sea"], after["sea"])
    assert after["success"]


def test_agent_save_load_and_compatibility(tmp_path, sshape_agent):
    path = sshape_agent.save(tmp_path / "agent.npz")
    env = gym.make(LASA, shape="Sshape")
    back = DSAgent.load(path, env=env)
    obs, _ = env.reset(seed=0, options={"demo": 3})
    np.testing.assert_allclose(back.predict(obs)[0], sshape_agent.predict(obs)[0], rtol=1e-6, atol=1e-7)
    env.close()
    other = gym.make(LASA, shape="GShape")
    with pytest.raises(ValueError, match="built for"):
        DSAgent.load(path, env=other)
    other.close()
    alone = DSAgent.load(path)  # without an env: acts from the saved spec
    np.testing.assert_allclose(alone.predict(obs)[0], sshape_agent.predict(obs)[0], rtol=1e-6, atol=1e-7)


def test_bad_agent_input():
    env = gym.make(LASA, shape="Angle")
    with pytest.raises(ValueError, match="unknown method"):
        DSAgent.from_env(env, "Linear+PPO")
    with pytest.raises(ValueError, match="out of range"):
        DSAgent.from_env(env, demos=(0, 9))
    env.close()


def test_add_demonstration_is_all_or_nothing(sshape_agent, monkeypatch):
    import copy

    from rds_gym.data import Demonstration

    agent = copy.deepcopy(sshape_agent)
    n0 = agent.learner.n_train
    good = training_demonstrations(agent.spec, (6,))[0]
    t = np.linspace(0, 1, 20)
    wrong = Demonstration(pos=np.zeros((20, 3)), vel=np.zeros((20, 3)), t=t)
    with pytest.raises(ValueError, match="dim 3"):
        agent.add_demonstration([good, wrong])
    assert agent.learner.n_train == n0  # the good one was not kept either
    # a fit that fails part-way (here: on the second demonstration) leaves the agent as it was
    calls = {"n": 0}
    real = type(agent.learner).partial_fit

    def failing(self, demo):
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("fit failed")
        return real(self, demo)

    monkeypatch.setattr(type(agent.learner), "partial_fit", failing)
    with pytest.raises(RuntimeError, match="fit failed"):
        agent.add_demonstration([good, training_demonstrations(agent.spec, (5,))[0]])
    assert agent.learner.n_train == n0 and calls["n"] == 2
    monkeypatch.undo()
    agent.add_demonstration(good)
    assert agent.learner.n_train > n0


def test_ds_predict_rejects_other_environments_and_misuse(sshape_agent, tmp_path):
    import os

    for bad in (np.zeros(15), np.zeros(2), np.zeros((2, 15))):
        with pytest.raises(ValueError, match=r"observation must have shape \(5,\) or \(N, 5\)"):
            sshape_agent.predict(bad)
    obs = np.zeros(5)
    _, st = sshape_agent.predict(obs)
    with pytest.raises(TypeError, match="episode_start"):
        sshape_agent.predict(obs, state=st, episode_start="yes")
    os.mkfifo(tmp_path / "fifo.npz")
    with pytest.raises(ValueError, match="not a regular file"):
        DSAgent.load(tmp_path / "fifo.npz")  # returns at once: never opened


def test_dir_lists_the_lazy_exports_of_every_module_with_a_lazy_getattr():
    import importlib
    import pkgutil
    from pathlib import Path

    lazy = [
        info.name
        for info in pkgutil.walk_packages(rds_gym.__path__, "rds_gym.")
        if "\ndef __getattr__(" in Path(importlib.util.find_spec(info.name).origin).read_text()
    ]
    assert "rds_gym.agents" in lazy
    for name in lazy:
        module = importlib.import_module(name)
        listed = dir(module)
        assert set(module.__all__) <= set(listed), name
        for export in module.__all__:
            assert getattr(module, export) is not None
