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
    from rds_gym.agents.training import train

    out = tmp_path_factory.mktemp("tiny") / "agent"
    train("ppo", LASA, "Angle", 64, 0, out, config=TINY, eval_starts="none")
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


# -- 2. nothing a user saved is lost ---------------------------------------------------------------------
REPO = Path(__file__).resolve().parents[1]
COMMITTED = REPO / "results" / "bench"
SAVED = ("summary.md", "episodes.csv", "curves.csv")


def _committed_looking(
    dst: Path, runs: tuple[str, ...] = ("DMP_LasaDraw-v0_Angle_s0", "ppo_LasaDraw-v0_Angle_s0_1000000")
) -> Path:
    """A bench folder as the committed one: its summary.md / CSVs (written by ``rds-gym bench``,
    before summaries stated their grid) and a few of its run records."""
    (dst / "runs").mkdir(parents=True)
    for name in SAVED:
        shutil.copy(COMMITTED / name, dst / name)
    for stem in runs:
        shutil.copy(COMMITTED / "runs" / f"{stem}.json", dst / "runs" / f"{stem}.json")
    return dst


def _bytes(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


@pytest.mark.parametrize(
    "extra",
    [
        ["--summary-only", "--timesteps", "1000"],
        ["--part", "ds", "--timesteps", "1000"],
        ["--summary-only", "--quick"],
        ["--part", "learned", "--agents", "ppo", "--shapes", "Angle", "--seeds", "0", "--timesteps", "64"],
    ],
)
def test_a_run_of_another_grid_never_rewrites_saved_results(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], extra: list[str]
) -> None:
    from rds_gym import cli

    out = _committed_looking(tmp_path / "bench")
    before = _bytes(out)
    monkeypatch.chdir(tmp_path)
    assert (
        cli.main(["bench", "--track", "offsets", *extra, "--out", str(out), "--no-figures", "--no-progress"])
        == 2
    )
    err = capsys.readouterr().err
    assert "summary.md" in err and "--overwrite" in err and "Nothing was run or written" in err
    assert _bytes(out) == before
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(
        f"{s}.json" for s in ("DMP_LasaDraw-v0_Angle_s0", "ppo_LasaDraw-v0_Angle_s0_1000000")
    )


def test_the_same_grid_rebuilds_and_overwrite_replaces(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from rds_gym import cli
    from rds_gym.bench.summary import read_grid

    out = _committed_looking(tmp_path / "bench")
    monkeypatch.chdir(tmp_path)
    argv = [
        "bench",
        "--track",
        "offsets",
        "--out",
        str(out),
        "--no-figures",
        "--no-progress",
        "--summary-only",
    ]
    assert read_grid(out / "summary.md") == ("offsets-v1", None)  # from its "Written by" line
    assert cli.main(argv) == 0  # the grid that wrote it: rebuilt
    assert "Grid: protocol `offsets-v1`, learned budget the grid's own" in (out / "summary.md").read_text()
    assert cli.main([*argv, "--timesteps", "1000"]) == 2
    assert cli.main([*argv, "--timesteps", "1000", "--overwrite"]) == 0
    assert read_grid(out / "summary.md") == ("offsets-v1", 1000)
    capsys.readouterr()


def test_results_of_unknown_grid_are_not_replaced(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from rds_gym import cli

    out = tmp_path / "mine"
    out.mkdir()
    (out / "summary.md").write_text("# my own notes\n")
    (out / "episodes.csv").write_text("agent,sea\nmine,1\n")
    before = _bytes(out)
    monkeypatch.chdir(tmp_path)
    argv = [
        "bench",
        "--track",
        "offsets",
        "--quick",
        "--agents",
        "DMP",
        "--shapes",
        "Angle",
        "--out",
        str(out),
    ]
    assert cli.main([*argv, "--summary-only", "--no-figures", "--no-progress"]) == 2
    assert "cannot be told" in capsys.readouterr().err
    assert _bytes(out) == before


def test_the_full_results_are_found_from_any_working_directory(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from rds_gym import cli
    from rds_gym.bench import command

    checkout = tmp_path / "checkout" / "results"
    (checkout / "bench").mkdir(parents=True)
    monkeypatch.setattr(command, "PACKAGE_RESULTS", checkout)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    (elsewhere / "link").symlink_to(checkout)
    parser = cli.build_parser()
    for target in (checkout / "bench", elsewhere / "link" / "bench", Path("../checkout/results/bench")):
        with pytest.raises(cli.UsageError, match="must not write over"):
            command.select_jobs(
                parser.parse_args(["bench", "--track", "offsets", "--agents", "DMP", "--out", str(target)])
            )
    _, out, _ = command.select_jobs(
        parser.parse_args(["bench", "--track", "offsets", "--agents", "DMP", "--out", "mine"])
    )
    assert out == Path("mine")


def test_records_of_other_grids_are_counted_not_dropped_silently(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from rds_gym import cli
    from rds_gym.bench.runner import Job

    out = _committed_looking(tmp_path / "bench")
    for seed in range(3):  # a user's own runs at another budget, beside the grid's
        record = json.loads((out / "runs" / "ppo_LasaDraw-v0_Angle_s0_1000000.json").read_text())
        record["job"].update(seed=seed, timesteps=1234)
        record["job_id"] = Job(**record["job"]).job_id
        (out / "runs" / f"{record['job_id']}.json").write_text(json.dumps(record))
    monkeypatch.chdir(tmp_path)
    argv = [
        "bench",
        "--track",
        "offsets",
        "--out",
        str(out),
        "--no-figures",
        "--no-progress",
        "--summary-only",
    ]
    assert cli.main(argv) == 0
    captured = capsys.readouterr()
    assert "3 valid run record(s)" in captured.err and "2 counted, 5 valid on disk" in captured.err
    assert "another budget (1234 steps" in captured.err
    text = (out / "summary.md").read_text()
    assert "## Records of other grids (3: not counted above)" in text
    assert "ppo_LasaDraw-v0_Angle_s2_1234" in text
    assert "from the 2 run records" in text


# -- 3. outputs are never written through a symlink they did not create ----------------------------------
def test_atomic_writes_refuse_a_symlink(tmp_path: Path) -> None:
    from rds_gym import validation
    from rds_gym.persistence import atomic_write_bytes

    precious = tmp_path / "precious.txt"
    precious.write_text("mine")
    link = tmp_path / "summary.md"
    link.symlink_to(precious)
    with pytest.raises(validation.SymlinkError, match="symbolic link"):
        atomic_write_bytes(link, b"overwritten")
    assert precious.read_text() == "mine" and link.is_symlink()
    (tmp_path / "linked_dir").symlink_to(tmp_path / "real_dir", target_is_directory=True)
    (tmp_path / "real_dir").mkdir()
    atomic_write_bytes(tmp_path / "linked_dir" / "ok.txt", b"ok")  # a linked folder is fine
    assert (tmp_path / "real_dir" / "ok.txt").read_bytes() == b"ok"


@pytest.mark.parametrize("name", ["summary.md", "episodes.csv", "runs/DMP_LasaDraw-v0_Angle_s0.json"])
def test_bench_refuses_a_symlinked_output_before_running(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], name: str
) -> None:
    from rds_gym import bench, cli

    precious = tmp_path / "precious.txt"
    precious.write_text("mine")
    out = tmp_path / "bench"
    (out / "runs").mkdir(parents=True)
    (out / name).symlink_to(precious)
    ran: list[object] = []
    monkeypatch.setattr(bench, "run_jobs", lambda *a, **k: ran.append(a) or [])
    argv = [
        "bench",
        "--track",
        "offsets",
        "--quick",
        "--agents",
        "DMP",
        "--shapes",
        "Angle",
        "--out",
        str(out),
        "--no-progress",
    ]
    assert cli.main([*argv, "--no-figures"]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert not ran and precious.read_text() == "mine"


def test_record_refuses_a_symlinked_out(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from rds_gym import cli

    precious = tmp_path / "precious.gif"
    precious.write_bytes(b"mine")
    (tmp_path / "run.gif").symlink_to(precious)
    argv = ["record", "--agent", "DMP", "--shape", "Angle", "--out", str(tmp_path / "run.gif")]
    assert cli.main(argv) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert precious.read_bytes() == b"mine"


@pytest.mark.parametrize("command", ["evaluate", "score"])
@pytest.mark.parametrize("kind", ["file", "fifo", "symlink"])
def test_evaluate_and_score_refuse_a_bad_out_before_evaluating(
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
    command: str,
    kind: str,
) -> None:
    import os

    from rds_gym import cli

    def never(*args: object, **kwargs: object) -> None:
        raise AssertionError("the agent was loaded before --out was checked")

    monkeypatch.setattr(cli, "_load_cli_agent", never)
    precious = tmp_path / "passwd"
    precious.write_text("root:x:0:0")
    out = tmp_path / "out"
    if kind == "file":
        out = precious
    elif kind == "fifo":
        os.mkfifo(out)
    else:
        out.mkdir()
        written = "summary.md" if command == "evaluate" else "score.md"
        (out / written).symlink_to(precious)
    argv = [command, "--agent", "DMP", "--shape", "Angle", "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "--out" in err and "nothing was run" in err
    assert precious.read_text() == "root:x:0:0"
