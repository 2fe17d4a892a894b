"""The baselines' own agents (SAC, TQC, SAC with demonstrations, residual SAC, BC from demos) and the search.

Short trainings prove the wiring (train -> save -> safe load -> predict -> the plain env), not
learning. Checked against independent truth: a demonstration replay buffer's batch holds exactly the
configured share of demonstration transitions (told apart by their values); BC's demonstration-built
observation equals what the environment shows (at the start, after steps, with reference points);
the teacher's transitions chain as one episode and end in a true terminal; a residual agent's action
is the clipped base DS plus its correction (computed here from ``-3 x / max_speed``); a loaded agent
scores what the live one scored; tuning refuses the test shapes.
"""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

import rds_gym  # noqa: F401
from rds_gym.agents import bc_demos, sac, search
from rds_gym.agents.episodes import evaluate_starts, evaluation_starts, summarize
from rds_gym.agents.learned import LearnedAgent
from rds_gym.agents.training import TrainResult, plain_env, train
from rds_gym.agents.variant import get_variant
from rds_gym.envs import task_spec
from rds_gym.protocol import SKILL_TEST_SHAPES, TEST_SHAPES, TUNING_SHAPES

LASA = "rds_gym/LasaDraw-v0"
TINY = {
    "learning_starts": 100,
    "batch_size": 32,
    "buffer_size": 4000,
    "train_freq": 4,
    "gradient_steps": 2,
    "policy_kwargs": "dict(net_arch=[32, 32])",
}
"""A small SAC so that a few hundred steps include gradient updates."""
VARIANTS = ("bc", "sac", "tqc", "sac-demo", "residual-sac")
BC_FAST = "dict(log_std_init=-2.0, activation_fn=nn.ReLU, net_arch=dict(pi=[256, 256], vf=[64, 64]))"
"""A BC network that fits in 60 epochs (measured: 7/7 starts reach the goal on Sshape; the config's tanh
network needs its 200)."""


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> dict[str, TrainResult]:
    out = tmp_path_factory.mktemp("baselines")
    runs: dict[str, tuple[int, dict]] = {
        "bc": (1, {"policy_kwargs": BC_FAST, "bc": {"epochs": 60, "noisy_copies": 4}}),
        "sac": (300, TINY),
        "tqc": (300, {**TINY, "policy_kwargs": "dict(net_arch=[32, 32], n_critics=2, n_quantiles=5)"}),
        "sac-demo": (900, {**TINY, "demo": {"rollouts_per_demo": 1}}),  # 3 teacher rollouts (~550 steps)
        "residual-sac": (300, TINY),
    }
    return {
        v: train(v, LASA, "Sshape", steps, 0, out / v, config=cfg, eval_freq=10**6)
        for v, (steps, cfg) in runs.items()
    }


@pytest.mark.parametrize("variant", VARIANTS)
def test_train_save_load_predict(trained: dict[str, TrainResult], variant: str) -> None:
    result = trained[variant]
    assert not (result.path / "vecnormalize.pkl").exists()
    agent = LearnedAgent.load(result.path)  # refuses any pickled entry it cannot rebuild
    assert (agent.env_id, agent.shape, agent.variant, agent.seed) == (LASA, "Sshape", variant, 0)
    env = plain_env(LASA, "Sshape", agent.observation_kwargs)
    try:
        obs, _ = env.reset(seed=0, options={"demo": 0})
        action, _ = agent.predict(obs[None])
        assert action.shape == (1, 2) and np.all(np.abs(action) <= 1.0)
        starts = [s for s in evaluation_starts(task_spec(env)) if s[1] == "seen"]
        outcome = summarize(evaluate_starts(agent, env, starts))
    finally:
        env.close()
    assert outcome["train_sea"] == pytest.approx(result.curve[-1]["train_sea"], rel=1e-6)
    meta = json.loads((result.path / "agent.json").read_text())
    if variant == "bc":
        assert result.env_steps == 0 and meta["env_steps"] == 0 and meta["bc"]["demo_steps"] == 0
    elif variant == "sac-demo":
        assert 900 <= result.env_steps < 900 + 4 and 0 < meta["demo"]["demo_steps"] < 900
    else:
        assert result.env_steps == 300  # a multiple of train_freq: SB3 collects 4 steps at a time


def test_bc_from_demonstrations_alone_reaches_the_goal(trained: dict[str, TrainResult]) -> None:
    """The cloned policy (0 env steps) reaches the goal from the seen starts (measured: all 3)."""
    assert trained["bc"].curve[0]["env_steps"] == 0
    assert trained["bc"].curve[0]["train_success"] >= 2 / 3


def test_residual_sac_acts_as_clipped_ds_plus_correction(trained: dict[str, TrainResult]) -> None:
    agent = LearnedAgent.load(trained["residual-sac"].path)
    # position, velocity, phase, then the observed reference points (relative to the position)
    obs = np.zeros((1, agent.n_obs), dtype=np.float32)
    obs[0, :5] = [30.0, -20.0, 0.0, 0.0, 0.1]
    obs[0, 5:] = np.linspace(-10.0, 10.0, agent.n_obs - 5)
    net_obs = agent.normalizer.normalize_obs(obs) if agent.normalizer is not None else obs
    correction, _ = agent.model.predict(net_obs.astype(np.float32), deterministic=True)
    base = np.clip(-3.0 * obs[:, :2] / 100.0, -1.0, 1.0)  # f(x) = -3 (x - 0), max_speed 100 mm/s
    action, _ = agent.predict(obs)
    np.testing.assert_allclose(action, np.clip(base + 1.0 * np.clip(correction, -1, 1), -1, 1), atol=1e-5)


@pytest.mark.parametrize("fraction", [0.0, 0.25, 0.5, 1.0])
def test_demo_replay_buffer_mixes_the_configured_share(fraction: float) -> None:
    obs_space = gym.spaces.Box(-1, 1, shape=(3,), dtype=np.float32)
    act_space = gym.spaces.Box(-1, 1, shape=(2,), dtype=np.float32)
    buf = sac.DemoReplayBuffer(1000, obs_space, act_space, "cpu", demo_fraction=fraction)
    for _ in range(50):
        one = np.ones((1, 3), np.float32)
        buf.add(one, one, np.ones((1, 2), np.float32), np.zeros(1), np.zeros(1), [{}])
        buf.add_demo(-np.ones(3), -np.ones(3), -np.ones(2), 0.0, False)
    batch = buf.sample(64)
    assert batch.observations.shape == (64, 3)
    assert int((batch.observations[:, 0] < 0).sum()) == round(fraction * 64)
    assert torch.equal(batch.actions[:, 0] < 0, batch.observations[:, 0] < 0)  # transitions stay whole


@pytest.mark.parametrize("offsets", [None, (0, 5, 20)])
def test_bc_observation_is_the_environments(offsets: tuple[int, ...] | None) -> None:
    env = gym.make(LASA, shape="Sshape", reference_offsets=offsets)
    try:
        spec = task_spec(env)
        obs, _ = env.reset(seed=0, options={"demo": 1})
        built = bc_demos.demo_observation(spec, 1, 0, spec.demonstrations[1].pos[0], np.zeros(2))
        np.testing.assert_allclose(built, obs, atol=1e-3)
        for _ in range(40):
            obs, *_ = env.step(np.array([0.05, -0.05], np.float32))
        built = bc_demos.demo_observation(spec, 1, 40, obs[:2], obs[2:4])
        np.testing.assert_allclose(built, obs, atol=1e-3)
    finally:
        env.close()


def test_demonstration_transitions_chain_and_end_at_the_goal() -> None:
    env = gym.make(LASA, shape="Sshape")
    try:
        transitions, steps = sac.demonstration_transitions(env, (0,), 1, 0.2, 5.0, 0)
        assert len(transitions) == steps > task_spec(env).max_steps // 10
        for (_, _, nxt, _, _), (obs, _, _, _, _) in zip(transitions[:-1], transitions[1:], strict=True):
            np.testing.assert_array_equal(nxt, obs)  # consecutive: one episode, chained
        assert transitions[-1][4] is True  # the teacher reaches the goal: a true terminal
        assert not any(t[4] for t in transitions[:-1])
    finally:
        env.close()


@pytest.mark.parametrize(
    ("variant", "cfg", "match"),
    [
        ("sac", {"nonsense": 1}, "unknown config keys"),
        ("sac", {"seed": 3}, "set by train"),
        ("sac", {"replay_buffer_class": "x"}, "variant's"),
        ("residual-sac", {"env_wrapper": None}, "exactly one"),
        (
            "residual-sac",
            {"env_wrapper": [{"rds_gym.agents.wrappers.ResidualDSAction": {"scale": 0.5}}]},
            "scale >= 1",
        ),
        ("sac", {"env_wrapper": [{"rds_gym.agents.wrappers.ResidualDSAction": {}}]}, "must not use"),
        ("sac-demo", {"demo": {"bogus": 1}}, "unknown demo keys"),
        ("sac-demo", {"demo": {"demo_fraction": 2.0}}, "demo_fraction"),
        ("bc", {"normalize": False}, "needs normalize"),
        (
            "sac",
            {"env_wrapper": [{"rds_gym.agents.wrappers.PotentialShaping": {"gamma": 0.5}}]},
            "must equal",
        ),
    ],
)
def test_bad_configs_are_refused(variant: str, cfg: dict, match: str) -> None:
    v = get_variant(variant)
    with pytest.raises(ValueError, match=match):
        v.plan({**v.load_config(LASA), **cfg})


@pytest.mark.parametrize("variant", VARIANTS)
def test_configs_have_defaults_and_resolve(variant: str) -> None:
    v = get_variant(variant)
    v.plan(v.load_config(LASA))
    v.plan(v.load_config("rds_gym/JointReshape-v0"))


def test_search_refuses_test_shapes_and_samples_resolvable_configs() -> None:
    optuna = pytest.importorskip("optuna")
    for shape in TEST_SHAPES + SKILL_TEST_SHAPES:  # every track's reported shapes
        with pytest.raises(ValueError, match="test shape"):
            search.check_tuning_shapes((shape,))
    assert search.TUNING_SHAPES is TUNING_SHAPES  # the protocol's list, not a copy
    assert set(search.REFUSED_SHAPES) == set(TEST_SHAPES) | set(SKILL_TEST_SHAPES)
    assert set(search.TUNING_SHAPES).isdisjoint(search.REFUSED_SHAPES)
    assert search.check_tuning_shapes(TUNING_SHAPES) == TUNING_SHAPES
    ppo_study, sac_study, bc_study = (
        optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0)) for _ in "abc"
    )
    ppo_v, sac_v, bc_v = get_variant("ppo"), get_variant("sac"), get_variant("bc")
    for _ in range(20):
        trial = ppo_study.ask()
        cfg = search.with_shaping_gamma(ppo_v.load_config(LASA), search.sample_ppo(trial))
        plan = ppo_v.plan({**ppo_v.load_config(LASA), **cfg})
        assert plan.algo_kwargs["batch_size"] <= plan.n_envs * plan.algo_kwargs["n_steps"]
        shaping = [kw for cls, kw in plan.wrappers if cls.__name__ == "PotentialShaping"]
        assert all(kw["gamma"] == plan.gamma for kw in shaping) and shaping
        ppo_study.tell(trial, 0.0)
        trial = sac_study.ask()
        sac_v.plan({**sac_v.load_config(LASA), **search.sample_sac(trial)})
        sac_study.tell(trial, 0.0)
        trial = bc_study.ask()
        bc_base = bc_v.load_config(LASA)
        bc_v.plan({**bc_base, **search.trial_config(bc_base, search.sample_bc(trial))})
        bc_study.tell(trial, 0.0)
    assert search.episode_cost(100.0, True) == pytest.approx(2.0)
    assert search.episode_cost(100.0, False) == pytest.approx(2.0 + search.FAIL_COST)


def test_search_storage_resumes(tmp_path: Path) -> None:
    pytest.importorskip("optuna")
    study = search.open_study("sac", tmp_path)
    trial = study.ask()
    search.sample_sac(trial)
    trial.set_user_attr("Sine_sea_median", 123.0)
    trial.set_user_attr("Sine_success", 1.0)
    study.tell(trial, 2.5)
    again = search.open_study("sac", tmp_path)
    assert [t.value for t in again.trials] == [2.5]
    csv_path, md_path = search.write_summary(again, "sac", tmp_path)
    assert "| 0 | COMPLETE | 2.500 |  |  | " in md_path.read_text() and "123 / 1.00" in md_path.read_text()
    assert csv_path.read_text().count("\n") == 2


def test_a_resumed_search_draws_new_points_and_starts_from_the_base(tmp_path: Path) -> None:
    pytest.importorskip("optuna")
    study = search.open_study("ppo", tmp_path)
    first = study.ask()
    search.sample_ppo(first)
    study.tell(first, 1.0)
    again = search.open_study("ppo", tmp_path)  # a new process resuming the study
    second = again.ask()
    search.sample_ppo(second)
    assert second.params != first.params  # a fixed sampler seed would repeat trial 0 exactly
    # the base as a point of the space resolves to the configured base itself
    base = get_variant("ppo").load_config(LASA)
    point = search.base_params("ppo")
    cfg = search.sample_ppo(optuna_fixed(point))
    assert cfg["policy_kwargs"] == base["policy_kwargs"]
    assert {k: cfg[k] for k in ("n_steps", "batch_size", "gamma", "learning_rate", "n_epochs")} == {
        k: base[k] for k in ("n_steps", "batch_size", "gamma", "learning_rate", "n_epochs")
    }


def test_ppo_config_is_the_searchs_best_trial(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``configs/ppo.yml`` holds the committed study's best complete trial, key for key (the protocol)."""
    pytest.importorskip("optuna")
    import shutil

    # a copy: never write the committed study
    shutil.copy(search.RESULTS_DIR / "ppo_search.db", tmp_path / "ppo_search.db")
    version = search.ADOPTED["ppo"]
    number, value, cfg = search.best_config("ppo", tmp_path, version)
    assert number == 12 and value == pytest.approx(2.0425, abs=1e-4)
    configured = get_variant("ppo").load_config(LASA)
    assert {k: configured.get(k) for k in cfg} == cfg
    assert cfg["env_wrapper"][0]["rds_gym.agents.wrappers.PotentialShaping"]["gamma"] == cfg["gamma"] == 0.999
    # the command prints the same overrides as YAML a config file takes
    import yaml

    assert search.main(["best", "--agent", "ppo", "--results", str(tmp_path), "--version", str(version)]) == 0
    printed = capsys.readouterr().out
    assert printed.startswith("# ppo-lasa-v2: best complete trial 12")
    assert yaml.safe_load(printed) == cfg


def test_best_config_needs_a_study_with_a_complete_trial(tmp_path: Path) -> None:
    optuna = pytest.importorskip("optuna")
    with pytest.raises(FileNotFoundError, match="no ppo study"):
        search.best_config("ppo", tmp_path)
    assert not (tmp_path / "ppo_search.db").exists()
    study = search.open_study("ppo", tmp_path)
    study.tell(study.ask(), state=optuna.trial.TrialState.FAIL)
    with pytest.raises(ValueError, match="no complete trial"):
        search.best_config("ppo", tmp_path)
    # another version's study is never created by reading it
    with pytest.raises(KeyError, match=f"no study ppo-lasa-v1 .* holds: ppo-lasa-v{search.SEARCH_VERSION}"):
        search.best_config("ppo", tmp_path, version=1)
    with pytest.raises(KeyError, match="no study ppo-lasa-v1"):
        search.main(["summary", "--agent", "ppo", "--results", str(tmp_path), "--version", "1"])
    assert [s.study_name for s in optuna.get_all_study_summaries(search.storage_url("ppo", tmp_path))] == [
        search.study_name("ppo")
    ]


def test_every_trial_trains_the_same_seeds_on_every_shape(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Version 3's protocol: each trial runs TRIAL_SEEDS x TUNING_SHAPES, seed by seed (common random
    numbers across trials); the objective is the mean episode cost over all of them."""
    pytest.importorskip("optuna")
    calls: list[tuple[str, int]] = []

    def fake_train(agent: str, shape: str, steps: int, seed: int, out: Path, cfg: dict, env_id: str) -> int:
        calls.append((shape, seed))
        return seed  # the "model" the fake validation below scores

    # validation SEA 10 ** (1 + seed), all successes: run costs 1, 2, 3 by seed, objective their mean 2
    monkeypatch.setattr(search, "_train", fake_train)
    monkeypatch.setattr(
        search, "validation_episodes", lambda model, shape, task: [(10.0 ** (1 + model), True)] * 4
    )
    study = search.run("ppo", 2, None, results=tmp_path, workdir=tmp_path / "work")
    runs = [(seed, shape) for seed in search.TRIAL_SEEDS for shape in search.TUNING_SHAPES]
    assert calls == [(shape, seed) for seed, shape in runs] * 2
    for t in study.trials:
        assert t.value == pytest.approx(1 + np.mean(search.TRIAL_SEEDS))
        assert t.user_attrs["run_costs"] == pytest.approx([1.0 + seed for seed, _ in runs])
        assert t.user_attrs["env_steps"] == search.TRIAL_STEPS["ppo"] * len(runs)
    assert study.trials[0].user_attrs["base"]  # the configured base first
    md = (tmp_path / f"ppo_search_v{search.SEARCH_VERSION}.md").read_text()
    per_run = sorted(1.0 + seed for seed, _ in runs)
    assert " | " + " ".join(f"{c:.2f}" for c in per_run) + " | " in md
    assert search.trial_seeds(2, 7) == (7,)
    assert search.trial_seeds(search.SEARCH_VERSION, 7) == search.TRIAL_SEEDS


def optuna_fixed(params: dict) -> object:
    import optuna

    return optuna.trial.FixedTrial(params)


class _Payload:
    def __init__(self, target: Path) -> None:
        self.target = target

    def __reduce__(self) -> tuple:
        return (Path.touch, (self.target,))


@pytest.mark.parametrize("key", ["train_freq", "replay_buffer_class", "target_entropy", "evil"])
def test_pickled_payload_in_an_offpolicy_archive_never_runs(
    trained: dict[str, TrainResult], tmp_path: Path, key: str
) -> None:
    """The off-policy entries are rebuilt from the config; anything else is refused, never unpickled."""
    import base64
    import pickle
    import shutil
    import zipfile

    from rds_gym.agents.files import UnsafeAgentError

    agent_dir = tmp_path / "a"
    shutil.copytree(trained["sac-demo"].path, agent_dir)
    target = tmp_path / "pwned"
    with zipfile.ZipFile(agent_dir / "model.zip") as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    data = json.loads(members["data"])
    data[key] = {
        ":type:": "<class 'x'>",
        ":serialized:": base64.b64encode(pickle.dumps(_Payload(target))).decode(),
    }
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(agent_dir / "model.zip", "w") as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)
    if key in ("target_entropy", "evil"):  # saved as plain JSON, so a pickled one is foreign
        with pytest.raises(UnsafeAgentError, match=key):
            LearnedAgent.load(agent_dir)
    else:
        agent = LearnedAgent.load(agent_dir)
        obs = np.zeros((1, agent.n_obs), np.float32)
        np.testing.assert_array_equal(
            agent.predict(obs)[0], LearnedAgent.load(trained["sac-demo"].path).predict(obs)[0]
        )
    assert not target.exists()
