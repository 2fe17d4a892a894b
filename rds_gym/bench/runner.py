"""Bench jobs, the resumable store, and the backends that run jobs in parallel.

A job is one agent on one environment / shape / seed: fit or train it, then evaluate it with the one
protocol (:mod:`rds_gym.bench.evaluate`). Each finished job is one JSON file under ``out/runs/``,
written atomically, so an interrupted bench loses only the jobs under way: a rerun skips every job
whose file says ``"status": "ok"`` and retries the failed ones. A failed job is recorded with its
error and the rest go on.

Backends: ``"local"`` (worker processes on this machine, the default) and ``"ray"`` (a Ray cluster at
``address``, or a local Ray instance when no address is given).
"""

from __future__ import annotations

import json
import os
import socket
import time
import traceback
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any

from rds_gym import validation
from rds_gym.persistence import atomic_write_bytes

__all__ = ["Job", "run_job", "run_jobs", "load_records", "PPO_VARIANTS", "check_ray_address"]

PPO_VARIANTS = ("ppo", "bc-ppo", "residual-ppo")


@dataclass(frozen=True)
class Job:
    """One bench run. ``agent`` is a registry method name (a DS agent) or a PPO variant."""

    agent: str
    env_id: str
    shape: str | None
    seed: int = 0
    timesteps: int = 0

    @property
    def kind(self) -> str:
        return "ppo" if self.agent in PPO_VARIANTS else "ds"

    @property
    def job_id(self) -> str:
        env = self.env_id.split("/")[-1]
        shape = self.shape or "-"
        steps = f"_{self.timesteps}" if self.kind == "ppo" else ""
        return f"{self.agent}_{env}_{shape}_s{self.seed}{steps}".replace("+", "-").replace("/", "-")


def _limit_threads() -> None:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass


def run_job(job: Job, out: str | os.PathLike) -> dict[str, Any]:
    """Run ``job`` (fit/train + evaluate) and write its record to ``out/runs/<job_id>.json``."""
    _limit_threads()
    out = Path(out)
    (out / "runs").mkdir(parents=True, exist_ok=True)
    record: dict[str, Any] = {"job": asdict(job), "job_id": job.job_id, "kind": job.kind}
    t0 = time.perf_counter()
    try:
        record.update(_execute(job, out))
        record["status"] = "ok"
    except Exception as exc:  # noqa: BLE001 - recorded, the bench goes on
        record["status"] = "error"
        record["error"] = f"{type(exc).__name__}: {exc}"
        record["traceback"] = traceback.format_exc()
    record["wall_clock_s"] = time.perf_counter() - t0
    atomic_write_bytes(out / "runs" / f"{job.job_id}.json", json.dumps(record).encode())
    return record


def _execute(job: Job, out: Path) -> dict[str, Any]:
    import gymnasium as gym

    import rds_gym  # noqa: F401
    from rds_gym.bench.evaluate import evaluate_agent
    from rds_gym.envs import task_spec

    kwargs: dict[str, Any] = {} if job.shape is None else {"shape": job.shape}
    agent: Any
    if job.kind == "ds":
        from rds_gym.agents.ds_agent import DSAgent

        env = gym.make(job.env_id, **kwargs)
        try:
            spec = task_spec(env)
            demos = tuple(range(min(3, len(spec.demonstrations))))
            agent = DSAgent.from_spec(spec, job.agent, demos=demos)
        finally:
            env.close()
        train = {"train_seconds": agent.fit_seconds_, "env_samples": 0, "curve": []}
    else:
        from rds_gym.agents import ppo

        result = ppo.train(
            job.agent, job.env_id, job.shape, job.timesteps, job.seed, out / "models" / job.job_id
        )
        # As rl-zoo users do: the checkpoint that did best on the *training* starts (EvalCallback's
        # best model; held-out starts never select), else the final one.
        best = Path(result.path) / "best"
        agent = ppo.load(best if best.is_dir() else result.path)
        curve = result.curve
        if hasattr(curve, "to_dict"):
            curve = curve.to_dict("records")
        train = {
            "train_seconds": result.wall_clock_s,
            "env_samples": int(result.env_steps),
            "curve": curve,
            "checkpoint": "best" if best.is_dir() else "final",
        }
    episodes = evaluate_agent(agent, job.env_id, job.shape, seed=job.seed)
    return {**train, "episodes": episodes}


def load_records(out: str | os.PathLike) -> list[dict[str, Any]]:
    """Every job record under ``out/runs/`` (a corrupt file is reported as a failed record)."""
    records = []
    for path in sorted((Path(out) / "runs").glob("*.json")):
        try:
            records.append(json.loads(path.read_text()))
        except (OSError, json.JSONDecodeError) as exc:
            records.append({"job_id": path.stem, "status": "error", "error": f"unreadable record: {exc}"})
    return records


def _done(out: Path) -> set[str]:
    return {r["job_id"] for r in load_records(out) if r.get("status") == "ok"}


def check_ray_address(address: str, timeout: float = 5.0) -> None:
    """Raise ``ConnectionError`` unless something answers at a Ray ``host:port`` address."""
    if address in ("auto", "local"):
        return
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"Ray address must be host:port (or 'auto'), got {address!r}")
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise ConnectionError(f"no Ray cluster answers at {address}: {exc}") from None


def run_jobs(
    jobs: Iterable[Job],
    out: str | os.PathLike,
    backend: str = "local",
    workers: int = 2,
    address: str | None = None,
    resume: bool = True,
    progress: Callable[[int, int, dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run ``jobs`` (skipping finished ones when ``resume``) on ``backend``; returns the new records."""
    validation.choice("backend", backend, ("local", "ray"))
    workers = validation.positive_int("workers", workers)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    done = _done(out) if resume else set()
    todo = [j for j in jobs if j.job_id not in done]
    records: list[dict[str, Any]] = []

    def report(rec: dict[str, Any]) -> None:
        records.append(rec)
        if progress is not None:
            progress(len(records), len(todo), rec)

    if not todo:
        return records
    if backend == "local":
        if workers == 1:
            for job in todo:
                report(run_job(job, out))
            return records
        with ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn")) as pool:
            futures = [pool.submit(run_job, job, str(out)) for job in todo]
            for fut in as_completed(futures):
                report(fut.result())
        return records
    try:
        import ray
    except ImportError:
        raise ImportError("the ray backend needs Ray: pip install -c constraints.txt 'ray==2.60'") from None
    if address is not None:
        check_ray_address(address)
    started = not ray.is_initialized()
    if started:
        if address is None:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(run_job)
        pending = [remote.remote(job, str(out.resolve())) for job in todo]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            report(ray.get(ready[0]))
    finally:
        if started:
            ray.shutdown()
    return records
