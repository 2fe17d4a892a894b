"""A plain stable-baselines3 archive (``model.save``) is an agent: loaded without unpickling anything,
acting as the original model does; archives that would need a pickle or name an import are refused."""

from __future__ import annotations

import base64
import json
import pickle
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rds_gym  # noqa: F401  (registers the environments)
from rds_gym.agents.files import AgentFileError, UnsafeAgentError
from rds_gym.agents.loading import load_agent

LASA = "rds_gym/LasaDraw-v0"


def _observations(n: int = 64) -> np.ndarray:
    env = gym.make(LASA, shape="Angle")
    try:
        rng = np.random.default_rng(0)
        obs = [env.reset(seed=i)[0] for i in range(4)]
        low, high = env.observation_space.low, env.observation_space.high
        obs += [rng.uniform(low, high).astype(np.float32) for _ in range(n - 4)]
        return np.asarray(obs, dtype=np.float32)
    finally:
        env.close()


@pytest.fixture(scope="module")
def plain_ppo(tmp_path_factory: pytest.TempPathFactory) -> tuple[object, Path]:
    import torch
    from stable_baselines3 import PPO

    env = gym.make(LASA, shape="Angle")
    policy_kwargs = {"net_arch": [32, 32], "activation_fn": torch.nn.ReLU}
    model = PPO("MlpPolicy", env, n_steps=128, batch_size=64, n_epochs=2, seed=0, policy_kwargs=policy_kwargs)
    model.learn(256)
    env.close()
    path = tmp_path_factory.mktemp("plain") / "my_ppo.zip"
    model.save(path)
    return model, path


def _never_unpickle(monkeypatch: pytest.MonkeyPatch) -> None:
    import cloudpickle

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError("something was unpickled")

    monkeypatch.setattr(cloudpickle, "loads", refuse)
    monkeypatch.setattr(pickle, "loads", refuse)


def test_a_plain_ppo_archive_acts_as_the_model_without_unpickling(
    plain_ppo: tuple[object, Path], monkeypatch: pytest.MonkeyPatch
) -> None:
    model, path = plain_ppo
    obs = _observations()
    want, _ = model.predict(obs, deterministic=True)  # type: ignore[attr-defined]
    _never_unpickle(monkeypatch)
    agent = load_agent(path, shape="Angle")
    got, _ = agent.predict(obs, deterministic=True)
    assert agent.env_id == LASA and agent.shape == "Angle" and agent.variant == "sb3-ppo"
    assert got.shape == want.shape == (len(obs), 2)
    np.testing.assert_allclose(got, want, atol=1e-6)
    assert type(agent.model.policy.mlp_extractor.policy_net[1]).__name__ == "ReLU"  # the archive's own


def test_a_plain_sac_archive_acts_as_the_model(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from stable_baselines3 import SAC

    env = gym.make(LASA, shape="Angle")
    model = SAC("MlpPolicy", env, learning_starts=10, buffer_size=500, batch_size=32, seed=0,
                policy_kwargs={"net_arch": [32, 32]})  # fmt: skip
    model.learn(30)
    env.close()
    model.save(tmp_path / "my_sac.zip")
    obs = _observations()
    want, _ = model.predict(obs, deterministic=True)
    _never_unpickle(monkeypatch)
    agent = load_agent(tmp_path / "my_sac.zip", shape="Angle")
    assert agent.variant == "sb3-sac"
    np.testing.assert_allclose(agent.predict(obs)[0], want, atol=1e-6)


def _rewrite(src: Path, dst: Path, **entries: object) -> Path:
    with zipfile.ZipFile(src) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    data = json.loads(members["data"])
    data.update(entries)
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(dst, "w") as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)
    return dst


def _pickled(payload: bytes, **attrs: object) -> dict[str, object]:
    return {":type:": "<class 'function'>", ":serialized:": base64.b64encode(payload).decode(), **attrs}


def test_entries_that_would_be_unpickled_are_refused(
    plain_ppo: tuple[object, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _, path = plain_ppo
    marker = tmp_path / "ran"
    # a pickle that, loaded, would create the marker (os.system through the GLOBAL/REDUCE opcodes)
    payload = b"cos\nsystem\n(S'touch " + str(marker).encode() + b"'\ntR."
    _never_unpickle(monkeypatch)
    forged = _rewrite(path, tmp_path / "extra.zip", my_callback=_pickled(payload))
    with pytest.raises(UnsafeAgentError, match="my_callback"):
        load_agent(forged, shape="Angle")
    kwargs = _pickled(payload, net_arch=[32, 32], activation_fn="<class 'os.system'>")
    forged = _rewrite(path, tmp_path / "kwargs.zip", policy_kwargs=kwargs)
    with pytest.raises(UnsafeAgentError, match="activation_fn"):
        load_agent(forged, shape="Angle")
    assert not marker.exists()


@pytest.mark.parametrize("env", ["os:system", "CartPole-v1", "rdsgym_nothing:rds_gym/LasaDraw-v0", 3])
def test_an_env_entry_other_than_a_registered_id_is_refused(
    plain_ppo: tuple[object, Path], tmp_path: Path, env: object
) -> None:
    _, path = plain_ppo
    with pytest.raises(UnsafeAgentError, match="registered"):
        load_agent(_rewrite(path, tmp_path / "env.zip", env=env), shape="Angle")


def test_what_the_archive_cannot_say_is_asked_for_or_checked(
    plain_ppo: tuple[object, Path], tmp_path: Path
) -> None:
    _, path = plain_ppo
    with pytest.raises(AgentFileError, match="shape"):
        load_agent(path)  # a plain archive does not record its LASA shape
    with pytest.raises(AgentFileError, match="observation_space has shape"):
        load_agent(path, env_id="rds_gym/JointReshape-v0")
    other = _rewrite(
        path, tmp_path / "dqn.zip", policy_class={"__module__": "stable_baselines3.dqn.policies"}
    )
    with pytest.raises(AgentFileError, match="dqn"):
        load_agent(other, shape="Angle")


def test_the_cli_evaluates_and_scores_a_plain_archive(
    plain_ppo: tuple[object, Path], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:  # fmt: skip
    from rds_gym import cli
    from rds_gym.bench import score

    _, path = plain_ppo
    argv = [
        "evaluate",
        "--agent",
        str(path),
        "--shape",
        "Angle",
        "--episodes",
        "1",
        "--out",
        str(tmp_path / "ev"),
    ]
    assert cli.main(argv) == 0
    assert "my_ppo" in (tmp_path / "ev" / "summary.md").read_text()
    seen: list[tuple] = []

    def fake_score(agent: object, shape: str, env_id: str, **kwargs: object) -> object:
        seen.append((agent, shape, env_id))
        raise ValueError("scored elsewhere")

    monkeypatch.setattr(score, "score_agent", fake_score)
    assert cli.main(["score", "--agent", str(path), "--shape", "Angle"]) == 2
    ((agent, shape, env_id),) = seen
    assert agent.variant == "sb3-ppo" and shape == "Angle" and env_id == LASA
    capsys.readouterr()
