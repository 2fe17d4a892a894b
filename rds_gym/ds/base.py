"""The dynamical-system protocol ``xdot = f(x)`` (paper Eq. ds_syst)."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class DynamicalSystem(Protocol):
    """A first-order autonomous DS ``xdot = f(x)``, globally asymptotically stable at ``goal``.

    ``__call__`` is vectorised: ``(N, d)`` positions give ``(N, d)`` velocities; a single ``(d,)``
    position gives a ``(d,)`` velocity. Systems may also offer ``jacobian(x)`` (``(d, d)`` or
    ``(N, d, d)``). Only systems that really are autonomous implement this protocol: what carries an
    internal state (RDS's clock, a DMP's phase) is a :class:`rds_gym.generators.MotionGenerator`.
    """

    @property
    def goal(self) -> np.ndarray: ...

    @property
    def dim(self) -> int: ...

    def __call__(self, x: np.ndarray) -> np.ndarray: ...
