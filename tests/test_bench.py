"""The bench: jobs, the resumable store, failures recorded, backends (local processes, Ray), summaries."""

import json

import pytest

from rds_gym import bench
from rds_gym.bench.runner import Job, check_ray_address, load_records, run_jobs
from rds_gym.bench.summary import agent_table, episode_rows, write_summary

LASA = "rds_gym/LasaDraw-v0"


def test_grids():
    quick = bench.grid_jobs(bench.QUICK)
    assert {j.agent for j in quick if j.kind == "ppo"} == {"ppo", "bc-ppo", "residual-ppo"}
    assert any(j.env_id.endswith("JointReshape-v0") for j in quick)
    full = bench.grid_jobs(bench.FULL)
    ds = [j for j in full if j.kind == "ds" and j.env_id == LASA]
    assert len({j.shape for j in ds}) == 26
    ppo = [j for j in full if j.kind == "ppo" and j.env_id == LASA]
    assert len(ppo) == 3 * 4 * 2 and all(j.timesteps >= 200_000 for j in ppo)
    assert len({j.job_id for j in full}) == len(full)


def test_local_run_is_resumable_and_records_failures(tmp_path):
    jobs = [Job("Linear+RDS", LASA, "Angle"), Job("No+Such", LASA, "Angle")]
    seen = []
    records = run_jobs(jobs, tmp_path, workers=1, progress=lambda i, n, r: seen.append((i, n, r["status"])))
    status = {r["job_id"]: r["status"] for r in records}
    assert status[jobs[0].job_id] == "ok" and status[jobs[1].job_id] == "error"
    assert "unknown method" in next(r for r in records if r["status"] == "error")["error"]
    assert seen[-1][:2] == (2, 2)
    ok = next(r for r in records if r["status"] == "ok")
    assert len(ok["episodes"]) == 7 * 4  # every start under every condition
    assert {e["split"] for e in ok["episodes"]} == {"seen", "held-out"}
    # a rerun skips the finished job and retries only the failed one
    again = run_jobs(jobs, tmp_path, workers=1)
    assert [r["job_id"] for r in again] == [jobs[1].job_id]
    rows = episode_rows(load_records(tmp_path))
    table = agent_table(rows, LASA)
    assert table[0]["agent"] == "Linear+RDS" and table[0]["success"] == 1.0
    md = write_summary(load_records(tmp_path), tmp_path, "test", figures=True)
    text = md.read_text()
    assert "Linear+RDS" in text and "Failed runs" in text and "No+Such" in text
    assert (tmp_path / "episodes.csv").read_text().count("\n") == 28 + 1
    assert (tmp_path / "paths_Angle.png").exists() and (tmp_path / f"bars_{LASA.split('/')[-1]}.png").exists()


def test_a_corrupt_record_is_reported_not_fatal(tmp_path):
    (tmp_path / "runs").mkdir()
    (tmp_path / "runs" / "broken.json").write_text("{not json")
    recs = load_records(tmp_path)
    assert recs[0]["status"] == "error" and "unreadable" in recs[0]["error"]


def test_two_jobs_on_a_local_ray_instance(tmp_path):
    pytest.importorskip("ray")
    jobs = [Job("Linear+RDS", "rds_gym/JointReshape-v0", None), Job("Linear+RDS", LASA, "Angle")]
    records = run_jobs(jobs, tmp_path, backend="ray", workers=2)
    assert sorted(r["status"] for r in records) == ["ok", "ok"]
    assert all(
        json.loads((tmp_path / "runs" / f"{j.job_id}.json").read_text())["status"] == "ok" for j in jobs
    )


def test_a_ray_address_that_does_not_answer():
    with pytest.raises(ConnectionError, match="no Ray cluster"):
        check_ray_address("127.0.0.1:1", timeout=1.0)
    with pytest.raises(ValueError, match="host:port"):
        check_ray_address("nonsense")
    with pytest.raises(ValueError, match="backend"):
        run_jobs([], "unused", backend="slurm")
