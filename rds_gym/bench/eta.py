"""How long the rest of a bench takes: a cost estimate per job, calibrated on the jobs finished so far.

The jobs of one bench differ about a hundredfold in cost (a PPO run of a million steps against a DS fit
evaluated from 7 starts), so an estimate from job counts (tqdm's) is off by as much: the long learned
jobs run first, and the first ones to finish make every remaining job look long. Here:

Prior cost (:func:`job_cost`)
    Each job gets a *prior* in seconds: its evaluation episodes (:func:`episode_count`, from its
    protocol: starts × conditions, plus the offset starts) at :data:`EPISODE_SECONDS` each, plus its
    training: for a learned agent that steps the environment its budget at its algorithm's price per
    step (:data:`STEP_SECONDS`), for behaviour cloning (no environment step) :data:`BC_FIT_SECONDS`, for
    a DS agent :data:`DS_FIT_SECONDS`. The prices are round medians of the committed run records (2
    cores); they only weigh one kind of job against another until jobs of that kind have finished.

Calibration (:func:`predicted_seconds`)
    A finished job measures the ratio of its duration to its prior. A job is predicted as its prior
    times the ratio pooled (Σ durations / Σ priors) over the finished jobs of its most specific *group*
    that has any (:attr:`JobCost.groups`: the same agent on the same environment, then the same kind of
    agent (ds, learned, reference) on it), else over every finished job (the machine's speed against the
    machine the prices come from), else 1.

Remaining time (:func:`eta_seconds`)
    The local backend hands the jobs out in order, each to the first free worker; the estimate
    schedules the rest the same way: the running jobs keep their workers for what their prediction has
    left (none once they overrun it), then each queued job goes to the worker that frees first. The
    estimate is when the last worker is done.

:class:`EtaTracker` keeps the state of a run (which jobs run since when, which finished in how long)
from the order the jobs were handed out and the moments they finished, and tells a worker's start-up
apart from its first job's compute time.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "BC_FIT_SECONDS",
    "DS_FIT_SECONDS",
    "EPISODE_SECONDS",
    "STEP_SECONDS",
    "EtaTracker",
    "JobCost",
    "episode_count",
    "eta_seconds",
    "format_seconds",
    "job_cost",
    "predicted_seconds",
]

EPISODE_SECONDS = 0.3
"""Seconds per evaluation episode (committed records: 0.1-0.8 s, median 0.3 s over all agents)."""

STEP_SECONDS: dict[str, float] = {"PPO": 1.2e-3, "SAC": 5.2e-3, "TQC": 12.5e-3}
"""Training seconds per environment step by SB3 algorithm (committed records' medians: PPO and its
variants 1.2 ms, SAC and its variants 5.2 ms, TQC 12.5 ms); an algorithm not listed is priced as PPO."""

BC_FIT_SECONDS = 50.0
"""Behaviour cloning's fit (its pairs built from the demonstrations, 200 epochs; no environment step)."""

DS_FIT_SECONDS = 2.0
"""A DS method's fit on 3 demonstrations (committed records: 0.5-4 s)."""

DEMONSTRATIONS_PER_TASK = 7
"""Starts a task's evaluation runs from: LASA has 7 demonstrations per shape, JointReshape 7 starts."""


def episode_count(env_id: str, shape: str | None, protocol: Any) -> int:
    """The evaluation episodes :func:`rds_gym.bench.evaluate.evaluate_agent` runs for a job on
    ``env_id`` / ``shape`` under ``protocol``: every start under every condition (clean only where the
    protocol runs no perturbation), plus each seen start at each non-zero offset × draws where it runs
    offsets."""
    from rds_gym.bench.evaluate import CONDITIONS
    from rds_gym.envs import is_lasa
    from rds_gym.protocol import TRAIN_DEMOS

    conditions = len(CONDITIONS) if protocol.runs_perturbations(shape) else 1
    n = DEMONSTRATIONS_PER_TASK * conditions
    if is_lasa(env_id) and protocol.runs_offsets(shape):
        n += len(TRAIN_DEMOS) * sum(1 for o in protocol.offsets_mm if o != 0) * protocol.draws
    return n


@dataclass(frozen=True)
class JobCost:
    """A job's prior cost and the groups its calibration pools over, most specific first."""

    prior: float
    """Seconds on the machine the prices come from (:func:`job_cost`)."""
    groups: tuple[str, ...] = ()
    """Calibration groups, most specific first (e.g. ``("ppo@LasaDraw-v0", "learned@LasaDraw-v0")``)."""

    def __post_init__(self) -> None:
        if not self.prior > 0:
            raise ValueError(f"a job's prior cost must be positive seconds, got {self.prior!r}")


def _train_seconds(job: Any) -> float:
    from rds_gym.bench.runner import AGENT_KINDS

    kind = AGENT_KINDS[job.kind]
    if not kind.learned:
        return DS_FIT_SECONDS if job.kind == "ds" else 0.0
    from rds_gym.agents.variant import get_variant

    try:
        variant = get_variant(job.agent)
    except ValueError:  # a learned kind registered outside the variant registry: priced as PPO
        return job.timesteps * STEP_SECONDS["PPO"]
    if not variant.steps_environment:
        return BC_FIT_SECONDS
    return job.timesteps * STEP_SECONDS.get(variant.algo_name, STEP_SECONDS["PPO"])


def job_cost(job: Any) -> JobCost:
    """The prior cost of a :class:`~rds_gym.bench.runner.Job` (see the module notes) and its groups."""
    from rds_gym.bench.protocol import PROTOCOLS

    env = job.env_id.split("/")[-1]
    episodes = episode_count(job.env_id, job.shape, PROTOCOLS[job.protocol])
    prior = episodes * EPISODE_SECONDS + _train_seconds(job)
    size = f"{env}/{episodes}ep"
    return JobCost(
        prior, (f"{job.agent}@{size}", f"{job.kind}@{size}", f"{job.agent}@{env}", f"{job.kind}@{env}")
    )


def _ratios(finished: Iterable[tuple[JobCost, float]]) -> tuple[dict[str, float], float]:
    """Pooled measured / prior ratios per group, and over every finished job (1 without any)."""
    sums: dict[str, list[float]] = {}
    total = [0.0, 0.0]
    for cost, seconds in finished:
        if not seconds >= 0:
            raise ValueError(f"a finished job's duration must be non-negative seconds, got {seconds!r}")
        for group in cost.groups:
            s = sums.setdefault(group, [0.0, 0.0])
            s[0] += seconds
            s[1] += cost.prior
        total[0] += seconds
        total[1] += cost.prior
    overall = total[0] / total[1] if total[1] > 0 else 1.0
    return {g: s[0] / s[1] for g, s in sums.items()}, overall


def predicted_seconds(cost: JobCost, finished: Sequence[tuple[JobCost, float]]) -> float:
    """``cost``'s duration predicted from the ``finished`` jobs' (cost, measured seconds): its prior
    times the pooled ratio of its most specific group with a finished job, else of all of them."""
    ratios, overall = _ratios(finished)
    ratio = next((ratios[g] for g in cost.groups if g in ratios), overall)
    return cost.prior * ratio


def eta_seconds(
    finished: Sequence[tuple[JobCost, float]],
    running: Sequence[tuple[JobCost, float]],
    queued: Sequence[JobCost],
    workers: int,
) -> float:
    """Seconds until the last job is done: ``finished`` (cost, measured seconds) calibrate the
    predictions; ``running`` (cost, seconds since it started) keep a worker each for what their
    prediction has left (0 once overrun); ``queued`` jobs are handed out in order, each to the first
    free worker, as the local backend does."""
    if workers < 1:
        raise ValueError(f"workers must be at least 1, got {workers!r}")
    if len(running) > workers:
        raise ValueError(f"{len(running)} running jobs on {workers} workers")
    ratios, overall = _ratios(finished)

    def predict(cost: JobCost) -> float:
        return cost.prior * next((ratios[g] for g in cost.groups if g in ratios), overall)

    free = [max(predict(cost) - elapsed, 0.0) for cost, elapsed in running]
    free += [0.0] * (workers - len(free))
    heapq.heapify(free)
    for cost in queued:
        heapq.heappush(free, heapq.heappop(free) + predict(cost))
    return max(free)


def format_seconds(seconds: float) -> str:
    """``seconds`` as ``m:ss`` or ``h:mm:ss``."""
    s = max(0, round(seconds))
    h, rest = divmod(s, 3600)
    m, s = divmod(rest, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class EtaTracker:
    """The ETA of a bench run from the order its jobs are handed out and the moments they finish.

    :meth:`start` gives the jobs of one :func:`~rds_gym.bench.runner.run_jobs` call in the order they
    are handed out (and, optionally, the jobs of the calls still to come, which only queue after them);
    the first ``workers`` start at once, and each finished job (:meth:`finish`) frees its worker for the
    next. Finished jobs calibrate every later call's predictions too (one machine, one run).

    **Worker start-up.** The first job of each worker also pays for starting it (a fresh process
    importing PyTorch, PyBullet and the agents: seconds on an idle machine, minutes on a loaded one),
    which no later job pays. Given the job's own compute time (``seconds``, the record's
    ``wall_clock_s``, measured inside the worker), only that calibrates the cost estimate, and the rest
    of the first jobs' time is the start-up: subtracted from the running first jobs' elapsed time, and
    counted once more for each later call (whose workers start afresh).
    """

    def __init__(self, workers: int, cost: Any = job_cost) -> None:
        if workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers!r}")
        self.workers = workers
        self._cost = cost
        self.finished: list[tuple[JobCost, float]] = []
        self.startups: list[float] = []
        """Measured worker start-ups (a first job's time less its own compute time)."""
        self._running: dict[str, tuple[JobCost, float, bool]] = {}
        self._queue: list[tuple[str, JobCost]] = []
        self._later: list[JobCost] = []
        self._later_starts = 0

    def start(
        self, jobs: Sequence[Any], now: float, later: Sequence[Any] = (), later_starts: int = 0
    ) -> None:
        """``jobs`` (in the order they are handed out) start being run at ``now`` on fresh workers;
        ``later`` run after them, in ``later_starts`` more calls (each starting its workers)."""
        self._queue = [(j.job_id, self._cost(j)) for j in jobs]
        self._later = [self._cost(j) for j in later]
        self._later_starts = later_starts
        self._running = {}
        self._dispatch(now, first=True)

    def _dispatch(self, now: float, first: bool = False) -> None:
        while self._queue and len(self._running) < self.workers:
            job_id, cost = self._queue.pop(0)
            self._running[job_id] = (cost, now, first)

    def finish(self, job_id: str, now: float, seconds: float | None = None) -> None:
        """The job ``job_id`` finished at ``now`` (its own compute time ``seconds``, if known); the next
        queued job takes its worker."""
        if job_id not in self._running:
            raise KeyError(f"job {job_id!r} is not running")
        cost, started, first = self._running.pop(job_id)
        took = max(now - started, 0.0)
        if seconds is not None and 0 <= seconds <= took:
            if first:
                self.startups.append(took - seconds)
            took = seconds
        self.finished.append((cost, took))
        self._dispatch(now)

    def startup(self) -> float:
        """The mean measured worker start-up (0 before any first job finished with its compute time)."""
        return sum(self.startups) / len(self.startups) if self.startups else 0.0

    def remaining(self, now: float) -> float:
        """Seconds until every started and later job is done, estimated at ``now``."""
        startup = self.startup()
        running = [
            (cost, max(now - t - (startup if first else 0.0), 0.0))
            for cost, t, first in self._running.values()
        ]
        queued = [cost for _, cost in self._queue] + self._later
        return eta_seconds(self.finished, running, queued, self.workers) + self._later_starts * startup
