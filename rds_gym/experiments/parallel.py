"""Experiment jobs over shapes, in worker processes (one BLAS thread each), with a progress counter."""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import TypeVar

from rds_gym import validation
from rds_gym.workers import run_in_workers

__all__ = ["parallel_map", "default_workers", "wall_time"]

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """Worker processes for experiment jobs: ``RDS_GYM_WORKERS`` if set, else ``min(2, cpu count)``."""
    return validation.env_int("RDS_GYM_WORKERS", default=max(1, min(2, os.cpu_count() or 1)), minimum=1)


def wall_time(elapsed: float, workers: int | None) -> str:
    """How a report states what its run cost: ``"wall time 529 s with 2 worker process(es)"``
    (``workers`` None: :func:`default_workers`, what :func:`parallel_map` used)."""
    n = default_workers() if workers is None else int(workers)
    return f"wall time {elapsed:.0f} s with {n} worker process(es)"


def _init_worker() -> None:
    # GP matrices here hold a few hundred points: more than one BLAS thread per process only contends.
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1)


def parallel_map(
    fn: Callable[[T], R],
    items: Sequence[T],
    workers: int | None = None,
    label: str = "jobs",
    progress: bool = True,
) -> list[R]:
    """``[fn(item) for item in items]``, in ``workers`` processes (in order), with a counter on stderr.

    ``fn`` must be a module-level function (it is pickled). ``workers=1`` runs in this process. Ctrl-C
    stops the workers at once (:func:`rds_gym.workers.run_in_workers`).
    """
    workers = default_workers() if workers is None else validation.positive_int("workers", workers)
    n = len(items)
    t0 = time.perf_counter()

    def tick(done: int) -> None:
        if progress:
            end = "\n" if done == n else ""
            sys.stderr.write(f"\r[{label}] {done}/{n} ({time.perf_counter() - t0:.0f} s){end}")
            sys.stderr.flush()

    out: list[R] = []
    if workers == 1 or n <= 1:
        for i, item in enumerate(items):
            out.append(fn(item))
            tick(i + 1)
        return out
    results: dict[int, R] = {}

    def collect(i: int, res: R) -> None:
        results[i] = res
        tick(len(results))

    run_in_workers(items, fn, workers=workers, report=collect, initializer=_init_worker)
    return [results[i] for i in range(n)]
