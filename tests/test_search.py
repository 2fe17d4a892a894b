"""The search's version-4 protocol: BC's space trains and reaches its settings, its base round-trips,
every trial shares its >= 2 seeds, and a study stops at its trial budget (a stopped trial spends none).

The search's other tests (test shapes refused, storage resumes, the adopted PPO study) are in
``test_baselines.py``.
"""

from __future__ import annotations

import datetime as dt
from pathlib import Path

import numpy as np
import pytest

import rds_gym  # noqa: F401
from rds_gym.agents import bc_demos, search
from rds_gym.agents.config import literal
from rds_gym.agents.learned import LearnedAgent
from rds_gym.agents.training import train
from rds_gym.agents.variant import get_variant

optuna = pytest.importorskip("optuna")
LASA = "rds_gym/LasaDraw-v0"


def _bc_base() -> dict:
    return get_variant("bc").load_config(LASA)


def test_bc_base_round_trips_through_its_space() -> None:
    """The base as a point of the space gives back ``configs/bc.yml``'s entries, key for key."""
    base = _bc_base()
    point = search.base_params("bc")
    cfg = search.trial_config(base, search.sample_bc(optuna.trial.FixedTrial(point)))
    assert set(cfg) == {"bc", "policy_kwargs"}
    assert {k: base[k] for k in cfg} == cfg
    assert point["net_arch"] == "medium" and point["noisy_copies"] == base["bc"]["noisy_copies"]


def test_bc_base_with_a_foreign_policy_is_refused() -> None:
    base = {**_bc_base(), "policy_kwargs": "dict(net_arch=dict(pi=[256, 256], vf=[64, 64]))"}
    with pytest.raises(ValueError, match="more than the actor's layers"):
        search.base_params("bc", base)
    base = {**_bc_base(), "policy_kwargs": "dict(log_std_init=-2.0, net_arch=dict(pi=[7], vf=[64, 64]))"}
    with pytest.raises(ValueError, match="not in the search space"):
        search.base_params("bc", base)


def test_bc_sections_keep_the_bases_unsearched_keys() -> None:
    """``train(config=...)`` replaces whole top-level keys: a trial's ``bc`` section must carry the
    base's ``tail_s`` (here not the code's default), not fall back to BC_DEMO_DEFAULTS."""
    base = _bc_base()
    base["bc"] = {**base["bc"], "tail_s": 0.5}
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0))
    for _ in range(10):
        trial = study.ask()
        overrides = search.sample_bc(trial)
        cfg = search.trial_config(base, overrides)
        section = get_variant("bc").plan({**base, **cfg}).sections["bc"]
        assert section == {**overrides["bc"], "tail_s": 0.5}
        study.tell(trial, 0.0)


def test_a_sampled_bc_config_trains_and_reaches_rds_gym_bc(tmp_path: Path) -> None:
    """A point of BC's space (its cheapest corner, the rest drawn) trains; the agent records exactly its
    settings, and its actor has the sampled layers."""
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1))
    drawn = study.ask()
    search.sample_bc(drawn)
    point = {**drawn.params, "noisy_copies": 0, "epochs": 50, "batch_size": 512, "net_arch": "small"}
    base = _bc_base()
    cfg = search.trial_config(base, search.sample_bc(optuna.trial.FixedTrial(point)))
    result = train("bc", LASA, "Sine", 1, 0, tmp_path / "bc", config=cfg, eval_starts="none")
    agent = LearnedAgent.load(result.path)
    recorded = {k: v for k, v in agent.meta["bc"].items() if k in cfg["bc"]}
    assert recorded == cfg["bc"] and cfg["bc"]["tail_s"] == base["bc"]["tail_s"]
    for key in ("position_noise", "velocity_noise", "tracking_gain", "learning_rate"):
        assert agent.meta["bc"][key] == point[key]  # the drawn values, not the base's
    assert agent.meta["env_steps"] == 0
    linears = [m for m in agent.model.policy.mlp_extractor.policy_net if hasattr(m, "out_features")]
    assert [m.out_features for m in linears] == search.NET_ARCH["small"]
    assert literal("policy_kwargs", cfg["policy_kwargs"])["net_arch"]["pi"] == search.NET_ARCH["small"]
    action, _ = agent.predict(np.zeros(agent.model.observation_space.shape, np.float32), deterministic=True)
    assert np.all(np.isfinite(action))


def test_version_4_seeds_are_common_and_at_least_two() -> None:
    seeds = [search.trial_seeds(4, n) for n in range(search.N_TRIALS)]
    assert len(set(seeds)) == 1 and len(seeds[0]) >= 2 and len(set(seeds[0])) == len(seeds[0])
    assert search.SEARCH_VERSION == 4 and search.TRIAL_SEEDS == seeds[0]
    assert search.trial_seeds(3, 5) == (0, 1, 2) and search.trial_seeds(2, 5) == (5,)


def _fake(monkeypatch: pytest.MonkeyPatch, calls: list[tuple[int, str, int, str]]) -> None:
    def fake_train(agent: str, shape: str, steps: int, seed: int, out: Path, cfg: dict, env_id: str) -> int:
        calls.append((int(out.parent.name.removeprefix("trial")), shape, seed, repr(cfg)))
        return seed

    monkeypatch.setattr(search, "_train", fake_train)
    monkeypatch.setattr(
        search, "validation_episodes", lambda model, shape, task: [(10.0 ** (1 + model), True)] * 6
    )


def test_the_study_stops_at_its_trial_budget(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A stopped base trial spends nothing and runs again first; the study ends at N_TRIALS finished
    trials, and a further run starts none."""
    calls: list[tuple[int, str, int, str]] = []
    _fake(monkeypatch, calls)
    past = dt.datetime.now(dt.UTC) - dt.timedelta(minutes=1)
    study = search.run("bc", None, past, results=tmp_path, workdir=tmp_path / "w")
    assert [t.state.name for t in study.trials] == ["FAIL"] and calls == []
    assert study.trials[0].user_attrs["base"]
    study = search.run("bc", None, None, results=tmp_path, workdir=tmp_path / "w")
    states = [t.state.name for t in study.trials]
    assert states[0] == "FAIL" and search.finished_trials(study) == search.N_TRIALS == len(states) - 1
    first = study.trials[1]
    assert first.user_attrs["base"] and first.params == search.base_params("bc")
    runs = [(seed, shape) for seed in search.TRIAL_SEEDS for shape in search.TUNING_SHAPES]
    assert len(calls) == search.N_TRIALS * len(runs)  # nothing pruned: every trial costs the same
    for number in range(1, search.N_TRIALS + 1):
        assert [(seed, shape) for n, shape, seed, _ in calls if n == number] == runs
    assert len({cfg for _, _, _, cfg in calls}) > 1  # the trials did differ
    assert all(t.user_attrs["env_steps"] == 0 for t in study.trials[1:])
    again = search.run("bc", 5, None, results=tmp_path, workdir=tmp_path / "w")
    assert len(again.trials) == len(states) and len(calls) == search.N_TRIALS * len(runs)
    md = (tmp_path / "bc_search_v4.md").read_text()
    assert (
        f"Trial budget: {search.N_TRIALS} finished (complete or pruned) trials, {search.N_TRIALS} finished"
        in md
    )
    assert "0 env steps (the demonstrations only)" in md


def test_a_bad_deadline_is_refused() -> None:
    with pytest.raises(ValueError, match="HH:MM"):
        search.main(["run", "--agent", "bc", "--deadline", "25:00"])
    assert search.parse_deadline("10:05") is not None


@pytest.mark.parametrize("agent", sorted(search.ADOPTED))
def test_adopted_configs_are_their_studys_best_trial(agent: str, tmp_path: Path) -> None:
    """``configs/<agent>.yml`` holds its adopted study's best complete trial, key for key; never a
    study that has not spent its budget (from version 4, which has one)."""
    import shutil

    shutil.copy(search.RESULTS_DIR / f"{agent}_search.db", tmp_path / f"{agent}_search.db")  # never write it
    version = search.ADOPTED[agent]
    number, value, cfg = search.best_config(agent, tmp_path, version)
    configured = get_variant(agent).load_config(LASA)
    assert {k: configured.get(k) for k in cfg} == cfg
    if version >= 4:
        assert search.finished_trials(search.load_study(agent, tmp_path, version)) == search.N_TRIALS
    if agent == "bc":
        assert number == 8 and value == pytest.approx(1.6690, abs=1e-4)
        base = [t for t in search.load_study(agent, tmp_path, version).trials if t.user_attrs.get("base")]
        assert [t.number for t in base] == [0] and base[0].value > value  # the search improved on the base
        assert configured["bc"] != bc_demos.BC_DEMO_DEFAULTS  # the defaults stay the base
        assert search.base_params("bc", {**configured, "bc": bc_demos.BC_DEMO_DEFAULTS}) == base[0].params


def test_the_joint_study_trains_its_seeds_on_the_task(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``--env joint``: its own study and files, each trial its seeds on JointReshape (no shapes), the base
    from the JointReshape entry of the config, the summary's column the task's."""
    calls: list[tuple[int, str, int, str]] = []
    envs: list[str] = []

    def fake_train(agent: str, shape: str, steps: int, seed: int, out: Path, cfg: dict, env_id: str) -> int:
        calls.append((int(out.parent.name.removeprefix("trial")), shape, seed, repr(cfg)))
        envs.append(env_id)
        return seed

    tasks: list[str] = []

    def fake_validation(model: int, shape: None, task: search.SearchTask) -> list[tuple[float, bool]]:
        tasks.append(task.key)
        return [(10.0 ** (-2 + model), True)] * 6  # rad²: 0.01 and 0.1 by seed, both above the floor

    monkeypatch.setattr(search, "_train", fake_train)
    monkeypatch.setattr(search, "validation_episodes", fake_validation)
    study = search.run("ppo", 2, None, results=tmp_path, workdir=tmp_path / "w", task="joint")
    assert study.study_name == f"ppo-joint-v{search.SEARCH_VERSION}"
    assert (tmp_path / "ppo_joint_search.db").is_file() and not (tmp_path / "ppo_search.db").exists()
    assert set(envs) == {"rds_gym/JointReshape-v0"} and set(tasks) == {"joint"}
    assert [(n, shape, seed) for n, shape, seed, _ in calls] == [
        (n, None, seed) for n in (0, 1) for seed in search.TRIAL_SEEDS
    ]
    joint_base = search.base_config("ppo", "rds_gym/JointReshape-v0")
    assert study.trials[0].params == search.base_params("ppo", joint_base) != search.base_params("ppo")
    assert study.trials[0].value == pytest.approx(np.mean([-2.0 + s for s in search.TRIAL_SEEDS]))
    md = (tmp_path / f"ppo_joint_search_v{search.SEARCH_VERSION}.md").read_text()
    assert "JointReshape SEA (median) / success" in md and "--env joint" in md and "Trapezoid" not in md
    number, _, overrides = search.best_config("ppo", tmp_path, task="joint")
    assert number in (0, 1) and "env_kwargs" not in overrides  # train() keeps the entry's observation
    with pytest.raises(ValueError, match="has none"):
        search.run("ppo", 1, None, results=tmp_path, shapes=("Sine",), task="joint")
    with pytest.raises(ValueError, match="search task"):
        search.get_task("lasa2")


def test_the_joint_validation_starts_are_perturbed_training_starts() -> None:
    """JointReshape's validation episodes: the 3 training demonstrations' starts under the task's start
    noise and the validation seeds (no two alike, none a clean start); the SEA floor is rad²'s."""
    from rds_gym.agents.references import make_reference_agent
    from rds_gym.envs import task_spec

    agent = make_reference_agent("base-ds", task_spec("rds_gym/JointReshape-v0"))
    episodes = search.validation_episodes(agent, None, "joint")
    assert len(episodes) == len(search.VALIDATION_DEMOS) * len(search.VALIDATION_SEEDS)
    seas = [sea for sea, _ in episodes]
    assert len(set(np.round(seas, 9))) == len(seas) and all(0.05 < s < 1.0 for s in seas)  # rad², base DS
    assert search.episode_cost(1e-5, True, search.TASKS["joint"].sea_floor) == pytest.approx(-3.0)
    assert search.episode_cost(0.5, False, search.TASKS["joint"].sea_floor) == pytest.approx(
        np.log10(0.5) + 1
    )


def test_the_joint_bases_observe_the_skill_tracks_information() -> None:
    """The JointReshape entries the joint studies start from observe a training reference, never the
    scored one (the skill track's rule)."""
    from rds_gym.envs import observed_information

    for agent in ("ppo", "sac"):
        kw = search.base_config(agent, "rds_gym/JointReshape-v0").get("env_kwargs")
        assert observed_information(kw, (0, 1, 2)) == ("state", "goal", "time", "training reference")
