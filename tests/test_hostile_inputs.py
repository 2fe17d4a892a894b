"""Hostile files: nothing a file names is imported, nothing a user saved is overwritten, and
nothing a file declares is allocated or expanded before it is checked (the tracker's issue 36).

Each import test writes a throwaway module to ``tmp_path`` (on ``sys.path``) whose import creates a
marker file, names it in a file the way gymnasium would import it (``"<module>:rds_gym/LasaDraw-v0"``)
and checks the load is refused with :class:`~rds_gym.agents.files.UnsafeAgentError` while the module
is neither in ``sys.modules`` nor has created its marker.
"""

from __future__ import annotations

import json
import shutil
import sys
import uuid
import zipfile
from pathlib import Path

import pytest

import rds_gym  # noqa: F401  (registers the environments)

LASA = "rds_gym/LasaDraw-v0"
TINY = {"n_envs": 1, "n_steps": 64, "batch_size": 64, "n_epochs": 1}


# -- fixtures ----------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 64-step ppo agent (untrained: only its files matter here)."""
    from rds_gym.agents import ppo

    out = tmp_path_factory.mktemp("tiny") / "agent"
    ppo.train("ppo", LASA, "Angle", 64, 0, out, config=TINY, eval_starts="none")
    return out


class Bait:
    """A module that, imported, creates ``marker``: proof that a file chose what got imported."""

    def __init__(self, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
        self.name = f"rdsgym_bait_{uuid.uuid4().hex[:10]}"
        self.marker = tmp_path / f"{self.name}.imported"
        (tmp_path / f"{self.name}.py").write_text(
            f"from pathlib import Path\nPath({str(self.marker)!r}).write_text('imported')\n"
        )
        monkeypatch.syspath_prepend(str(tmp_path))

    def check_not_imported(self) -> None:
        assert self.name not in sys.modules
        assert not self.marker.exists()


@pytest.fixture
def bait(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Bait:
    return Bait(tmp_path, monkeypatch)


def _copy_agent(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst, ignore=shutil.ignore_patterns("best", "checkpoints", "tb"))
    return dst


def _set_data(model_zip: Path, **entries: object) -> None:
    """Set entries of an SB3 archive's ``data`` member (plain JSON values, as a forger would)."""
    with zipfile.ZipFile(model_zip) as zf:
        members = {n: zf.read(n) for n in zf.namelist()}
    data = json.loads(members["data"])
    data.update(entries)
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(model_zip, "w") as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)


def _env_values(bait: Bait) -> list[object]:
    return [f"{bait.name}:rds_gym/LasaDraw-v0", "os:system", "this:x", f"{bait.name}:x", "CartPole-v1", 3]


# -- 1. no file names what gets imported ----------------------------------------------------------------
@pytest.mark.parametrize("key", ["env", "env_id"])
@pytest.mark.parametrize("which", range(6))
def test_model_zip_naming_an_env_is_refused_before_sb3(
    tiny: Path, tmp_path: Path, bait: Bait, which: int, key: str
) -> None:
    from stable_baselines3 import PPO

    from rds_gym.agents.files import UnsafeAgentError, load_sb3_model
    from rds_gym.agents.learned import LearnedAgent

    value = _env_values(bait)[which]
    agent_dir = _copy_agent(tiny, tmp_path / "a")
    _set_data(agent_dir / "model.zip", **{key: value})
    had_this = "this" in sys.modules
    good = LearnedAgent.load(tiny)
    for trust in (False, True):  # trust allows pickles, never a file choosing an import
        with pytest.raises(UnsafeAgentError, match="not one of rds-gym's registered environments"):
            load_sb3_model(
                agent_dir / "model.zip", PPO, good.model.observation_space, good.model.action_space,
                {"policy_kwargs": {}}, trust=trust,
            )  # fmt: skip
        with pytest.raises(UnsafeAgentError, match=key):
            LearnedAgent.load(agent_dir, trust=trust)
    bait.check_not_imported()
    assert had_this or "this" not in sys.modules


def test_a_registered_env_in_the_data_is_tolerated_and_never_made(tiny: Path, tmp_path: Path) -> None:
    from rds_gym.agents.learned import LearnedAgent

    agent_dir = _copy_agent(tiny, tmp_path / "a")
    _set_data(agent_dir / "model.zip", env=LASA)
    agent = LearnedAgent.load(agent_dir)
    assert agent.model.env is None


def test_every_loading_path_refuses_an_importing_env(
    tiny: Path, tmp_path: Path, bait: Bait, capsys: pytest.CaptureFixture[str]
) -> None:
    """load_agent (``rds-gym evaluate``), ``python -m rds_gym.bench.diagnose`` and ``train --resume``."""
    from rds_gym import cli
    from rds_gym.agents import load_agent
    from rds_gym.agents.files import UnsafeAgentError
    from rds_gym.agents.training import train
    from rds_gym.bench import diagnose

    agent_dir = _copy_agent(tiny, tmp_path / "a")
    _set_data(agent_dir / "model.zip", env=f"{bait.name}:rds_gym/LasaDraw-v0")
    with pytest.raises(UnsafeAgentError):
        load_agent(agent_dir)
    with pytest.raises(UnsafeAgentError):
        load_agent(agent_dir / "agent.json", trust=True)
    with pytest.raises(UnsafeAgentError):
        diagnose.main([str(agent_dir)])
    with pytest.raises(UnsafeAgentError):
        train("ppo", LASA, None, 128, 0, tmp_path / "resumed", resume_from=agent_dir)
    assert not (tmp_path / "resumed").exists()
    assert cli.main(["evaluate", "--agent", str(agent_dir), "--episodes", "1", "--trust"]) == 2
    assert "not one of rds-gym's registered environments" in capsys.readouterr().err
    bait.check_not_imported()


def test_agent_json_naming_an_importing_env_is_refused(tiny: Path, tmp_path: Path, bait: Bait) -> None:
    from rds_gym.agents import load_agent
    from rds_gym.agents.files import UnsafeAgentError

    agent_dir = _copy_agent(tiny, tmp_path / "a")
    meta = json.loads((agent_dir / "agent.json").read_text())
    (agent_dir / "agent.json").write_text(json.dumps({**meta, "env_id": f"{bait.name}:rds_gym/LasaDraw-v0"}))
    with pytest.raises(UnsafeAgentError, match="module"):
        load_agent(agent_dir, trust=True)
    bait.check_not_imported()


def _zoo_run(tiny: Path, root: Path, args: dict, config: dict) -> Path:
    """An rl-baselines3-zoo run folder ``logs/ppo/<env>_1`` holding the tiny agent's archive."""
    name = "rds_gym-LasaDraw-v0"
    folder = root / "logs" / "ppo" / f"{name}_1"
    (folder / name).mkdir(parents=True)
    shutil.copy(tiny / "model.zip", folder / f"{name}.zip")
    import yaml  # type: ignore[import-untyped]

    (folder / name / "config.yml").write_text(yaml.safe_dump(config))
    (folder / name / "args.yml").write_text(yaml.safe_dump(args))
    return folder


@pytest.mark.parametrize(
    "field", ["args-env", "args-env-dict", "env_wrapper", "env_wrapper-kwargs", "env_wrapper-list"]
)
def test_zoo_files_naming_a_module_are_refused(tiny: Path, tmp_path: Path, bait: Bait, field: str) -> None:
    from rds_gym.agents import load_agent
    from rds_gym.agents.files import UnsafeAgentError

    evil = f"{bait.name}:rds_gym/LasaDraw-v0"
    args: dict = {"algo": "ppo", "env": LASA, "seed": 0}
    config: dict = {"n_steps": 64, "batch_size": 64, "n_epochs": 1, "policy": "MlpPolicy", "normalize": False}
    if field == "args-env":
        args["env"] = evil
    elif field == "args-env-dict":
        args["env"] = {"gym_id": evil}
    elif field == "env_wrapper":
        config["env_wrapper"] = f"{bait.name}.Wrapper"
    elif field == "env_wrapper-kwargs":
        config["env_wrapper"] = [{f"{bait.name}:Wrapper": {"x": 1}}]
    else:
        config["env_wrapper"] = [f"{bait.name}.Wrapper"]
    folder = _zoo_run(tiny, tmp_path, args, config)
    with pytest.raises(UnsafeAgentError, match="registered environments|imports no class"):
        load_agent(folder, trust=True)
    bait.check_not_imported()


@pytest.mark.parametrize("key", ["env_wrapper", "callback", "vec_env_wrapper"])
def test_a_config_naming_a_class_is_refused(tmp_path: Path, bait: Bait, key: str) -> None:
    from stable_baselines3 import PPO

    from rds_gym import validation
    from rds_gym.agents.config import load_entry, resolve

    cfg = tmp_path / "hostile.yml"
    cfg.write_text(f"default:\n  n_steps: 64\n  {key}: {bait.name}.Thing\n")
    entry = load_entry(cfg, LASA)
    with pytest.raises(validation.UnsafeFileError, match=bait.name):
        resolve(entry, PPO)
    bait.check_not_imported()


def test_ds_agent_file_naming_an_importing_env_is_refused(tmp_path: Path, bait: Bait) -> None:
    from rds_gym import validation
    from rds_gym.agents.ds_agent import _spec_from_header

    header = {
        "env_id": f"{bait.name}:rds_gym/LasaDraw-v0", "shape": "Angle", "dim": 2, "control_dt": 0.025,
        "max_speed": 1.0, "position_slice": [0, 2], "goal": [0.0, 0.0],
    }  # fmt: skip
    with pytest.raises(validation.UnsafeFileError, match="module"):
        _spec_from_header(header)
    bait.check_not_imported()
