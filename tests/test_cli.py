"""The command line: one-line errors with exit status 2, partial runs never overwrite full results."""

import os

import pytest

from rds_gym import cli


def run(capsys, *argv):
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:  # argparse's own errors
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def test_partial_reproduce_goes_to_a_separate_directory(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, _ = run(capsys, "reproduce", "spurious", "--no-figures")
    assert code == 0 and (tmp_path / "results/paper/spurious.csv").exists()
    code, out, _ = run(capsys, "reproduce", "accuracy", "--shapes", "Angle", "--no-figures")
    assert code == 0
    assert (tmp_path / "results/partial/accuracy.csv").exists()
    assert not (tmp_path / "results/paper/accuracy.csv").exists()


@pytest.mark.parametrize(
    "argv,message",
    [
        (("replay", "--shape", "Gshape"), "unknown LASA shape"),
        (("replay", "CartPole-v1"), "unknown environment"),
        (("replay", "--render", "human", "--out", "f.png"), "cannot be combined"),
        (("replay", "--out", "/nonexistent/dir/f.png"), "does not exist"),
        (("replay", "rds_gym/JointReshape-v0", "--shape", "GShape"), "has no shapes"),
        (("evaluate", "--agent", "Linear+PPO", "--shape", "Angle"), "neither a registered method"),
        (("bench", "--backend", "ray", "--address", "127.0.0.1:1", "--out", "x"), "no Ray cluster"),
        (("train", "ppo", "--shape", "Angle", "--timesteps", "0", "--out", "x"), "positive integer"),
    ],
)
def test_errors_are_one_line(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert message in err and "Traceback" not in err


def test_replay_and_evaluate(tmp_path, capsys):
    frame = tmp_path / "f.png"
    code, out, _ = run(capsys, "replay", "--shape", "Angle", "--out", str(frame))
    assert code == 0 and frame.stat().st_size > 0 and "success True" in out
    code, out, _ = run(capsys, "evaluate", "--agent", "Linear+RDS", "--shape", "Angle", "--episodes", "7",
                       "--out", str(tmp_path / "ev"))  # fmt: skip
    assert code == 0 and "Linear+RDS" in out
    assert (tmp_path / "ev" / "episodes.csv").read_text().count("\n") == 8


def test_unwritable_out_is_refused(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o500)
    if os.access(ro, os.W_OK):  # running as root: permissions are not enforced
        pytest.skip("root ignores directory permissions")
    code, _, err = run(capsys, "replay", "--out", str(ro / "f.png"))
    assert code == 2 and "permission denied" in err


def test_bench_takes_its_joint_space_jobs_by_name_other_commands_do_not() -> None:
    from rds_gym.bench import command as bench_command

    parser = cli.build_parser()
    jobs, _, _ = bench_command.select_jobs(
        parser.parse_args(["bench", "--track", "skill", "--part", "ds", "--shapes", "JointReshape"])
    )
    assert jobs and all(j.env_id == "rds_gym/JointReshape-v0" for j in jobs)
    with pytest.raises(SystemExit):
        cli.main(["replay", "--shape", "JointReshape"])
