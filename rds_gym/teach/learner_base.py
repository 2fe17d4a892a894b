"""What every teaching learner is: a name, the current agent, an all-or-nothing update and its record
(:mod:`rds_gym.teach.learners` has the learners and their update paths)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rds_gym.data import Demonstration

__all__ = ["Learner", "UpdateRecord", "checked_segments"]


@dataclass(frozen=True)
class UpdateRecord:
    """What one update cost and changed.

    Attributes
    ----------
    seconds : wall clock of the update (fits, copies; the learner's own work).
    points_offered : points of the segments handed over (``demo-replay``: the episode's transitions).
    points_kept : points that entered the learner's data (RDS: those missed by more than ``c̄``; a
        refit or HG-DAgger keeps them all; ``demo-replay``: the transitions added to its buffers).
    dataset_size : size of the learner's data after the update (GP training points of an incremental
        DS; demonstration points fitted on for a refit; pairs for BC; transitions in the demonstration
        and online buffers for ``demo-replay``).
    env_samples : environment steps the update took (``demo-replay``'s SAC learning; 0 for the others).
    means : the update path (``"add_demonstration"``, ``"refit"``, ``"hg-dagger"``, ``"demo-replay"``;
        ``"none"`` for an update without segments (``demo-replay``: without transitions), which changes
        nothing).
    """

    seconds: float
    points_offered: int
    points_kept: int
    dataset_size: int
    env_samples: int
    means: str


class Learner:
    """The base of every learner: a name, the current agent, an all-or-nothing update."""

    name: str = ""
    means: str = ""

    def __init__(self, env_id: str, shape: str | None, seed: int, spec: Any) -> None:
        self.env_id = env_id
        self.shape = shape
        self.seed = seed
        self.spec = spec
        self.n_updates = 0

    def policy(self) -> Any:
        """The current agent (SB3-style ``predict``)."""
        raise NotImplementedError

    def dataset_size(self) -> int:
        """The size of the learner's data now (see :attr:`UpdateRecord.dataset_size`)."""
        raise NotImplementedError

    def env_kwargs(self) -> dict[str, Any]:
        """``gymnasium.make`` arguments of an environment its policy acts in (the bench's, with the
        agent's observation arguments)."""
        from rds_gym.bench.evaluate import env_kwargs

        return env_kwargs(self.policy(), self.shape)

    def close(self) -> None:
        """Release what the learner keeps open (an RL learner's training environment); a no-op here."""

    def update(
        self,
        segments: Sequence[Demonstration],
        pairs: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
        transitions: Any = None,
    ) -> UpdateRecord:
        """Learn from ``segments`` (all or nothing; ``pairs``: per segment, the observations the arm
        saw and the teacher's actions, used by HG-DAgger and ignored by the DS learners;
        ``transitions``: the episode's :class:`~rds_gym.teach.teacher.Transitions`, used by
        :class:`RLLearner` and ignored here)."""
        segs = checked_segments(segments, int(self.spec.dim))
        if pairs is not None and len(pairs) != len(segs):
            raise ValueError(f"pairs must be given per segment: {len(pairs)} for {len(segs)} segments")
        offered = self._offered(segs, transitions)
        if offered == 0:
            return UpdateRecord(0.0, 0, 0, self.dataset_size(), 0, "none")
        t0 = time.perf_counter()
        kept, samples = self._update(segs, None if pairs is None else list(pairs), transitions)
        seconds = time.perf_counter() - t0
        self.n_updates += 1
        return UpdateRecord(seconds, offered, kept, self.dataset_size(), samples, self.means)

    def _offered(self, segments: list[Demonstration], transitions: Any) -> int:
        """What an update is handed, checked (``ValueError`` / ``TypeError`` naming the problem): the
        segments' points here; 0 makes the update change nothing."""
        return sum(s.n_samples for s in segments)

    def _update(
        self,
        segments: list[Demonstration],
        pairs: list[tuple[np.ndarray, np.ndarray]] | None,
        transitions: Any = None,
    ) -> tuple[int, int]:
        """Update (swap in only on success); returns (points kept, environment samples)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, {self.env_id}, shape={self.shape!r}, seed={self.seed})"


def checked_segments(segments: Any, dim: int) -> list[Demonstration]:
    if isinstance(segments, Demonstration) or not isinstance(segments, Sequence):
        raise TypeError(f"segments must be a list of Demonstration, got {type(segments).__name__}")
    out = []
    for i, s in enumerate(segments):
        if not isinstance(s, Demonstration):
            raise TypeError(f"segment {i} is a {type(s).__name__}, not a Demonstration")
        if s.dim != dim:
            raise ValueError(f"segment {i} has dim {s.dim}, the task has {dim}")
        if s.n_samples < 2:
            raise ValueError(f"segment {i} has {s.n_samples} point(s): a correction needs at least 2")
        out.append(s)
    return out
