"""The new-demonstration track: each start's demonstration is handed to the agent before its episode.

The independent truths: RDS's incremental path (``add_demonstration``) corrects the skill where the
demonstration departs from it, so at a held-out start where Linear+RDS alone goes wrong the agent handed
that demonstration scores far lower; the hand-over returns a copy, so the agent that was handed nothing
runs exactly as before (no leak from one episode into the next).
"""

from __future__ import annotations

from dataclasses import asdict, replace

import numpy as np
import pytest

import rds_gym  # noqa: F401
from rds_gym import cli
from rds_gym.agents.ds_agent import DSAgent
from rds_gym.agents.episodes import run_episode
from rds_gym.agents.references import TrackerAgent, ZeroAgent, base_ds_agent
from rds_gym.bench import NEWDEMO, NEWDEMO_NOT_RUN, SKILL, grid_jobs
from rds_gym.bench import command as bench_command
from rds_gym.bench.evaluate import CONDITIONS, HandOver, env_kwargs, evaluate_agent
from rds_gym.bench.metric_table import episode_fields
from rds_gym.bench.protocol import (
    NEWDEMO_PROTOCOL,
    PROTOCOLS,
    QUICK_NEWDEMO_PROTOCOL,
    SKILL_TEST_SHAPES,
    TRACKS,
    InformationError,
    check_information,
    track_observation_kwargs,
)
from rds_gym.bench.runner import Job
from rds_gym.bench.summary import write_summary
from rds_gym.bench.tables import episode_rows, update_table
from rds_gym.envs import make, task_spec
from rds_gym.protocol import TRAIN_DEMOS

SHAPE = "Sshape"
HELD_OUT = 3
"""Sshape's held-out demonstration 3: Linear+RDS fitted on 0-2 scores 2128 mm² from its start, worse
than the unreshaped base system (1259 mm²); handed the demonstration, 190 mm² (measured)."""
LASA = "rds_gym/LasaDraw-v0"


@pytest.fixture(scope="module")
def env():
    e = make(LASA, shape=SHAPE, demos=list(TRAIN_DEMOS))
    yield e
    e.close()


@pytest.fixture(scope="module")
def rds(env) -> DSAgent:
    return DSAgent.from_spec(task_spec(env), "Linear+RDS")


class _Follower:
    """A reference-conditioned learned-agent stand-in (follows the reference 5 steps ahead)."""

    demonstration_means = "observation"

    def __init__(self, spec, source: str = "training") -> None:
        self.spec = spec
        self.observation_kwargs = {"reference_offsets": [5], "reference_source": source, "demos": [0, 1, 2]}

    def with_demonstration(self, demo):
        return self

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        d = self.spec.dim
        a = np.asarray(obs)[..., 2 * d + 1 : 3 * d + 1] / (5 * self.spec.control_dt * self.spec.max_speed)
        return np.clip(a, -1, 1).astype(np.float32), None


def test_a_ds_agent_handed_the_demonstration_traces_it_and_the_original_is_unchanged(env, rds) -> None:
    spec = task_spec(env)
    base = run_episode(env, base_ds_agent(spec), HELD_OUT, 0)["sea"]
    before = run_episode(env, rds, HELD_OUT, 0)
    handed, fields = HandOver(rds, "newdemo")(spec, HELD_OUT)
    assert handed is not rds and fields["update_means"] == "add_demonstration"
    assert fields["update_seconds"] > 0 and fields["update_env_samples"] == 0
    with_demo = run_episode(env, handed, HELD_OUT, 0)["sea"]
    after = run_episode(env, rds, HELD_OUT, 0)
    assert before["sea"] > base  # a start where the base (and the agent) go wrong
    assert with_demo < 0.25 * before["sea"]  # measured 190 against 2128 mm²
    assert with_demo < 0.5 * base
    # the original agent was not touched: the very same episode, step for step
    assert after["sea"] == before["sea"]
    assert np.array_equal(np.asarray(after["path"]), np.asarray(before["path"]))
    # the copy learned the demonstration's points the skill missed (RDS's c_bar sparsity), the original none
    assert handed.learner.n_train > rds.learner.n_train == len(rds.learner.gp_.X_train_)


def test_hand_over_means_per_kind(env, rds) -> None:
    spec = task_spec(env)
    demo = spec.demonstrations[HELD_OUT]
    for agent in (ZeroAgent(spec), TrackerAgent(spec), base_ds_agent(spec)):
        assert agent.with_demonstration(demo) is agent and agent.demonstration_means == "none"
    assert rds.demonstration_means == "add_demonstration"
    dmp = DSAgent.from_spec(spec, "DMP")
    assert dmp.demonstration_means == "refit"
    refit = dmp.with_demonstration(demo)
    assert refit is not dmp and len(refit.train_demos_) == 4 and len(dmp.train_demos_) == 3
    with pytest.raises(TypeError, match="Demonstration"):
        rds.with_demonstration(np.zeros((10, 2)))
    with pytest.raises(TypeError, match="no with_demonstration"):
        HandOver(object(), "newdemo")
    assert HandOver(rds, "skill")(spec, HELD_OUT) == (rds, {})  # other tracks hand nothing over


def test_update_seconds_are_recorded_and_tabled(env, rds, tmp_path) -> None:
    protocol = replace(QUICK_NEWDEMO_PROTOCOL, draws=0)  # clean starts only: one episode per agent
    clean = (CONDITIONS[0],)
    records = []
    for name, agent in (("Linear+RDS", rds), ("base-ds", base_ds_agent(task_spec(env)))):
        episodes = evaluate_agent(agent, LASA, SHAPE, clean, demos=(HELD_OUT,), protocol=protocol)
        job = Job(name, LASA, SHAPE, protocol=protocol.name)
        records.append({
            "job": asdict(job), "job_id": job.job_id, "kind": job.kind, "status": "ok", "episodes": episodes,
            "env_samples": 0, "train_seconds": 0.0, "curve": [],
        })  # fmt: skip
    assert {"update_means", "update_seconds", "update_env_samples"} <= set(episode_fields())
    rows = {r["agent"]: r for r in episode_rows(records)}
    assert rows["Linear+RDS"]["update_seconds"] > 0 and rows["Linear+RDS"]["update_env_samples"] == 0
    assert rows["Linear+RDS"]["update_means"] == "add_demonstration"
    assert rows["base-ds"]["update_means"] == "none"
    table = {r["agent"]: r for r in update_table(list(rows.values()), LASA)}
    assert table["Linear+RDS"]["handovers"] == 1
    assert table["Linear+RDS"]["update_seconds"] == rows["Linear+RDS"]["update_seconds"]
    write_summary(records, tmp_path, "rds-gym bench --track newdemo --quick", grid=(protocol.name, None))
    header = (tmp_path / "episodes.csv").read_text().splitlines()[0].split(",")
    assert header[-3:] == ["update_means", "update_seconds", "update_env_samples"]
    md = (tmp_path / "summary.md").read_text()
    assert "the new demonstration's hand-over, per agent" in md and "update [s], median" in md


def test_newdemo_quick_selects_its_jobs(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    parser = cli.build_parser()
    jobs, out, command = bench_command.select_jobs(
        parser.parse_args(["bench", "--track", "newdemo", "--quick"])
    )
    assert str(out) == "results/newdemo-quick" and command == "rds-gym bench --track newdemo --quick"
    assert {j.protocol for j in jobs} == {"newdemo-quick-v1"}
    assert sorted(j.job_id for j in jobs) == sorted([
        "bc_LasaDraw-v0_Sshape_s0_40000", "zero_LasaDraw-v0_Sshape_s0", "base-ds_LasaDraw-v0_Sshape_s0",
        "tracker_LasaDraw-v0_Sshape_s0", "Linear-RDS_LasaDraw-v0_Sshape_s0",
    ])  # fmt: skip
    jobs, out, _ = bench_command.select_jobs(parser.parse_args(["bench", "--track", "newdemo"]))
    assert str(out) == "results/newdemo" and {j.protocol for j in jobs} == {"newdemo-v1"}
    assert {j.shape for j in jobs} == set(SKILL_TEST_SHAPES)  # LasaDraw only
    assert {j.agent for j in jobs} == {*SKILL.ds_agents, "zero", "base-ds", "tracker", "bc"}
    assert len(jobs) == len(grid_jobs(NEWDEMO)) == 8 * (7 + 3 + 3)
    assert not {j.agent for j in jobs} & set(NEWDEMO_NOT_RUN)


def test_the_newdemo_track_lets_reference_observers_through(env) -> None:
    spec = task_spec(env)
    assert "newdemo" in TRACKS and PROTOCOLS["newdemo-v1"] is NEWDEMO_PROTOCOL
    assert NEWDEMO_PROTOCOL.offset_shapes == SKILL_TEST_SHAPES
    follower, scored = _Follower(spec), _Follower(spec, source="scored")
    # on this track the reference a reference-conditioned agent observes is the scored demonstration
    assert track_observation_kwargs(follower, "newdemo")["reference_source"] == "scored"
    assert env_kwargs(follower, SHAPE, TRAIN_DEMOS, "newdemo")["reference_source"] == "scored"
    assert track_observation_kwargs(base_ds_agent(spec), "newdemo") == {}  # observes no reference
    for agent in (follower, scored):
        assert check_information(agent, "newdemo", TRAIN_DEMOS)[-1] == "scored reference"
    with pytest.raises(InformationError, match="scored demonstration"):
        check_information(scored, "skill", TRAIN_DEMOS)
    assert check_information(follower, "skill", TRAIN_DEMOS)[-1] == "training reference"
    with pytest.raises(ValueError, match="unknown information track"):
        check_information(follower, "nonsense", TRAIN_DEMOS)
    # and in an episode it does observe the held-out demonstration: it traces it far better
    kw = env_kwargs(follower, SHAPE, TRAIN_DEMOS, "newdemo")
    sea = {}
    for track, kwargs in (("newdemo", kw), ("skill", env_kwargs(follower, SHAPE, TRAIN_DEMOS, "skill"))):
        e = make(LASA, **kwargs)
        try:
            sea[track] = run_episode(e, follower, HELD_OUT, 0)["sea"]
        finally:
            e.close()
    assert sea["newdemo"] < sea["skill"]


def test_bc_is_refitted_on_a_copy(tmp_path, env) -> None:
    """bc's hand-over refits a copy on its data plus the demonstration (more pairs, other weights); the
    agent handed nothing keeps its weights, and the others' hand-over is their observation."""
    import torch

    from rds_gym.agents.learned import LearnedAgent
    from rds_gym.agents.training import train

    tiny = {"policy_kwargs": "dict(net_arch=dict(pi=[16], vf=[16]))", "bc": {"epochs": 2, "noisy_copies": 0}}
    result = train("bc", LASA, SHAPE, 1, 0, tmp_path / "bc", config=tiny, eval_starts="none")
    agent = LearnedAgent.load(result.path)
    assert agent.demonstration_means == "refit"
    weights = [p.detach().clone() for p in agent.model.policy.parameters()]
    handed, fields = HandOver(agent, "newdemo")(task_spec(env), HELD_OUT)
    assert handed is not agent and fields["update_seconds"] > 0 and fields["update_env_samples"] == 0
    assert handed.meta["bc_refit"]["pairs"] > agent.meta["bc"]["pairs"]
    assert all(torch.equal(p, q) for p, q in zip(weights, agent.model.policy.parameters(), strict=True))
    assert not all(torch.equal(p, q) for p, q in zip(weights, handed.model.policy.parameters(), strict=True))
    agent.meta["variant"] = "sac"  # any other learned agent takes it through its observation
    assert agent.demonstration_means == "observation" and agent.with_demonstration(None) is agent
