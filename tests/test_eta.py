"""The bench's ETA (:mod:`rds_gym.bench.eta`): per-job priors, online calibration, the rest's schedule."""

from __future__ import annotations

import heapq
import json
from pathlib import Path

import pytest

from rds_gym import bench
from rds_gym.bench import eta, grid
from rds_gym.bench.eta import EtaTracker, JobCost, episode_count, eta_seconds, job_cost, predicted_seconds
from rds_gym.bench.protocol import FULL_PROTOCOL, QUICK_PROTOCOL
from rds_gym.bench.runner import Job

ROOT = Path(__file__).resolve().parents[1]
LASA, JOINT = grid.LASA, grid.JOINT


def cost(prior: float, *groups: str) -> JobCost:
    return JobCost(prior, groups)


# -- the pure function: analytic cases ---------------------------------------------------------------
def test_without_finished_jobs_the_priors_are_the_prediction():
    assert eta_seconds([], [], [cost(10, "a"), cost(20, "b")], workers=1) == pytest.approx(30)
    # two workers, handed out in order to the first free one: 10 | 20, then 5 on the first
    assert eta_seconds([], [], [cost(10), cost(20), cost(5)], workers=2) == pytest.approx(20)
    # a long job cannot be split: 100 on one worker, the two short ones on the other
    assert eta_seconds([], [], [cost(100), cost(1), cost(1)], workers=2) == pytest.approx(100)


def test_each_group_is_calibrated_by_its_own_finished_jobs():
    finished = [(cost(10, "a"), 20.0), (cost(10, "b"), 5.0)]  # a runs 2x its prior, b 0.5x
    assert predicted_seconds(cost(3, "a"), finished) == pytest.approx(6)
    assert predicted_seconds(cost(3, "b"), finished) == pytest.approx(1.5)
    # a group with no finished job: the pooled ratio of every finished job, (20 + 5) / (10 + 10)
    assert predicted_seconds(cost(4, "c"), finished) == pytest.approx(5)
    assert eta_seconds(finished, [], [cost(3, "a"), cost(3, "b"), cost(4, "c")], 1) == pytest.approx(12.5)


def test_the_most_specific_group_with_data_wins_and_pools_its_jobs():
    finished = [
        (cost(10, "dmp@7ep", "ds@7ep", "dmp", "ds"), 30.0),  # ratio 3
        (cost(10, "seds@7ep", "ds@7ep", "seds", "ds"), 10.0),  # ratio 1
        (cost(100, "seds@268ep", "ds@268ep", "seds", "ds"), 400.0),  # ratio 4
    ]
    # the same agent on the same size of job
    assert predicted_seconds(cost(1, "dmp@7ep", "ds@7ep", "dmp", "ds"), finished) == pytest.approx(3)
    # another agent on that size: the kind on that size, (30 + 10) / (10 + 10)
    assert predicted_seconds(cost(1, "gp@7ep", "ds@7ep", "gp", "ds"), finished) == pytest.approx(2)
    # dmp on another size: dmp's own jobs of any size
    assert predicted_seconds(cost(1, "dmp@268ep", "ds@268ep", "dmp", "ds"), finished) == pytest.approx(4)
    # nothing in common: every finished job, 440 / 120
    assert predicted_seconds(cost(1, "ppo"), finished) == pytest.approx(440 / 120)


def test_running_jobs_keep_their_worker_for_what_is_left_of_their_prediction():
    # 10 s predicted, 4 s elapsed: 6 s left on that worker; the other takes 3 then 3
    assert eta_seconds([], [(cost(10), 4.0)], [cost(3), cost(3)], 2) == pytest.approx(6)
    # a running job calibrated by a finished one of its group: 10 x 2 - 4 = 16 s left
    assert eta_seconds([(cost(5, "a"), 10.0)], [(cost(10, "a"), 4.0)], [], 1) == pytest.approx(16)
    # an overrun job is counted as done any moment
    assert eta_seconds([], [(cost(10), 15.0)], [cost(3)], 1) == pytest.approx(3)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="workers must be at least 1"):
        eta_seconds([], [], [cost(1)], 0)
    with pytest.raises(ValueError, match="3 running jobs on 2 workers"):
        eta_seconds([], [(cost(1), 0.0)] * 3, [], 2)
    with pytest.raises(ValueError, match="prior cost must be positive"):
        JobCost(0.0)
    with pytest.raises(ValueError, match="duration must be non-negative"):
        predicted_seconds(cost(1), [(cost(1), float("nan"))])


def test_the_tracker_hands_jobs_out_in_order_as_the_local_backend_does():
    jobs = [Job(a, LASA, "Angle", protocol=QUICK_PROTOCOL.name) for a in ("DMP", "SEDS", "Linear+RDS")]
    priors = {"DMP": 10.0, "SEDS": 20.0, "Linear+RDS": 10.0}
    tracker = EtaTracker(2, cost=lambda j: JobCost(priors[j.agent], ("ds",)))
    tracker.start(jobs, now=100.0)
    assert tracker.remaining(100.0) == pytest.approx(20)  # 10 | 20, then 10 after the first
    tracker.finish(jobs[0].job_id, now=120.0)  # DMP took 20 s: ds jobs take 2x their prior
    # SEDS runs since 100 (40 s predicted, 20 s elapsed); Linear+RDS since 120 (20 s predicted)
    assert tracker.remaining(120.0) == pytest.approx(20)
    tracker.finish(jobs[2].job_id, now=125.0)  # 5 s for a 10 s prior: ratio (20 + 5) / 20
    assert tracker.remaining(125.0) == pytest.approx(20 * 1.25 - 25)
    with pytest.raises(KeyError, match="is not running"):
        tracker.finish(jobs[2].job_id, now=126.0)
    # the jobs of a later call queue after this call's
    tracker.start([], now=130.0, later=jobs[:1])
    assert tracker.remaining(130.0) == pytest.approx(10 * 1.25)


def test_the_tracker_tells_a_workers_start_up_from_its_first_jobs_compute_time():
    jobs = [
        Job(a, LASA, "Angle", protocol=QUICK_PROTOCOL.name) for a in ("DMP", "SEDS", "Linear+RDS", "SEDS+RDS")
    ]
    tracker = EtaTracker(2, cost=lambda j: JobCost(10.0, ("ds",)))
    tracker.start(jobs[:3], now=0.0, later=jobs[3:], later_starts=1)
    # DMP: 30 s from the start, 10 s of them its own compute time: a 20 s start-up, ratio 1
    tracker.finish(jobs[0].job_id, now=30.0, seconds=10.0)
    assert tracker.startup() == pytest.approx(20) and tracker.finished[-1][1] == pytest.approx(10)
    # SEDS (a first job: 30 - 20 s of compute, nothing left) | Linear+RDS 10 s; then SEDS+RDS's call:
    # its own workers' start-up, 20 s, then 10 s on the worker SEDS frees
    assert tracker.remaining(30.0) == pytest.approx(10 + 20)
    # a compute time longer than the time it took (another clock) is not trusted
    tracker.finish(jobs[1].job_id, now=40.0, seconds=99.0)
    assert tracker.finished[-1][1] == pytest.approx(40) and tracker.startups == [20.0]


# -- the priors ----------------------------------------------------------------------------------------
def test_the_episode_count_is_the_one_evaluate_agent_runs():
    # a committed record of a test shape: 7 starts x 4 conditions + 3 seen x 4 offsets x 20 draws run,
    # and the 3 zero-offset rows copied from the clean starts (not run again)
    rec = json.loads((ROOT / "results/bench/runs/DMP_LasaDraw-v0_Angle_s0.json").read_text())
    copied = sum(1 for e in rec["episodes"] if e["condition"] == "offset" and e.get("offset_mm") == 0)
    assert episode_count(LASA, "Angle", FULL_PROTOCOL) == len(rec["episodes"]) - copied == 268
    assert episode_count(LASA, "Zshape", FULL_PROTOCOL) == 7  # clean starts only off the test shapes
    assert episode_count(LASA, "Sshape", QUICK_PROTOCOL) == 28 + 3 * 4 * 2
    assert episode_count(JOINT, None, FULL_PROTOCOL) == 28


def test_priors_weigh_training_budgets_by_algorithm_and_bc_by_its_fit():
    p = FULL_PROTOCOL.name
    ppo = job_cost(Job("ppo", LASA, "Angle", 0, 1_000_000, p))
    ppo_short = job_cost(Job("ppo", LASA, "Angle", 0, 100_000, p))
    sac = job_cost(Job("sac", LASA, "Angle", 0, 100_000, p))
    bc, bc_long = (job_cost(Job("bc", LASA, "Angle", 0, n, p)) for n in (100_000, 1_000_000))
    ds = job_cost(Job("DMP", LASA, "Zshape", protocol=p))
    evaluation = 268 * eta.EPISODE_SECONDS
    assert ppo.prior - ppo_short.prior == pytest.approx(900_000 * eta.STEP_SECONDS["PPO"])
    assert sac.prior - evaluation == pytest.approx(100_000 * eta.STEP_SECONDS["SAC"])
    assert bc.prior == bc_long.prior == pytest.approx(evaluation + eta.BC_FIT_SECONDS)  # no env step
    assert ds.prior == pytest.approx(7 * eta.EPISODE_SECONDS + eta.DS_FIT_SECONDS)
    assert ppo.prior > 100 * ds.prior
    assert ppo.groups == ("ppo@LasaDraw-v0/268ep", "learned@LasaDraw-v0/268ep", "ppo@LasaDraw-v0",
                          "learned@LasaDraw-v0")  # fmt: skip


def _replay(grid: bench.Grid, folder: Path, workers: tuple[int, ...]) -> dict[int, list[float]]:
    """The ETA after each finished job / the truth, replaying the committed records' durations in the
    grid's order on each number of ``workers`` (after the first 3 jobs, while more than a tenth is left)."""
    jobs = [j for j in bench.grid_jobs(grid) if (folder / "runs" / f"{j.job_id}.json").is_file()]
    took = {
        j.job_id: json.loads((folder / "runs" / f"{j.job_id}.json").read_text())["wall_clock_s"] for j in jobs
    }
    out = {}
    for n in workers:
        free, done = [(0.0, i) for i in range(n)], {}
        for j in jobs:
            t, i = heapq.heappop(free)
            done[j.job_id] = t + took[j.job_id]
            heapq.heappush(free, (done[j.job_id], i))
        total = max(done.values())
        tracker = EtaTracker(n)
        tracker.start(jobs, 0.0)
        ratios = out.setdefault(n, [])
        for k, job_id in enumerate(sorted(done, key=done.__getitem__)):
            tracker.finish(job_id, done[job_id])
            left = total - done[job_id]
            if k >= 2 and left > 0.1 * total:
                ratios.append(tracker.remaining(done[job_id]) / left)
    return out


def test_on_the_committed_offsets_grid_the_eta_is_within_2x_after_the_first_jobs():
    # The 443 committed records of the offsets grid (PPO at 1 M steps to DS fits on 7 starts), replayed
    # in the grid's order on 1 and 2 workers; a count-based ETA is off by 20x and more here.
    folder = ROOT / "results" / "bench"
    if len(list((folder / "runs").glob("*.json"))) < 400:
        pytest.skip("the committed offsets records are not in this checkout")
    for workers, ratios in _replay(bench.FULL, folder, (1, 2)).items():
        assert len(ratios) > 100, workers
        assert 0.5 <= min(ratios) and max(ratios) <= 2.0, (workers, min(ratios), max(ratios))
