"""The zoo recipe (``rds-gym zoo``, :mod:`rds_gym.agents.zoo`) trains the bench's agent.

rl-baselines3-zoo's ``--env-kwargs`` replaces a config entry's ``env_kwargs``; ``rds-gym zoo`` merges
them over it. The end-to-end test trains 256 steps both ways (the zoo through ``rds-gym zoo``, the
bench through its own learned-job path) and compares what the two agents observe and act in.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import gymnasium as gym
import pytest

import rds_gym  # noqa: F401
from rds_gym.agents import zoo
from rds_gym.agents.config import CONFIG_DIR, load_entry

LASA = "rds_gym/LasaDraw-v0"
FAST = {"n_envs": 1, "n_steps": 128, "batch_size": 64, "n_epochs": 1}
"""Only the learner's speed: none of these changes the environment, its spaces or the policy's."""


def _env_kwargs_of(argv: list[str]) -> dict[str, Any]:
    """What ``rl_zoo3.train`` would read from ``argv``'s ``--env-kwargs`` (its ``eval``)."""
    i = argv.index("--env-kwargs") + 1
    items: list[str] = []
    while i < len(argv) and not argv[i].startswith("-"):
        items.append(argv[i])
        i += 1
    return {k: eval(v) for k, _, v in (item.partition(":") for item in items)}  # as the zoo does


def test_the_recipe_merges_the_command_line_over_the_config_env_kwargs() -> None:
    config = load_entry(CONFIG_DIR / "ppo.yml", LASA)["env_kwargs"]
    assert {"demos", "reference_offsets"} <= set(config)  # what the plain zoo command drops
    argv, merged = zoo.zoo_argv(["--algo", "ppo", "--env-kwargs", "shape:'Sshape'", "-n", "1000"])
    assert merged == {**config, "shape": "Sshape"}
    assert _env_kwargs_of(argv) == merged
    assert argv[argv.index("--conf-file") + 1] == str(CONFIG_DIR / "ppo.yml")  # the package's file
    assert "rds_gym" in argv[argv.index("--gym-packages") + 1 :]
    assert argv[-2:] == ["-n", "1000"]  # the zoo's own arguments pass through
    # the command line overrides what it names, and only that
    _, merged = zoo.zoo_argv(["--env-kwargs", "shape:'Angle'", "start_noise:0.5", "demos:[0, 1]"])
    assert merged == {**config, "shape": "Angle", "start_noise": 0.5, "demos": [0, 1]}
    # JointReshape's entry has its own env_kwargs (its training reference)
    _, merged = zoo.zoo_argv(["--env", "rds_gym/JointReshape-v0"])
    assert merged == load_entry(CONFIG_DIR / "ppo.yml", "rds_gym/JointReshape-v0")["env_kwargs"]
    # an entry without env_kwargs (TQC's JointReshape one) gets the command line's alone
    _, merged = zoo.zoo_argv(["--algo", "tqc", "--env", "rds_gym/JointReshape-v0"])
    assert merged == {}


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["--env-kwargs", "shape:Sshape"], "shape:\"'Sshape'\""),
        (["--env-kwargs", "shape"], "key:value"),
        (["--env-kwargs", "shape:__import__('os')"], "Python literal"),
        (["--env-kw", "shape:'Sshape'"], "in full"),
        (["--hyperparams", "env_kwargs:dict(shape='Sshape')"], "would replace"),
        (["--conf-file", "rds_gym/agents/configs/ppo.py"], "YAML"),
    ],
)
def test_the_recipe_refuses_what_would_drop_or_run_something(argv: list[str], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        zoo.zoo_argv(argv)


def test_the_recipe_names_a_missing_config(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="--algo a2c: pass --conf-file"):
        zoo.zoo_argv(["--algo", "a2c"])
    with pytest.raises(FileNotFoundError, match="no config file"):
        zoo.zoo_argv(["--conf-file", str(tmp_path / "none.yml")])


def test_the_zoo_trained_agent_is_the_bench_agent(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    pytest.importorskip("rl_zoo3")
    from rds_gym import cli
    from rds_gym.agents import training
    from rds_gym.agents.loading import load_agent, read_zoo_yaml
    from rds_gym.bench import runner

    # the zoo, through the documented command (256 steps)
    fast = [f"{k}:{v}" for k, v in FAST.items()]
    argv = [
        "zoo", "--algo", "ppo", "--env", LASA, "--conf-file", str(CONFIG_DIR / "ppo.yml"),
        "--env-kwargs", "shape:'Sshape'", "-n", "256", "--hyperparams", *fast, "-f", str(tmp_path / "logs"),
        "--seed", "0", "--eval-freq", "-1", "--log-interval", "-1", "--vec-env", "dummy", "--device", "cpu",
    ]  # fmt: skip
    assert cli.main(argv) == 0, capsys.readouterr().err
    assert "rds-gym zoo: env_kwargs" in capsys.readouterr().out
    folder = tmp_path / "logs" / "ppo" / "rds_gym-LasaDraw-v0_1"
    zoo_agent = load_agent(folder)

    # the bench's own learned job (its train call, at the same learner speed-ups, no evaluations)
    fast_train = functools.partial(training.train, config=dict(FAST), eval_starts="none")
    monkeypatch.setattr(training, "train", fast_train)
    job = runner.Job("ppo", LASA, "Sshape", seed=0, timesteps=256)
    bench_agent, info = runner._train_learned(job, tmp_path / "bench")
    assert info["env_samples"] >= 256

    assert zoo_agent.meta["env_kwargs"] == bench_agent.meta["env_kwargs"]
    assert zoo_agent.shape == bench_agent.shape == "Sshape"
    assert zoo_agent.model.observation_space == bench_agent.model.observation_space
    assert zoo_agent.model.action_space == bench_agent.model.action_space
    assert zoo_agent.observation_kwargs == bench_agent.observation_kwargs
    assert (zoo_agent.normalizer is None) == (bench_agent.normalizer is None)
    # the run's own record of what it trained in (the zoo's args.yml), and the same training wrapper
    config = read_zoo_yaml(folder / "rds_gym-LasaDraw-v0" / "args.yml")
    assert config["env_kwargs"] == bench_agent.meta["env_kwargs"]
    entry = load_entry(CONFIG_DIR / "ppo.yml", LASA)
    assert bench_agent.meta["config"]["env_wrapper"] == entry["env_wrapper"]

    # the plain zoo command with only the shape (the replaced env_kwargs) observes something else:
    # the comparison above can fail
    with gym.make(LASA, shape="Sshape") as dropped:
        assert dropped.observation_space != bench_agent.model.observation_space
