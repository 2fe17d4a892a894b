"""Where a learned baseline's search (:mod:`rds_gym.agents.search`, whose docstring holds the protocol)
tunes: an environment, its tuning units, its validation starts' offset and the floor under its SEA."""

from __future__ import annotations

from dataclasses import dataclass

from rds_gym import validation
from rds_gym.agents.training import LASA_ENV_ID
from rds_gym.envs.tasks.joint_reshape import START_NOISE as JOINT_START_NOISE
from rds_gym.protocol import TUNING_SHAPES

VALIDATION_OFFSET_MM = 2.0
"""LasaDraw's validation starts: the training starts offset uniformly by up to this much per axis."""
JOINT_ENV_ID = "rds_gym/JointReshape-v0"


@dataclass(frozen=True)
class SearchTask:
    """Where a study tunes: an environment, its tuning units (LASA shapes; ``None`` for a task without
    shapes), its validation starts' offset and the floor under its SEA."""

    key: str
    """In the study's name (``<agent>-<key>-v<N>``) and its files."""
    env_id: str
    units: tuple[str | None, ...]
    start_noise: float
    """The validation starts' offset: half-width of the uniform noise per axis (the task's units)."""
    sea_floor: float
    """The SEA below which :func:`episode_cost` tells no agents apart (the task's units squared)."""

    def label(self, unit: str | None) -> str:
        """A unit's name in summaries: the shape, or the environment's name for a task without shapes."""
        return unit if unit is not None else self.env_id.split("/")[-1].removesuffix("-v0")

    def file_stem(self, agent: str) -> str:
        """``<agent>_search`` (LASA, the studies' first home) or ``<agent>_<key>_search``."""
        return f"{agent}_search" if self.key == "lasa" else f"{agent}_{self.key}_search"


TASKS: dict[str, SearchTask] = {
    "lasa": SearchTask("lasa", LASA_ENV_ID, TUNING_SHAPES, VALIDATION_OFFSET_MM, 1.0),
    "joint": SearchTask("joint", JOINT_ENV_ID, (None,), JOINT_START_NOISE, 1e-3),
}
"""The searches' tasks: LasaDraw's tuning shapes, and JointReshape (module docstring)."""


def get_task(task: str | SearchTask) -> SearchTask:
    """A :data:`TASKS` entry by key (``ValueError`` naming the keys otherwise)."""
    if isinstance(task, SearchTask):
        return task
    return TASKS[validation.choice("search task", task, tuple(TASKS))]
