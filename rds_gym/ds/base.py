"""The dynamical-system protocol ``xdot = f(x)`` (paper Eq. ds_syst) and input checks shared by all DS."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class DynamicalSystem(Protocol):
    """A first-order autonomous DS ``xdot = f(x)`` with a single goal (its equilibrium).

    ``__call__`` is vectorised: ``(N, d)`` positions give ``(N, d)`` velocities; a single ``(d,)``
    position gives a ``(d,)`` velocity.
    """

    @property
    def goal(self) -> np.ndarray: ...

    @property
    def dim(self) -> int: ...

    def __call__(self, x: np.ndarray) -> np.ndarray: ...


def check_points(x: np.ndarray, dim: int, name: str = "x") -> tuple[np.ndarray, bool]:
    """Return ``x`` as a float ``(N, dim)`` array and whether the caller passed a single ``(dim,)`` point."""
    arr = np.asarray(x, dtype=float)
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != dim:
        raise ValueError(f"{name} must have shape (N, {dim}) or ({dim},), got {np.shape(x)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr, single
