"""The dynamical-system protocol ``xdot = f(x)`` (paper Eq. ds_syst)."""

from __future__ import annotations

import inspect
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["DynamicalSystem", "declares", "DS_ATTRIBUTES"]


@runtime_checkable
class DynamicalSystem(Protocol):
    """A first-order autonomous DS ``xdot = f(x)``, globally asymptotically stable at ``goal``.

    ``__call__`` is vectorised: ``(N, d)`` positions give ``(N, d)`` velocities; a single ``(d,)``
    position gives a ``(d,)`` velocity. Systems may also offer ``jacobian(x)`` (``(d, d)`` or
    ``(N, d, d)``). Only systems that really are autonomous implement this protocol: what carries an
    internal state (RDS's clock, a DMP's phase) is a :class:`rds_gym.generators.base.MotionGenerator`.
    """

    @property
    def goal(self) -> np.ndarray: ...

    @property
    def dim(self) -> int: ...

    def __call__(self, x: np.ndarray) -> np.ndarray: ...


DS_ATTRIBUTES = ("goal", "dim", "__call__")
"""What makes an object a :class:`DynamicalSystem` (looked up statically by :func:`declares`)."""

_MISSING = object()


def declares(obj: Any, names: tuple[str, ...]) -> bool:
    """Whether ``obj`` (its class or itself) defines every attribute in ``names``, looked up statically.

    ``isinstance`` on a ``runtime_checkable`` protocol evaluates properties on Python 3.11 (an unfitted
    learner whose ``goal`` raises then is no DS) and not on 3.12; this test never runs a property, so
    what counts as a DS or a generator is decided by what the class declares, on every version.
    Fitted or not is a separate matter: an unfitted learner says so (``NotFittedError``) when used.
    """
    return all(inspect.getattr_static(obj, name, _MISSING) is not _MISSING for name in names)
