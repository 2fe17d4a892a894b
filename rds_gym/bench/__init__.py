"""The comparison bench: agents × shapes × seeds → ``results/bench/``.

``rds-gym bench`` runs the :data:`FULL` grid (resumable), ``rds-gym bench --quick`` the :data:`QUICK` one.
See :mod:`rds_gym.bench.grid` for the grids and their jobs, :mod:`rds_gym.bench.protocol` for the
comparison protocol (shapes, starts, measures, intervals), :mod:`rds_gym.bench.evaluate` for the
episodes every agent runs, :mod:`rds_gym.bench.runner` for jobs, the store and the backends,
:mod:`rds_gym.bench.tables` for the tables, :mod:`rds_gym.bench.summary` for writing them,
:mod:`rds_gym.bench.command` for the command. This package's face re-exports the names below.
"""

from __future__ import annotations

from rds_gym.bench.grid import (
    EXCLUDED_DS_AGENTS,
    FULL,
    NEWDEMO,
    NEWDEMO_NOT_RUN,
    QUICK,
    QUICK_NEWDEMO,
    QUICK_SKILL,
    SKILL,
    TABLE_I_AGENTS,
    TEST_SHAPES,
    TUNING_SHAPES,
    Grid,
    grid_jobs,
)
from rds_gym.bench.runner import Job, load_records, run_jobs
from rds_gym.bench.score import ScoreReport, score_agent

__all__ = [
    "Grid",
    "ScoreReport",
    "score_agent",
    "QUICK",
    "FULL",
    "SKILL",
    "QUICK_SKILL",
    "NEWDEMO",
    "QUICK_NEWDEMO",
    "NEWDEMO_NOT_RUN",
    "TABLE_I_AGENTS",
    "grid_jobs",
    "Job",
    "run_jobs",
    "load_records",
    "TEST_SHAPES",
    "EXCLUDED_DS_AGENTS",
    "TUNING_SHAPES",
]
