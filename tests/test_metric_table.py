"""The bench's one metric table: a metric added there reaches the episode record, the CSV and the summary."""

from __future__ import annotations

import csv
from dataclasses import asdict

import numpy as np
import pytest

from rds_gym.agents.references import ZeroAgent
from rds_gym.bench import metric_table
from rds_gym.bench.evaluate import CONDITIONS, evaluate_agent
from rds_gym.bench.metric_table import Metric
from rds_gym.bench.runner import Job
from rds_gym.bench.summary import columns, write_summary
from rds_gym.bench.tables import agent_table, episode_rows
from rds_gym.envs import make, task_spec

JOINT = "rds_gym/JointReshape-v0"


def _path_length(episode: metric_table.Episode) -> float:
    path = np.asarray(episode.env.unwrapped.task.score.path[: episode.record["steps"] + 1], dtype=float)
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum())


@pytest.fixture
def with_path_length(monkeypatch):
    monkeypatch.setattr(metric_table, "METRICS", list(metric_table.METRICS))
    return metric_table.register(
        Metric("path_length", "path length", "task units", "lower", "median", column=99, compute=_path_length)
    )


def test_a_registered_metric_is_in_the_record_the_csv_and_the_summary(tmp_path, with_path_length):
    env = make(JOINT)
    spec = task_spec(env)
    env.close()
    agent = ZeroAgent(spec)
    eps = evaluate_agent(agent, JOINT, None, conditions=CONDITIONS[:1], demos=(0,))
    value = eps[0]["path_length"]
    assert len(eps) == 1 and 0.0 <= value < 0.05  # the zero agent stands (nearly) still
    job = Job("zero", JOINT, None)
    record = {
        "job": asdict(job), "job_id": job.job_id, "kind": job.kind, "status": "ok", "env_samples": 0,
        "train_seconds": 0.0, "curve": [], "episodes": eps, "wall_clock_s": 0.1,
    }  # fmt: skip
    assert episode_rows([record])[0]["path_length"] == value
    write_summary([record], tmp_path, "test")
    with open(tmp_path / "episodes.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert float(rows[0]["path_length"]) == value
    assert ("path_length", "path length") == columns()[-4]  # the last metric column, before the cost
    header = next(
        line for line in (tmp_path / "summary.md").read_text().splitlines() if "| path length |" in line
    )
    assert header.startswith("| agent | shapes | runs | SEA seen |")
    lines = (tmp_path / "summary.md").read_text().splitlines()
    row = lines[lines.index(header) + 2].split(" | ")
    assert row[0] == "| zero" and float(row[header.split(" | ").index("path length")]) == pytest.approx(
        value, abs=1e-3
    )


def test_the_table_decides_the_aggregate_the_split_and_the_interval(monkeypatch):
    monkeypatch.setattr(metric_table, "METRICS", list(metric_table.METRICS))
    metric_table.register(
        Metric("wiggle", "wiggle", "", "lower", "mean", by_split=True, interval=True, column=9)
    )
    rows = [
        {"agent": "a", "kind": "ds", "env_id": "e", "shape": "S", "seed": 0, "condition": "clean",
         "split": split, "wiggle": w, "env_samples": 0, "train_seconds": 0.0}
        for split, w in (("seen", 1.0), ("seen", 3.0), ("held-out", 10.0))
    ]  # fmt: skip
    (row,) = agent_table(rows, "e")
    assert row["wiggle_seen"] == 2.0 and row["wiggle_held_out"] == 10.0
    assert row["wiggle_seen_ci"][0] == 2.0
    assert ("wiggle_seen_ci", "wiggle seen") in columns() and (
        "wiggle_held_out_ci",
        "wiggle held-out",
    ) in columns()


def test_the_built_in_table_and_its_refusals():
    names = [m.name for m in metric_table.METRICS]
    assert names[:8] == [
        "success", "success_loose", "stalled", "final_distance", "time_to_goal", "sea", "sea_floor",
        "shape_error",
    ]  # fmt: skip
    assert metric_table.metric("sea").better == "lower" and metric_table.metric("success").better == "higher"
    assert metric_table.metric("stalled").key == "stall_rate"
    with pytest.raises(ValueError, match="already in the table"):
        metric_table.register(Metric("sea", "SEA", "", "lower"))
    with pytest.raises(KeyError, match="no metric 'nope'"):
        metric_table.metric("nope")
    with pytest.raises(ValueError, match="better must be"):
        Metric("x", "x", "", "smaller")  # type: ignore[arg-type]
