"""A demonstration: positions, velocities and time stamps of one trajectory."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rds_gym import validation


def frozen_copy(a: np.ndarray) -> np.ndarray:
    """A read-only copy of ``a`` that cannot be made writeable again.

    ``a.setflags(write=False)`` on an array that owns its memory can be undone with
    ``setflags(write=True)``; this copy's memory is an immutable ``bytes`` object, so numpy refuses
    that (``ValueError: cannot set WRITEABLE flag to True of this array``), for the copy and for
    every view of it.
    """
    a = np.ascontiguousarray(a)
    return np.frombuffer(a.tobytes(), dtype=a.dtype).reshape(a.shape)


def _as_2d(name: str, a: np.ndarray) -> np.ndarray:
    """A validated, private, read-only ``(T, d)`` copy: later edits of the caller's array cannot reach it."""
    a = np.asarray(validation.finite_array(name, a), dtype=float)
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise ValueError(f"{name} must be a (T, d) array, got shape {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name} is empty: a demonstration needs at least one sample")
    return frozen_copy(a)


@dataclass(frozen=True)
class Demonstration:
    """One demonstrated trajectory ``{x_d^t, xdot_d^t}`` (paper Sec. III-A).

    The arrays are validated copies and read-only (``pos[:] = ...`` raises), and cannot be made
    writeable again (``pos.setflags(write=True)`` raises; see :func:`frozen_copy`): a demonstration
    cannot change after it was checked, and one loaded from the LASA cache cannot alter later loads.
    Pickling (e.g. to a worker process) rebuilds it through the constructor, checks included.

    Attributes
    ----------
    pos : (T, d) positions (LASA: millimetres).
    vel : (T, d) velocities (LASA: mm/s).
    t : (T,) time stamps in seconds, starting wherever the data starts.
    """

    pos: np.ndarray
    vel: np.ndarray
    t: np.ndarray

    def __post_init__(self) -> None:
        pos = _as_2d("pos", self.pos)
        vel = _as_2d("vel", self.vel)
        if vel.shape != pos.shape:
            raise ValueError(f"vel shape {vel.shape} does not match pos shape {pos.shape}")
        t = np.asarray(validation.finite_array("t", self.t), dtype=float).reshape(-1)
        if t.shape[0] != pos.shape[0]:
            raise ValueError(f"t has {t.shape[0]} samples but pos has {pos.shape[0]}")
        if t.shape[0] > 1 and np.any(np.diff(t) <= 0):
            raise ValueError("t must be strictly increasing")
        object.__setattr__(self, "pos", pos)
        object.__setattr__(self, "vel", vel)
        object.__setattr__(self, "t", frozen_copy(t))

    def __reduce__(self) -> tuple[type[Demonstration], tuple[np.ndarray, np.ndarray, np.ndarray]]:
        # Unpickled arrays would own their memory (writeable again): rebuild through the checks.
        return (type(self), (np.array(self.pos), np.array(self.vel), np.array(self.t)))

    @classmethod
    def from_positions(cls, pos: np.ndarray, dt: float) -> Demonstration:
        """Build a demonstration from positions sampled every ``dt`` s (velocities by finite differences)."""
        dt = validation.positive("dt", dt)
        pos = _as_2d("pos", pos)
        vel = np.gradient(pos, dt, axis=0) if len(pos) > 1 else np.zeros_like(pos)
        return cls(pos=pos, vel=vel, t=np.arange(len(pos)) * dt)

    @property
    def n_samples(self) -> int:
        return self.pos.shape[0]

    @property
    def dim(self) -> int:
        return self.pos.shape[1]

    @property
    def dt(self) -> float:
        """Mean sampling period in seconds."""
        if self.n_samples < 2:
            return 0.0
        return float((self.t[-1] - self.t[0]) / (self.n_samples - 1))

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def subsample(self, n_points: int) -> Demonstration:
        """Keep ``n_points`` samples spread evenly over the demonstration, first and last included.

        LASA's 1000 samples with ``n_points=100`` keep every ~10th sample (the paper's protocol).
        """
        n_points = validation.positive_int("n_points", n_points)
        if not n_points <= self.n_samples:
            raise ValueError(f"n_points must be in [1, {self.n_samples}], got {n_points}")
        idx = np.round(np.linspace(0, self.n_samples - 1, n_points)).astype(int)
        return Demonstration(self.pos[idx], self.vel[idx], self.t[idx])

    def drop_last(self, k: int) -> Demonstration:
        """Remove the last ``k`` samples (the paper removes 10 to keep the goal region data-free)."""
        k = validation.non_negative_int("k", k)
        if not k < self.n_samples:
            raise ValueError(f"k must be in [0, {self.n_samples - 1}], got {k}")
        end = self.n_samples - k
        return Demonstration(self.pos[:end], self.vel[:end], self.t[:end])

    def scaled(self, factor: float) -> Demonstration:
        """Positions and velocities multiplied by ``factor`` (a change of units)."""
        factor = validation.positive("factor", factor)
        return Demonstration(self.pos * factor, self.vel * factor, self.t)
