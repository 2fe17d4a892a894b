"""The bench: jobs, the resumable store, failures recorded, backends (local processes, Ray), summaries,
misuse (unknown names, subsets, full disks, copied / edited / malformed records, FIFOs, signals)."""

import errno
import json
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

from rds_gym import bench, cli, validation
from rds_gym.bench import command as bench_command
from rds_gym.bench import figures, runner
from rds_gym.bench import summary as summary_module
from rds_gym.bench.runner import (
    Job,
    RecordError,
    StoreError,
    check_ray_address,
    check_record,
    load_records,
    run_jobs,
)
from rds_gym.bench.summary import write_summary
from rds_gym.bench.tables import agent_table, episode_rows, glance_table
from rds_gym.protocol import Protocol

LASA = "rds_gym/LasaDraw-v0"


def fake_record(job: Job, out: str) -> dict:
    """A valid record without fitting anything (two clean episodes)."""
    eps = [
        {"demo": d, "condition": "clean", "split": "seen" if d < 3 else "held-out", "success": True,
         "success_loose": True, "stalled": False, "sea": 100.0 + d, "sea_floor": 30.0, "shape_error": 10.0,
         "final_distance": 0.5, "time_to_goal": 3.0, "steps": 100, "return": -1.0}
        for d in (0, 4)
    ]  # fmt: skip
    return {"job": asdict(job), "job_id": job.job_id, "kind": job.kind, "status": "ok", "env_samples": 0,
            "train_seconds": 0.1, "curve": [], "episodes": eps, "wall_clock_s": 0.1}  # fmt: skip


def test_grids():
    quick = bench.grid_jobs(bench.QUICK)
    assert {j.agent for j in quick if j.kind == "learned"} == {"ppo", "bc-ppo", "residual-ppo", "bc"}
    assert any(j.env_id.endswith("JointReshape-v0") for j in quick)
    full = bench.grid_jobs(bench.FULL)
    ds = [j for j in full if j.kind == "ds" and j.env_id == LASA]
    assert len({j.shape for j in ds}) == 26
    ppo = [j for j in full if j.kind == "learned" and j.env_id == LASA]
    from rds_gym.agents.variant import variant_names

    offsets_variants = [v for v in variant_names() if not v.startswith("rds-")]  # rds-*: the skill track's
    assert len(ppo) == len(offsets_variants) * 4 * 5 and all(j.timesteps >= 200_000 for j in ppo)
    # per-agent budgets: the PPO family runs until its curves flatten (1 M), the SAC family keeps
    # 200 k
    budget = {j.agent: j.timesteps for j in ppo}
    assert {budget[a] for a in ("ppo", "bc-ppo", "residual-ppo", "bc-ppo-kl")} == {1_000_000}
    assert budget["sac"] == budget["sac-demo"] == budget["residual-sac"] == 200_000
    assert not [j for j in full if j.env_id == bench.grid.JOINT and j.kind == "learned"]  # the skill track's
    assert {j.timesteps for j in bench.grid_jobs(bench.FULL, timesteps=7) if j.kind == "learned"} == {7}
    assert {j.agent for j in ppo} == set(offsets_variants)  # the variants this track ran
    assert "GP+CLFDM+RDS" not in {j.agent for j in ds}  # left out, with its reason
    assert {j.shape for j in ppo} == set(bench.TEST_SHAPES)
    assert len({j.job_id for j in full}) == len(full)
    assert {j.protocol for j in full} == {bench.FULL.protocol.name}


def test_local_run_is_resumable_and_records_failures(tmp_path):
    joint = Job("Linear+RDS", "rds_gym/JointReshape-v0", None)
    jobs = [Job("Linear+RDS", LASA, "Trapezoid"), Job("No+Such", LASA, "Trapezoid"), joint]
    seen = []
    records = run_jobs(jobs, tmp_path, workers=1, progress=lambda i, n, r: seen.append((i, n, r["status"])))
    status = {r["job_id"]: r["status"] for r in records}
    assert status[jobs[0].job_id] == "ok" and status[jobs[1].job_id] == "error"
    assert "unknown method" in next(r for r in records if r["status"] == "error")["error"]
    assert seen[-1][:2] == (3, 3)
    ok = next(r for r in records if r["status"] == "ok" and r["job"]["shape"] == "Trapezoid")
    assert len(ok["episodes"]) == 7  # a shape off the test list: the 7 clean starts only
    assert {e["split"] for e in ok["episodes"]} == {"seen", "held-out"}
    ok = next(r for r in records if r["job_id"] == joint.job_id)
    conditions = ("clean", "noise", "push", "hold")  # each from JointReshape's seven starts
    assert [e["condition"] for e in ok["episodes"]] == [c for c in conditions for _ in range(7)]
    assert ok["episodes"][-1]["stalled"] is None  # held by force: not scored
    # a rerun skips the finished job and retries only the failed one
    again = run_jobs(jobs, tmp_path, workers=1)
    assert [r["job_id"] for r in again] == [jobs[1].job_id]
    rows = episode_rows(load_records(tmp_path))
    table = agent_table(rows, LASA)
    assert table[0]["agent"] == "Linear+RDS" and table[0]["success"] == 1.0
    est, lo, hi = table[0]["sea_seen_ci"]
    assert lo <= est <= hi
    md = write_summary(load_records(tmp_path), tmp_path, "test")
    figures.write_all(load_records(tmp_path), rows, tmp_path)
    text = md.read_text()
    assert "Linear+RDS" in text and "Failed runs" in text and "No+Such" in text
    assert "from the 3 run records in `runs/`" in text  # the whole store, not only the last command
    # Trapezoid's 7 clean episodes, JointReshape's 7 starts x 4 conditions, the header
    assert (tmp_path / "episodes.csv").read_text().count("\n") == 7 + 4 * 7 + 1
    assert (tmp_path / "curves.csv").read_text().startswith("agent,shape,seed,env_steps,sea,success")
    assert (tmp_path / "paths_Trapezoid.png").exists() and (tmp_path / "bars_LasaDraw-v0.png").exists()
    assert (tmp_path / "headline_LasaDraw-v0.png").exists()


def test_offset_starts_are_where_the_protocol_says(tmp_path):
    from rds_gym.agents.ds_agent import DSAgent
    from rds_gym.bench.evaluate import CONDITIONS, evaluate_agent
    from rds_gym.envs import make, task_spec
    from rds_gym.protocol import offset_starts

    env = make(LASA, shape="Angle")
    spec = task_spec(env)
    env.close()
    agent = DSAgent.from_spec(spec, "Linear+RDS")
    proto = Protocol("test", offsets_mm=(0.0, 5.0), draws=2, offset_shapes=("Angle",))
    rows = evaluate_agent(agent, LASA, "Angle", conditions=CONDITIONS[:1], demos=(0, 1), protocol=proto)
    offs = [r for r in rows if r["condition"] == "offset"]
    assert len(offs) == 3 * (1 + 2) and {r["offset_mm"] for r in offs} == {0.0, 5.0}
    clean0 = next(r for r in rows if r["condition"] == "clean" and r["demo"] == 0)
    zero0 = next(r for r in offs if r["demo"] == 0 and r["offset_mm"] == 0.0)
    assert zero0["sea"] == clean0["sea"]
    # the offsets figure draws them (SEA and stall rate against the offset)
    table_rows = [
        {**r, "agent": "Linear+RDS", "kind": "ds", "env_id": LASA, "shape": "Angle", "seed": 0} for r in offs
    ]
    assert figures.offsets_figure(table_rows, LASA, tmp_path / "offsets.png") is not None
    assert (tmp_path / "offsets.png").stat().st_size > 10_000
    assert figures.offsets_figure([], LASA, tmp_path / "none.png") is None
    # the executed path starts at the demonstration's start plus the drawn offset (the arm is set exactly)
    env = make(LASA, shape="Angle")
    try:
        from rds_gym.agents.episodes import run_episode
        from rds_gym.bench.evaluate import start_with_offset

        delta = offset_starts("Angle", 2, 5.0, 2)[1]
        rec = run_episode(env, agent, 2, 0, start=start_with_offset(spec, 2, delta), score_stall=True)
        assert isinstance(rec["stalled"], bool)
        start = np.asarray(rec["path"][0])
        assert np.linalg.norm(start - (spec.starts[2] + delta)) < 0.05
        assert abs(np.linalg.norm(start - spec.starts[2]) - 5.0) < 0.05
        # the next reset without the option starts at the demonstration again
        _, info = env.reset(options={"demo": 2})
        assert np.linalg.norm(np.asarray(env.unwrapped.task.score.path[0]) - spec.starts[2]) < 0.05
    finally:
        env.close()


# -- issue 11 item 3: unknown names, subsets never over the full results ------------------------------
def test_unknown_agents_are_an_error_and_touch_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["bench", "--agents", "NoSuchAgent", "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown agent(s) NoSuchAgent" in err
    assert not (tmp_path / "results").exists()


def test_a_subset_writes_elsewhere(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    parser = cli.build_parser()
    jobs, out, command = bench_command.select_jobs(
        parser.parse_args(["bench", "--track", "offsets", "--agents", "DMP", "--shapes", "Angle"])
    )
    assert [j.job_id for j in jobs] == ["DMP_LasaDraw-v0_Angle_s0"]
    assert out == Path("results/partial/bench") and "--agents DMP --shapes Angle" in command
    _, out, _ = bench_command.select_jobs(parser.parse_args(["bench", "--track", "offsets"]))
    assert out == Path("results/bench")
    with pytest.raises(cli.UsageError, match="must not write over"):
        bench_command.select_jobs(
            parser.parse_args(["bench", "--track", "offsets", "--agents", "DMP", "--out", "results/bench"])
        )
    with pytest.raises(cli.UsageError, match="no bench job"):
        bench_command.select_jobs(
            parser.parse_args(["bench", "--track", "offsets", "--quick", "--agents", "GP+CLFDM"])
        )


def test_the_skill_track_is_the_default_and_quick_runs_both_tracks(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    parser = cli.build_parser()
    args = parser.parse_args(["bench"])
    assert bench_command.tracks_of(args) == ("skill",)
    jobs, out, command = bench_command.select_jobs(args)
    assert out == Path("results/skill") and command == "rds-gym bench --track skill"
    assert {j.protocol for j in jobs} == {bench.SKILL.protocol.name}
    # --quick without --track: the quick grids of both tracks, each into its own folder
    plans = bench_command.plans_of(parser.parse_args(["bench", "--quick"]))
    assert [(p.track, str(p.out), p.command) for p in plans] == [
        ("skill", "results/skill-quick", "rds-gym bench --track skill --quick"),
        ("offsets", "results/bench-quick", "rds-gym bench --track offsets --quick"),
    ]
    assert [{j.protocol for j in p.jobs} for p in plans] == [
        {bench.QUICK_SKILL.protocol.name},
        {bench.QUICK.protocol.name},
    ]
    (plan,) = bench_command.plans_of(parser.parse_args(["bench", "--quick", "--track", "offsets"]))
    assert plan.out == Path("results/bench-quick")
    # one --out for two tracks is refused, naming the way out; a selection one track lacks skips it
    with pytest.raises(
        cli.UsageError, match="each into its own folder.*add --track skill or --track offsets"
    ):
        bench_command.plans_of(parser.parse_args(["bench", "--quick", "--out", "mine"]))
    (plan,) = bench_command.plans_of(parser.parse_args(["bench", "--quick", "--agents", "DMP"]))
    assert plan.track == "offsets" and {j.agent for j in plan.jobs} == {"DMP"}
    assert "no bench job on the skill track" in capsys.readouterr().err
    with pytest.raises(bench_command.EmptySelection, match="skill track.*offsets track"):
        bench_command.plans_of(
            parser.parse_args(["bench", "--quick", "--agents", "ppo", "--shapes", "Snake"])
        )
    with pytest.raises(bench_command.EmptySelection, match="offsets track.*no teaching session on the teach"):
        bench_command.plans_of(
            parser.parse_args(["bench", "--quick", "--agents", "Linear+LMDS", "--shapes", "JointReshape"])
        )
    assert not (tmp_path / "results").exists()  # planning writes nothing


def test_the_teach_track_is_the_bench_s_from_the_command_line(tmp_path, monkeypatch):
    # The teach package sits above the bench: the command line adds its track (bench imports nothing
    # of it). --quick runs it after the two bench tracks; --track teach alone plans no bench job.
    from rds_gym.teach import command as teach_command

    monkeypatch.chdir(tmp_path)
    parser = cli.build_parser()
    args = parser.parse_args(["bench", "--quick"])
    assert bench_command.tracks_of(args) == ("skill", "offsets", "teach")
    assert bench_command.track_dir(args, "teach") == Path("results/teach-quick")
    assert [p.track for p in bench_command.plans_of(args)] == ["skill", "offsets"]
    teach_args = parser.parse_args(["bench", "--track", "teach"])
    assert bench_command.plans_of(teach_args) == [] and bench_command.other_tracks_of(teach_args) == ["teach"]
    quick_dmp = parser.parse_args(["bench", "--quick", "--agents", "DMP"])
    assert bench_command.other_tracks_of(quick_dmp) == ["teach"]
    assert bench_command.other_tracks_of(parser.parse_args(["bench", "--quick", "--agents", "ppo"])) == []
    assert bench_command.full_dir(teach_args) == teach_command.TEACH_OUT
    with pytest.raises(bench_command.EmptySelection, match="no learner of the teach track among ppo"):
        teach_command.bench_track(parser.parse_args(["bench", "--track", "teach", "--agents", "ppo"]))
    with pytest.raises(cli.UsageError, match="unknown agent.*Linear\\+RSD"):
        teach_command.bench_track(parser.parse_args(["bench", "--track", "teach", "--agents", "Linear+RSD"]))
    with pytest.raises(bench_command.EmptySelection, match="no teaching session"):
        teach_command.bench_track(
            parser.parse_args(
                ["bench", "--track", "teach", "--agents", "Linear+LMDS", "--shapes", "JointReshape"]
            )
        )
    ran = []
    monkeypatch.setattr(teach_command, "run_grid", lambda root, todo, plan, command, summary_only: ran.append(
        (root, todo, plan, command, summary_only)) or 0)  # fmt: skip
    sel = ["bench", "--track", "teach", "--agents", "DMP", "bc", "--shapes", "Snake", "JointReshape"]
    assert teach_command.bench_track(parser.parse_args([*sel, "--seeds", "1"])) == 0
    root, todo, plan, command, summary_only = ran[-1]
    assert root == teach_command.TEACH_OUT and plan.episodes == 4 and not summary_only
    assert todo == [  # JointReshape by its name, as on the bench
        (teach_command.LASA, "Snake", 1, "DMP"), (teach_command.LASA, "Snake", 1, "bc"),
        (teach_command.JOINT, None, 1, "DMP"), (teach_command.JOINT, None, 1, "bc"),
    ]  # fmt: skip
    assert command == "rds-gym bench --track teach --agents DMP bc --shapes Snake JointReshape --seeds 1"
    assert bench_command.run(parser.parse_args(["bench", "--track", "teach", "--quick", "--part", "ds"])) == 0
    root, todo, plan, command, _ = ran[-1]
    assert root == teach_command.QUICK_OUT and plan.episodes == 2
    assert {j[3] for j in todo} == {"Linear+RDS", "DMP"} and command.endswith("--quick --part ds")
    assert not (tmp_path / "results").exists()


def test_quick_writes_each_tracks_summary_into_its_folder(tmp_path, monkeypatch, capsys):
    # Both quick grids, their jobs computed by fake_record: two folders, two summaries, one command.
    monkeypatch.chdir(tmp_path)
    real = bench.run_jobs
    calls = []

    def fake(jobs, out, **kwargs):
        calls.append(Path(out))
        return real(jobs, out, **{**kwargs, "workers": 1, "compute": fake_record})

    monkeypatch.setattr(bench, "run_jobs", fake)
    assert cli.main(["bench", "--quick", "--agents", "Linear+RDS", "--no-figures"]) == 0
    # a subset of each grid (--agents): into results/partial/, never the quick grids' own folders
    assert calls == [Path("results/partial/skill-quick"), Path("results/partial/bench-quick")]
    out = capsys.readouterr().out
    assert "## The skill track (results/partial/skill-quick/)" in out and "## The offsets track" in out
    for folder, protocol in (("skill-quick", "skill-quick-v1"), ("bench-quick", "offsets-quick-v1")):
        text = (tmp_path / "results" / "partial" / folder / "summary.md").read_text()
        assert f"Grid: protocol `{protocol}`" in text


def test_shapes_select_exactly_the_named_shapes():
    parser = cli.build_parser()
    jobs, _, _ = bench_command.select_jobs(
        parser.parse_args(
            ["bench", "--track", "offsets", "--agents", "ppo", "--shapes", "Angle", "--seeds", "0"]
        )
    )
    assert [j.job_id for j in jobs] == ["ppo_LasaDraw-v0_Angle_s0_1000000"]  # not also ppo on JointReshape
    jobs, _, _ = bench_command.select_jobs(
        parser.parse_args(
            ["bench", "--track", "offsets", "--agents", "Linear+RDS", "--shapes", "JointReshape"]
        )
    )
    assert len(jobs) == 1 and {j.env_id for j in jobs} == {bench.grid.JOINT}
    with pytest.raises(bench_command.EmptySelection, match="no bench job on the offsets track"):
        bench_command.select_jobs(  # no learned agent on JointReshape on this track
            parser.parse_args(["bench", "--track", "offsets", "--agents", "ppo", "--shapes", "JointReshape"])
        )
    with pytest.raises(cli.UsageError, match="unknown shape.*Angel"):
        bench_command.select_jobs(
            parser.parse_args(["bench", "--track", "offsets", "--shapes", "Angle", "Angel"])
        )
    argv = [
        "bench",
        "--track",
        "offsets",
        "--part",
        "learned",
        "--agents",
        "ppo",
        "--timesteps",
        "1000",
        "--out",
        "elsewhere",
    ]
    jobs, out, command = bench_command.select_jobs(parser.parse_args(argv))
    assert {j.timesteps for j in jobs} == {1000} and out == Path("elsewhere")
    assert command.endswith("--agents ppo --timesteps 1000 --out elsewhere")  # what rebuilds that directory


def test_a_part_subset_at_the_grids_budget_adds_to_the_full_results(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    parser = cli.build_parser()
    jobs, out, command = bench_command.select_jobs(
        parser.parse_args(["bench", "--track", "offsets", "--part", "learned", "--agents", "bc"])
    )
    assert out == Path("results/bench") and command.endswith("--part learned --agents bc")
    assert {j.agent for j in jobs} == {"bc"} and len(jobs) == 20  # 4 test shapes x 5 seeds
    full_ids = {j.job_id for j in bench.grid_jobs(bench.FULL)}
    assert {j.job_id for j in jobs} <= full_ids
    jobs, out, command = bench_command.select_jobs(
        parser.parse_args(
            ["bench", "--track", "offsets", "--part", "learned", "--agents", "bc", "--seeds", "0", "1"]
        )
    )
    assert out == Path("results/bench") and len(jobs) == 8 and {j.seed for j in jobs} == {0, 1}
    # another budget is not the grid's: it stays out of the full results
    _, out, _ = bench_command.select_jobs(
        parser.parse_args(
            ["bench", "--track", "offsets", "--part", "learned", "--agents", "bc", "--timesteps", "5"]
        )
    )
    assert out == Path("results/partial/bench")
    with pytest.raises(cli.UsageError, match="must not write over"):
        bench_command.select_jobs(
            parser.parse_args(
                [
                    "bench",
                    "--track",
                    "offsets",
                    "--part",
                    "learned",
                    "--agents",
                    "bc",
                    "--timesteps",
                    "5",
                    "--out",
                    "results/bench",
                ]
            )
        )


# -- item 5: a full disk keeps every finished run and names the file ----------------------------------
def test_a_full_disk_keeps_finished_runs_and_names_the_file(tmp_path, monkeypatch):
    real = runner.atomic_write_bytes
    calls = []

    def full_after_one(path, data):
        calls.append(path)
        if len(calls) > 1:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, data)

    monkeypatch.setattr(runner, "atomic_write_bytes", full_after_one)
    jobs = [Job("DMP", LASA, s) for s in ("Angle", "Sshape", "Snake")]
    with pytest.raises(StoreError) as info:
        run_jobs(jobs, tmp_path, workers=1, compute=fake_record)
    assert info.value.errno == errno.ENOSPC and jobs[1].job_id in str(info.value)
    assert "No space left" in str(info.value)
    kept = load_records(tmp_path)
    assert [r["job_id"] for r in kept] == [jobs[0].job_id]


# -- item 7: copied, edited and malformed records -------------------------------------------------
def test_copied_edited_and_malformed_records_are_reported_and_recomputed(tmp_path):
    job = Job("DMP", LASA, "Angle")
    run_jobs([job], tmp_path, workers=1, compute=fake_record)
    runs = tmp_path / "runs"
    good = json.loads((runs / f"{job.job_id}.json").read_text())
    (runs / "backup.json").write_text(json.dumps(good))  # a copy
    edited = dict(good, job=dict(good["job"], agent="SEDS"))  # another agent's name in DMP's file
    other = Job("DMP", LASA, "Sshape")
    (runs / f"{other.job_id}.json").write_text(json.dumps(edited))
    missing = {k: v for k, v in fake_record(Job("DMP", LASA, "Snake"), "").items() if k != "episodes"}
    (runs / "DMP_LasaDraw-v0_Snake_s0.json").write_text(json.dumps(missing))
    malformed = {
        "deep.json": "[" * 100_000 + "]" * 100_000,
        "huge.json": json.dumps(dict(good, job=dict(good["job"], seed=10**400))),
        "inf.json": json.dumps(dict(good, job=dict(good["job"], seed=1e400))),
        "list.json": "[1, 2]",
        "jobnull.json": json.dumps(dict(good, job=None)),
        "episodes.json": json.dumps(dict(good, episodes=[None])),
        "binary.json": b"\xff\xfe\x00".decode("latin-1"),
    }
    for name, text in malformed.items():
        (runs / name).write_text(text, encoding="latin-1")
    bad: list = []
    records = load_records(tmp_path, bad)
    assert [r["job_id"] for r in records] == [job.job_id]
    reasons = {Path(b["file"]).name: b["error"] for b in bad}
    assert set(reasons) == {
        "backup.json",
        f"{other.job_id}.json",
        "DMP_LasaDraw-v0_Snake_s0.json",
        *malformed,
    }
    assert "stored as backup.json" in reasons["backup.json"]
    assert "does not match" in reasons[f"{other.job_id}.json"]
    assert "episodes" in reasons["DMP_LasaDraw-v0_Snake_s0.json"]
    # the summary counts the shape once; the bad jobs are recomputed
    rows = episode_rows(records)
    assert len(rows) == 2
    again = run_jobs([job, other], tmp_path, workers=1, compute=fake_record)
    assert [r["job_id"] for r in again] == [other.job_id]
    with pytest.raises(RecordError):
        check_record({"job": {"agent": "DMP"}})


# -- item 10: FIFOs never block -------------------------------------------------------------------
@pytest.mark.parametrize("name", ["episodes.csv", "config.json", "runs/DMP_LasaDraw-v0_Angle_s0.json"])
def test_a_fifo_in_the_output_is_refused(tmp_path, name):
    (tmp_path / "runs").mkdir()
    os.mkfifo(tmp_path / name)
    t0 = time.monotonic()
    with pytest.raises(StoreError, match="not a regular file"):
        run_jobs([Job("DMP", LASA, "Angle")], tmp_path, workers=1, compute=fake_record)
    assert time.monotonic() - t0 < 5


# -- item 8: Ray ------------------------------------------------------------------------------------
def test_a_ray_address_that_does_not_answer():
    with pytest.raises(ConnectionError, match="no Ray cluster"):
        check_ray_address("127.0.0.1:1", timeout=1.0)
    with pytest.raises(ValueError, match="host:port"):
        check_ray_address("nonsense")
    with pytest.raises(ValueError, match="backend"):
        run_jobs([], "unused", backend="slurm")


def test_a_plain_tcp_listener_is_not_a_ray_cluster():
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    accepted = []
    stop = threading.Event()

    def accept() -> None:
        srv.settimeout(0.2)
        while not stop.is_set():
            try:
                accepted.append(srv.accept()[0])  # accept, never answer
            except OSError:
                pass

    th = threading.Thread(target=accept, daemon=True)
    th.start()
    t0 = time.monotonic()
    try:
        with pytest.raises(ConnectionError, match="not a Ray cluster"):
            check_ray_address(f"127.0.0.1:{srv.getsockname()[1]}", timeout=2.0)
    finally:
        stop.set()
        th.join()
        for c in accepted:
            c.close()
        srv.close()
    assert time.monotonic() - t0 < 10


def test_two_jobs_on_a_local_ray_instance(tmp_path):
    pytest.importorskip("ray")
    import ray

    jobs = [Job("Linear+RDS", "rds_gym/JointReshape-v0", None), Job("Linear+RDS", LASA, "Trapezoid")]
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        check_ray_address(ray.get_runtime_context().gcs_address)  # a real GCS passes the handshake
        records = run_jobs(jobs, tmp_path, backend="ray", workers=2)
    finally:
        ray.shutdown()
    assert sorted(r["status"] for r in records) == ["ok", "ok"]
    assert all(
        json.loads((tmp_path / "runs" / f"{j.job_id}.json").read_text())["status"] == "ok" for j in jobs
    )


# -- item 9: Ctrl-C and kill -9 -------------------------------------------------------------------
SCRIPT = """
import os, signal, sys, time
from dataclasses import asdict
from pathlib import Path

from rds_gym.bench.runner import Job, run_jobs

# As started from a terminal: a test run launched in the background of a non-interactive shell
# inherits SIGINT ignored, and Python then never raises KeyboardInterrupt (the Ctrl-C below is lost).
signal.signal(signal.SIGINT, signal.default_int_handler)


def slow(job, out):
    (Path(out) / "pids").mkdir(exist_ok=True)
    (Path(out) / "pids" / str(os.getpid())).touch()
    time.sleep(1.0)
    return {{"job": asdict(job), "job_id": job.job_id, "kind": job.kind, "status": "error", "error": "x"}}


if __name__ == "__main__":
    jobs = [Job("DMP", "rds_gym/LasaDraw-v0", "Angle", seed=i) for i in range(400)]  # 200 s to finish
    try:
        run_jobs(jobs, {out!r}, workers=2, compute=slow)
    except KeyboardInterrupt:
        sys.exit(130)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state != "Z"


def _start_bench(tmp_path):
    script = tmp_path / "bench_script.py"
    out = tmp_path / "out"
    script.write_text(textwrap.dedent(SCRIPT.format(out=str(out))))
    proc = subprocess.Popen([sys.executable, str(script)], start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        done = list((out / "runs").glob("*.json")) if (out / "runs").is_dir() else []
        pids = [int(p.name) for p in (out / "pids").iterdir()] if (out / "pids").is_dir() else []
        if done and len(set(pids)) >= 2:
            return proc, out, sorted(set(pids))
        time.sleep(0.1)
    proc.kill()
    pytest.fail("the bench did not start its workers within 60 s")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_stops_within_seconds_and_keeps_finished_runs(tmp_path):
    proc, out, pids = _start_bench(tmp_path)
    os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does: the whole process group
    t0 = time.monotonic()
    # 0.3-1 s measured (37 runs beside 2 busy loops; the former ProcessPoolExecutor pool once hung here
    # at exit under load); the bound leaves room for a loaded 2-core CI machine and still separates
    # "stops" from "finishes the grid" (400 fake runs of 1 s on 2 workers: 200 s).
    assert proc.wait(timeout=90) == 130
    assert time.monotonic() - t0 < 60
    n = len(list((out / "runs").glob("*.json")))
    assert 1 <= n < 200
    time.sleep(1.5)
    assert len(list((out / "runs").glob("*.json"))) == n  # nothing ran on after the stop
    assert not [p for p in pids if _alive(p)]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_with_a_killed_bench(tmp_path):
    proc, out, pids = _start_bench(tmp_path)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and [p for p in pids if _alive(p)]:
        time.sleep(0.1)
    assert not [p for p in pids if _alive(p)]


# -- the protocol (issue 12) --------------------------------------------------------------------------
def test_the_shape_lists_follow_the_turning_angle():
    from rds_gym.data import lasa
    from rds_gym.protocol import TEST_SHAPES, TUNING_SHAPES, TURNING_ANGLES_DEG, turning_angle

    assert not set(TEST_SHAPES) & set(TUNING_SHAPES)
    for name, angle in TURNING_ANGLES_DEG.items():
        assert turning_angle(lasa.load(name).demos[0].pos) == pytest.approx(angle, abs=1.0), name
    test = [TURNING_ANGLES_DEG[s] for s in TEST_SHAPES]
    assert test == sorted(test)  # listed easy to hard
    # analytic: a quarter circle turns 90°, a straight line 0°
    t = np.linspace(0, np.pi / 2, 500)
    assert turning_angle(np.stack([np.cos(t), np.sin(t)], 1)) == pytest.approx(90.0, abs=1.0)
    assert turning_angle(np.stack([t, 2 * t], 1)) == pytest.approx(0.0, abs=1e-6)


def test_offset_draws_are_the_same_for_everyone_and_of_the_right_length():
    from rds_gym.protocol import offset_starts, validation_starts

    a = offset_starts("Sshape", 1, 10.0, 20)
    assert a.shape == (20, 2) and np.allclose(np.linalg.norm(a, axis=1), 10.0)
    assert np.array_equal(a, offset_starts("Sshape", 1, 10.0, 20))  # no agent, no global state
    assert np.array_equal(a[:5], offset_starts("Sshape", 1, 10.0, 5))
    assert not np.allclose(a, offset_starts("Sshape", 2, 10.0, 20))
    assert np.array_equal(offset_starts("Sshape", 1, 0.0), np.zeros((1, 2)))
    v = validation_starts("Sshape", 1)
    assert not any(np.allclose(v_i, a_i) for v_i in v for a_i in a)


def test_stall_definition_on_analytic_paths_and_on_every_demonstration():
    # The bench scores the stall with rds_gym.metrics.stalled on the executed path at the control times.
    from rds_gym.data import lasa
    from rds_gym.envs.tasks.scoring import aligned_reference
    from rds_gym.metrics import stalled

    dt = 0.025

    def stalls_at_control_rate(path, speed, tol=1.0, goal=(0.0, 0.0)):
        return stalled(
            dt * np.arange(len(path)), path, np.asarray(goal), reference_speed=speed, goal_tolerance=tol
        )

    move = np.linspace([60.0, 0.0], [30.0, 0.0], 40)
    stand = np.repeat([[30.0, 0.0]], 41, axis=0)  # 1 s standing, 30 mm from the goal
    path = np.concatenate([move, stand, np.linspace([30.0, 0.0], [0.0, 0.0], 40)])
    assert stalls_at_control_rate(path, 30.0)
    assert not stalls_at_control_rate(path, 30.0, tol=7.0)  # 30 mm is within 5 goal tolerances of 7 mm
    short = np.concatenate([move, stand[:20], np.linspace([30.0, 0.0], [0.0, 0.0], 40)])
    assert not stalls_at_control_rate(short, 30.0)
    at_goal = np.concatenate([np.linspace([60.0, 0.0], [2.0, 0.0], 40), np.repeat([[2.0, 0.0]], 80, axis=0)])
    assert not stalls_at_control_rate(at_goal, 30.0)
    for name in lasa.SINGLE_NAMES:
        for demo in lasa.load(name).demos:
            speed = np.linalg.norm(np.diff(demo.pos, axis=0), axis=1).sum() / demo.duration
            ref = aligned_reference(demo, dt, int(demo.duration / dt))
            assert not stalls_at_control_rate(ref, speed, goal=demo.pos[-1]), name


def test_bootstrap_intervals_against_scipy():
    from scipy import stats

    from rds_gym.protocol import bootstrap_ci, bootstrap_ratio_ci

    rng = np.random.default_rng(3)
    x = rng.normal(10.0, 2.0, 200)
    est, lo, hi = bootstrap_ci([x], np.mean, n=4000)
    ref = stats.bootstrap((x,), np.mean, n_resamples=4000, method="percentile", random_state=1)
    assert est == pytest.approx(x.mean())
    assert lo == pytest.approx(ref.confidence_interval.low, abs=0.08)
    assert hi == pytest.approx(ref.confidence_interval.high, abs=0.08)
    # strata keep their counts: two shapes at very different levels give a tight interval
    runs = [rng.normal(1.0, 0.1, 20) for _ in range(5)] + [rng.normal(100.0, 1.0, 20) for _ in range(5)]
    _, lo, hi = bootstrap_ci(runs, np.mean, strata=["a"] * 5 + ["b"] * 5)
    assert 49.5 < lo < hi < 51.5
    r, lo, hi = bootstrap_ratio_ci([x * 2], [x], np.median)
    assert r == pytest.approx(2.0) and lo < 2.0 < hi + 1e-9
    assert all(np.isnan(bootstrap_ci([[np.nan]])))


def test_step_axis_labels_are_short_and_exact():
    assert [figures.steps_label(x) for x in (0, 500, 42_000, 200_000, 1_000_000, 1_250_000)] == [
        "0", "500", "42k", "200k", "1M", "1.25M"
    ]  # fmt: skip
    assert figures.steps_label(0.5) == "0.5"  # the headline's 0-1 axis when no curve exists yet


def test_learning_curves_give_each_environment_its_own_panels(tmp_path):
    import matplotlib.image as mpimg

    def run(env_id, seed):
        return [{"agent": "ppo", "env_id": env_id, "shape": "Angle", "seed": seed, "env_steps": k * 1000.0,
                 "sea": 100.0 / (k + 1), "success": 1.0} for k in range(3)]  # fmt: skip

    one = figures.learning_curves(run(LASA, 0) + run(LASA, 1), tmp_path / "one.png")
    two = figures.learning_curves(run(LASA, 0) + run("rds_gym/JointReshape-v0", 0), tmp_path / "two.png")
    h1, h2 = mpimg.imread(one).shape[0], mpimg.imread(two).shape[0]
    assert h2 == pytest.approx(2 * h1, rel=0.05)  # mm² and rad² never share an axis
    assert figures.learning_curves([], tmp_path / "none.png") is None


def test_curve_table_on_hand_made_curves():
    from rds_gym.bench.tables import curve_table

    env = "rds_gym/LasaDraw-v0"

    def run(agent, seed, seas, shape="Angle", step=100):
        return [
            {"agent": agent, "env_id": env, "shape": shape, "seed": seed, "env_steps": i * step, "sea": v}
            for i, v in enumerate(seas)
        ]

    curves = [
        *run("a", 0, [1000.0, 300.0, 200.0]),  # falls to the end: -33 %
        *run("a", 1, [800.0, 100.0, 110.0]),  # flat at the end: +10 %
        *run("a", 2, [50.0, 60.0, 70.0]),  # ends above its start
        *run("b", 0, [90.0]),  # one evaluation: no last step
        *run("a", 0, [5.0, 4.0], shape="Sshape"),
        *[{**c, "env_id": "other"} for c in run("a", 3, [1.0, 2.0])],  # another env is not counted
    ]
    rows = {(r["agent"], r["shape"]): r for r in curve_table(curves, env)}
    assert set(rows) == {("a", "Angle"), ("a", "Sshape"), ("b", "Angle")}
    a = rows[("a", "Angle")]
    assert a["runs"] == 3 and a["first_sea"] == "50–1000" and a["final_sea"] == "70–200"
    assert a["final_below_first"] == "2 / 3" and a["last_fell"] == "1 / 3"
    assert a["last_change"] == "+10 %"  # the median of -33 %, +10 %, +16.7 %
    assert a["first_steps"] == 0 and a["final_steps"] == 200 and a["last_from"] == 100
    b = rows[("b", "Angle")]
    assert b["first_sea"] == b["final_sea"] == "90" and b["last_change"] == b["last_fell"] == "–"


def test_ratio_table_counts_the_runs_within_the_goal_factor_on_their_own_shape():
    from rds_gym.bench.tables import ratio_table

    env = "rds_gym/LasaDraw-v0"

    def ep(agent, shape, seed, sea):
        kind = "ds" if agent == "Linear+RDS" else "learned"
        return {"agent": agent, "kind": kind, "env_id": env, "shape": shape, "seed": seed, "sea": sea,
                "condition": "clean", "split": "seen", "success": 1.0, "env_samples": 0}  # fmt: skip

    rows = [ep("Linear+RDS", "Angle", 0, 100.0), ep("Linear+RDS", "Snake", 0, 400.0)]
    rows += [ep("x", "Angle", 0, 150.0), ep("x", "Angle", 1, 250.0)]  # 1.5x and 2.5x on Angle
    rows += [ep("x", "Snake", 0, 700.0), ep("x", "Snake", 0, 900.0)]  # median 800: exactly 2x on Snake
    (row,) = ratio_table(rows, env)
    assert row["agent"] == "x" and row["within_goal"] == "2 / 3"


def test_run_table_lists_each_seed_of_each_shape_against_the_reference_on_that_shape():
    from rds_gym.bench.tables import run_table

    env = "rds_gym/LasaDraw-v0"

    def ep(agent, shape, seed, sea, success=1.0, train=10.0, split="seen", condition="clean"):
        kind = "ds" if agent == "Linear+RDS" else "learned"
        return {"agent": agent, "kind": kind, "env_id": env, "shape": shape, "seed": seed,
                "sea": sea, "condition": condition, "split": split, "success": success,
                "train_seconds": train}  # fmt: skip

    rows = [ep("Linear+RDS", "Angle", 0, 100.0), ep("Linear+RDS", "Angle", 0, 300.0)]  # median 200
    # seed 2 before seed 0 in the rows: the table orders by seed; its median is over its seen starts
    rows += [ep("x", "Angle", 2, 50.0, 0.0, 1234.4), ep("x", "Angle", 2, 70.0, 1.0, 1234.4)]
    rows += [ep("x", "Angle", 0, 400.0, train=7.25), ep("x", "Angle", 0, 9e9, split="held_out")]
    rows += [ep("x", "Angle", 0, 9e9, condition="offset"), ep("x", "Snake", 1, 123.0)]  # no reference
    angle, snake = run_table(rows, env)
    assert angle == {"agent": "x", "shape": "Angle", "seeds": "0 / 2", "sea_runs": "400 / 60",
                     "ratio_runs": "2.00 / 0.30", "success_runs": "1 / 0.5",
                     "train_runs": "7.25 / 1234"}  # fmt: skip
    assert snake["seeds"] == "1" and snake["sea_runs"] == "123" and snake["ratio_runs"] == "–"


def test_an_agent_still_running_does_not_shrink_the_comparison():
    from rds_gym.bench.tables import comparison_shapes, in_progress

    def rows(agent, kind, shapes):
        return [{"agent": agent, "kind": kind, "shape": s} for s in shapes]

    full = [*rows("DS", "ds", "ABC"), *rows("a", "learned", "AB"), *rows("b", "learned", "B")]
    assert comparison_shapes(full) == {"A", "B"} and in_progress(full) == {"b": 1}
    # as in the quick bench: every learned agent on the same shape, the DS agents on more
    quick = [*rows("DS", "ds", "AB"), *rows("a", "learned", "A"), *rows("b", "learned", "A")]
    assert comparison_shapes(quick) == {"A"} and in_progress(quick) == {}
    # two learned agents on different shapes: neither is a subset, the comparison is their overlap
    split = [*rows("a", "learned", "AB"), *rows("b", "learned", "BC")]
    assert comparison_shapes(split) == {"B"} and in_progress(split) == {}


def test_summary_only_rebuilds_from_the_store_and_reports_copies(tmp_path, capsys):
    job = Job("DMP", LASA, "Angle", protocol=bench.QUICK.protocol.name)
    run_jobs([job], tmp_path, workers=1, compute=fake_record)
    runs = tmp_path / "runs"
    (runs / "backup.json").write_text((runs / f"{job.job_id}.json").read_text())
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
        str(tmp_path),
    ]
    assert cli.main([*argv, "--summary-only", "--no-figures", "--no-progress"]) == 0
    captured = capsys.readouterr()
    assert "0 runs now, 1 reused" in captured.out and "backup.json" in captured.err
    text = (tmp_path / "summary.md").read_text()
    assert "| DMP | 1 | 1 |" in text and "stored as backup.json" in text
    assert (tmp_path / "episodes.csv").read_text().count("\n") == 2 + 1  # the copy is not counted


# -- the local backend's workers (stdlib functions as jobs: a spawned worker imports them as they are) --
def test_workers_report_every_result_and_reraise_a_jobs_exception():
    import math

    from rds_gym.workers import run_in_workers

    got = []
    run_in_workers([-1, -2, -3, -4, -5], abs, workers=2, report=lambda i, r: got.append((i, r)))
    assert sorted(got) == [(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)]
    with pytest.raises(ValueError, match="math domain error") as info:
        run_in_workers([4.0, -1.0, 9.0], math.sqrt, workers=2)
    assert "in the worker:" in info.value.__notes__[0]  # its traceback comes along


def test_a_worker_that_dies_mid_job_is_an_error_naming_the_job():
    from rds_gym.workers import WorkerError, run_in_workers

    t0 = time.monotonic()
    with pytest.raises(WorkerError, match=r"exit code 7\) while computing 7"):
        run_in_workers([7], os._exit, workers=2)
    assert time.monotonic() - t0 < 30  # an error, not a hang


def test_glance_joins_the_tables_at_the_largest_offset():
    clean = [
        {"agent": "Linear+RDS", "runs": 4, "env_samples": 0.0, "sea_seen_ci": (196.0, 170.0, 241.0)},
        {"agent": "ppo", "runs": 20, "env_samples": 1_003_520.0, "sea_seen_ci": (132.0, 121.0, 157.0)},
        {"agent": "bc-ppo", "runs": 3, "env_samples": 200_704.0, "sea_seen_ci": (1.0, 0.0, 2.0)},
    ]
    ratios = [{"agent": "ppo", "sea_ratio": (0.67, 0.5, 0.8), "within_goal": "19 / 20"}]
    offsets = [
        {"agent": a, "offset_mm": mm, "sea_ci": (mm, 0.0, 1.0), "stall_rate_ci": (mm / 100, 0.0, 1.0)}
        for a in ("Linear+RDS", "ppo")
        for mm in (0.0, 2.0, 20.0)
    ]
    rows = {r["agent"]: r for r in glance_table(clean, ratios, offsets)}
    assert rows["Linear+RDS"]["sea_ratio"] == "1 (the reference)" and rows["Linear+RDS"]["within_goal"] == "–"
    assert rows["ppo"]["sea_ratio"] == (0.67, 0.5, 0.8) and rows["ppo"]["within_goal"] == "19 / 20"
    assert rows["ppo"]["far_sea_ci"][0] == 20.0 and rows["ppo"]["far_stall_ci"][0] == 0.2
    assert (rows["Linear+RDS"]["env_samples"], rows["ppo"]["env_samples"]) == ("0", "1.0 M")
    assert rows["bc-ppo"]["env_samples"] == "201 k" and rows["bc-ppo"]["far_sea_ci"] == "–"


def _summary_table(section: str) -> list[str]:
    root = Path(__file__).resolve().parents[1]
    summary = (root / "results/bench/summary.md").read_text().splitlines()
    start = summary.index(f"## rds_gym/LasaDraw-v0: {section}")
    table = []
    for line in summary[start + 1 :]:
        if line.startswith("|"):
            table.append(line)
        elif table:
            break
    assert len(table) > 10
    return table


@pytest.mark.parametrize("section", ["at a glance", "learned agents per run (clean seen starts)"])
def test_the_docs_tables_are_the_committed_summarys(section):
    # docs/benchmark.md includes summary.md's comparison table and its per-run table from the file
    # (docs/hooks/include_section.py, run by the site build): the page names the sections, and what
    # the build renders holds the committed rows as they are.
    import importlib.util

    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("include_section", root / "docs/hooks/include_section.py")
    assert spec is not None and spec.loader is not None
    hook = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hook)
    page = (root / "docs" / "benchmark.md").read_text()
    assert f'<!-- include-section: results/bench/summary.md "## rds_gym/LasaDraw-v0: {section}" -->' in page
    assert "\n".join(_summary_table(section)) not in page  # not retyped
    assert "\n".join(_summary_table(section)) in hook.expand(page, root)


def test_the_readme_rows_are_rows_of_the_committed_summary():
    # The README shows a trimmed copy of the "at a glance" table: its header and some of its rows,
    # each as summary.md has it.
    root = Path(__file__).resolve().parents[1]
    table = _summary_table("at a glance")
    header, rows = table[:2], table[2:]
    readme = (root / "README.md").read_text()
    assert "\n".join(header) in readme
    start = readme.index("\n".join(header)) + len("\n".join(header)) + 1
    shown = []
    for line in readme[start:].splitlines():
        if not line.startswith("|"):
            break
        shown.append(line)
    assert shown and all(line in rows for line in shown), [line for line in shown if line not in rows]


def test_the_readme_verdict_numbers_are_cells_of_the_committed_summary():
    # Every "estimate [low, high]" the README's offsets-track prose states is a cell of
    # results/bench/summary.md's "at a glance" table, on the row of the agent named last before it
    # (the skill track's numbers: tests/test_docs.py, against results/skill/summary.md).
    import re

    root = Path(__file__).resolve().parents[1]
    rows = {line.split(" | ")[0].strip("| "): line for line in _summary_table("at a glance")[2:]}
    readme = (root / "README.md").read_text()
    section = readme[readme.index("## Results at a glance") :]
    section = section[section.index("**Offsets track**") :]
    section = section[: section.index("\n## ", 3)]
    prose = " ".join(" ".join(line for line in section.splitlines() if not line.startswith("|")).split())
    cells = list(re.finditer(r"[\d.e+]+ \[[\d.e+]+, [\d.e+]+\]", prose))
    assert len(cells) >= 6, prose
    for m in cells:
        before = prose[: m.start()]
        word = {a: re.compile(rf"(?<![\w+-]){re.escape(a)}(?![\w+-])") for a in rows}
        last = {a: [n.start() for n in w.finditer(before)] for a, w in word.items()}
        named = {a: at[-1] for a, at in last.items() if at}
        assert named, m[0]
        agent = max(named, key=named.__getitem__)
        assert f" {m[0]} |" in rows[agent], (agent, m[0], rows[agent])


def test_a_learned_record_carries_the_config_it_trained_with(tmp_path, monkeypatch):
    """The resolved hyper-parameters go into the record, so a later change of the YAML is visible."""
    from rds_gym.agents import loading, training

    ran = {"learning_rate": 0.000146, "net_arch": [256, 256], "n_timesteps": 7}

    def fake_train(agent, env_id, shape, timesteps, seed, out):
        out.mkdir(parents=True)
        (out / "config.json").write_text(json.dumps(ran))
        return training.TrainResult(path=out, env_steps=timesteps, wall_clock_s=1.0, curve=[])

    monkeypatch.setattr(training, "train", fake_train)
    monkeypatch.setattr(loading, "load_agent", lambda path, env_id, shape: "agent")
    agent, fields = runner._train_learned(Job("ppo", LASA, "Angle", 0, 7), tmp_path)
    assert agent == "agent" and fields["config"] == ran and fields["env_samples"] == 7
    ran = float("nan")  # json.dumps writes NaN, which the strict reader refuses, naming the file
    with pytest.raises(validation.FileFormatError, match="config.json"):
        runner._train_learned(Job("ppo", LASA, "Angle", 0, 7), tmp_path / "other")


def test_a_row_that_mixes_configurations_is_named_in_the_summary(tmp_path):
    base, tuned = {"learning_rate": 3e-4, "gamma": 0.99}, {"learning_rate": 1.5e-4, "gamma": 0.999}
    jobs = [Job("ppo", LASA, shape, seed, 1000) for shape in ("Angle", "Sshape") for seed in (0, 1)]
    records = [fake_record(j, "") for j in jobs]
    for r, cfg in zip(records, [base, dict(reversed(base.items())), tuned, None], strict=True):
        if cfg is not None:  # the last predates the field: never compared
            r["config"] = cfg
    records.append({**fake_record(Job("bc", LASA, "Angle"), ""), "config": tuned})  # another row
    mixed = summary_module.mixed_configs(records)
    assert mixed == {("ppo", LASA): sorted([sorted([jobs[0].job_id, jobs[1].job_id]), [jobs[2].job_id]])}
    md = write_summary(records, tmp_path, "test").read_text()
    assert "## Rows that mix configurations" in md and f"`{jobs[2].job_id}`" in md
    records[2]["config"] = dict(base)
    assert summary_module.mixed_configs(records) == {}
    assert "mix configurations" not in write_summary(records, tmp_path, "test").read_text()
