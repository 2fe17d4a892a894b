"""The observation layout of a task, in one place: where each part sits, how it is built, its bounds.

Every task observes ``[x, xdot, phase]`` and, with ``reference_offsets`` ``(o_1, .., o_n)``, the
reference points ``g_{k+o_i} - x`` ahead (offset-major): ``2 d + 1 + n d`` numbers for a task of
dimension ``d``. :class:`ObservationLayout` names the slices, builds an observation from its parts
(what the environment shows, before clipping) and gives the bounds; the task
(:class:`~rds_gym.envs.tasks.base.ReferenceTask`) observes through it, the
:class:`~rds_gym.envs.spec.TaskSpec` exposes it (``spec.observation_layout``), and agents that build
or read observations without an environment (behaviour cloning's pairs, the DS agents, the tracker)
use it instead of a copy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

VELOCITY_BOUND = 3.0
"""Observed velocities are clipped to ``VELOCITY_BOUND * max_speed`` per axis."""


@dataclass(frozen=True)
class ObservationLayout:
    """Where the parts of an observation sit, for a task of dimension ``dim`` observing the reference
    points at ``reference_offsets`` steps ahead (empty: the plain ``[x, xdot, phase]``)."""

    dim: int
    reference_offsets: tuple[int, ...] = ()

    @property
    def position(self) -> slice:
        """The position ``x`` (task units)."""
        return slice(0, self.dim)

    @property
    def velocity(self) -> slice:
        """The velocity ``xdot`` (task units/s)."""
        return slice(self.dim, 2 * self.dim)

    @property
    def phase(self) -> int:
        """The index of the phase (elapsed time over the guide's duration)."""
        return 2 * self.dim

    @property
    def reference(self) -> slice:
        """Every reference point ``g_{k+o} - x`` (``len(reference_offsets) * dim`` entries, offset-major);
        an empty slice without reference offsets."""
        start = 2 * self.dim + 1
        return slice(start, start + len(self.reference_offsets) * self.dim)

    def reference_point(self, i: int) -> slice:
        """The ``i``-th reference point, ``g_{k + reference_offsets[i]} - x``."""
        if not 0 <= i < len(self.reference_offsets):
            raise IndexError(f"reference point {i} of {len(self.reference_offsets)}")
        start = 2 * self.dim + 1 + i * self.dim
        return slice(start, start + self.dim)

    @property
    def size(self) -> int:
        """The observation's length."""
        return 2 * self.dim + 1 + len(self.reference_offsets) * self.dim

    def values(
        self, x: np.ndarray, xdot: Sequence[float] | np.ndarray, phase: float, ahead: np.ndarray, k: int
    ) -> list[float]:
        """The observation at step ``k`` as plain floats, unclipped: ``x``, ``xdot``, ``phase`` and, for
        each offset ``o``, ``ahead[min(k + o, len(ahead) - 1)] - x`` (``ahead``: the time-aligned guide,
        one row per step; unused without reference offsets)."""
        values = x.tolist()
        values.extend(xdot.tolist() if isinstance(xdot, np.ndarray) else xdot)
        values.append(phase)
        if self.reference_offsets:
            last = len(ahead) - 1
            for off in self.reference_offsets:
                values.extend((ahead[min(k + off, last)] - x).tolist())
        return values

    def space(self, bounds: np.ndarray, max_speed: float, phase_max: float) -> spaces.Box:
        """The observation space: positions in ``bounds`` (``(dim, 2)``), velocities within
        ``VELOCITY_BOUND * max_speed``, the phase in ``[0, phase_max]``, reference points relative to
        the position within the bounds' width per axis."""
        d, vb, n = self.dim, VELOCITY_BOUND * max_speed, len(self.reference_offsets)
        width = np.tile(bounds[:, 1] - bounds[:, 0], n)
        return spaces.Box(
            low=np.concatenate([bounds[:, 0], np.full(d, -vb), [0.0], -width]).astype(np.float32),
            high=np.concatenate([bounds[:, 1], np.full(d, vb), [phase_max], width]).astype(np.float32),
            dtype=np.float32,
        )
