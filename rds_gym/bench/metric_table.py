"""The bench's one table of per-episode metrics: what each is, how an episode gives it, how it is summed up.

Every consumer reads :data:`METRICS`: the evaluation (:func:`rds_gym.bench.evaluate.evaluate_agent`
adds the metrics with a ``compute`` to each episode's record), the tables
(:func:`rds_gym.bench.tables.episode_rows` keeps them in the episode rows and ``episodes.csv``,
:func:`rds_gym.bench.tables.agent_table` aggregates them per agent) and the summary (the per-agent
table's columns, :func:`rds_gym.bench.summary.columns`). A new metric is one :class:`Metric` here
(or :func:`register`\\ ed by an extension): it then appears in every episode record, in
``episodes.csv`` and in the summary's per-agent table.

The built-in metrics come from the episode loop itself (:func:`rds_gym.agents.episodes.run_episode`:
``compute`` is ``None``); see there and :mod:`rds_gym.metrics` for their definitions. Units are the
task's: LASA positions in mm (SEA in mm²), JointReshape's in radians.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

__all__ = [
    "EPISODE_CONTEXT",
    "Episode",
    "METRICS",
    "Metric",
    "compute_metrics",
    "episode_fields",
    "metric",
    "register",
    "summary_columns",
]


@dataclass(frozen=True)
class Episode:
    """What a metric's ``compute`` is given after an episode: the episode loop's ``record``, the
    environment it ran in (still at its end: ``env.unwrapped.task.score.path`` holds every step), the
    task's :class:`~rds_gym.envs.spec.TaskSpec`, the reference index ``demo`` and the ``condition``."""

    record: dict[str, Any]
    env: Any
    spec: Any
    demo: int
    condition: str


@dataclass(frozen=True)
class Metric:
    """One per-episode metric of the bench."""

    name: str
    """Its key in the episode record and its ``episodes.csv`` column."""
    label: str
    """Its header in the summary's per-agent table (``seen`` / ``held-out`` appended per split)."""
    unit: str
    """Its unit (``""`` for a rate or a count)."""
    better: Literal["lower", "higher"]
    """Which way is better."""
    aggregate: Literal["median", "mean"] = "median"
    """How the per-agent table sums its episodes up (a rate is the ``mean`` of booleans)."""
    by_split: bool = False
    """Per split: seen and held-out starts separately (``<key>_seen``, ``<key>_held_out``)."""
    interval: bool = False
    """With a bootstrap 95 % interval in the per-agent table (``<key>[_split]_ci``)."""
    table_key: str | None = None
    """Its key in the per-agent table (default ``name``; ``stalled`` is aggregated as ``stall_rate``)."""
    column: int | None = None
    """Its place among the summary table's metric columns (``None``: in the records and CSV only)."""
    compute: Callable[[Episode], Any] | None = None
    """How an episode gives it; ``None``: the episode loop's record already holds it."""

    def __post_init__(self) -> None:
        if self.better not in ("lower", "higher"):
            raise ValueError(f"metric {self.name}: better must be 'lower' or 'higher', got {self.better!r}")
        if self.aggregate not in ("median", "mean"):
            raise ValueError(
                f"metric {self.name}: aggregate must be 'median' or 'mean', got {self.aggregate!r}"
            )

    @property
    def key(self) -> str:
        """Its key in the per-agent table."""
        return self.table_key or self.name


EPISODE_CONTEXT: tuple[str, ...] = (
    "agent", "kind", "env_id", "shape", "seed", "condition", "split", "demo", "offset_mm", "draw",
)  # fmt: skip
"""The fields of ``episodes.csv`` before the metrics: which episode a row is."""
RUN_FIELDS: tuple[str, ...] = (
    "env_samples", "train_seconds", "wall_clock_s", "observes", "update_means", "update_seconds",
    "update_env_samples",
)  # fmt: skip
"""The fields after them: the run's cost and what the agent observed or was handed."""

METRICS: list[Metric] = [
    Metric("success", "success", "", "higher", "mean", interval=True, column=4),
    Metric("success_loose", "success (5× tol.)", "", "higher", "mean", column=5),
    Metric("stalled", "stall rate", "", "lower", "mean", interval=True, table_key="stall_rate", column=6),
    Metric("final_distance", "final dist.", "task units (mm)", "lower", column=7),
    Metric("time_to_goal", "time to goal [s]", "s", "lower", column=8),
    Metric("sea", "SEA", "task units² (mm²)", "lower", by_split=True, interval=True, column=1),
    Metric("sea_floor", "SEA floor", "task units² (mm²)", "lower", column=3),
    Metric("shape_error", "shape err.", "task units (mm)", "lower", by_split=True, column=2),
    Metric("steps", "steps", "", "lower"),
    Metric("return", "return", "", "higher"),
]
"""The bench's metrics, in ``episodes.csv``'s order."""


def register(new: Metric) -> Metric:
    """Add ``new`` to :data:`METRICS` (a name already there is a ``ValueError``); returns it."""
    if any(m.name == new.name for m in METRICS):
        raise ValueError(f"a metric named {new.name!r} is already in the table")
    METRICS.append(new)
    return new


def metric(name: str) -> Metric:
    """The metric called ``name`` (``KeyError`` naming the known ones)."""
    for m in METRICS:
        if m.name == name:
            return m
    raise KeyError(f"no metric {name!r} in the table (it has {', '.join(m.name for m in METRICS)})")


def episode_fields() -> tuple[str, ...]:
    """The columns of ``episodes.csv``: the episode's context, every metric, the run's fields."""
    return (*EPISODE_CONTEXT, *(m.name for m in METRICS), *RUN_FIELDS)


def compute_metrics(episode: Episode) -> dict[str, Any]:
    """The values of the metrics that have a ``compute``, for one episode."""
    return {m.name: m.compute(episode) for m in METRICS if m.compute is not None}


def summary_columns() -> list[tuple[str, str]]:
    """``(per-agent table key, header)`` of every metric with a ``column``, in column order."""
    out: list[tuple[str, str]] = []
    for m in sorted((m for m in METRICS if m.column is not None), key=lambda m: m.column or 0):
        ci = "_ci" if m.interval else ""
        if m.by_split:
            out += [
                (f"{m.key}_seen{ci}", f"{m.label} seen"),
                (f"{m.key}_held_out{ci}", f"{m.label} held-out"),
            ]
        else:
            out.append((f"{m.key}{ci}", m.label))
    return out
