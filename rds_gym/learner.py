"""The learner protocol: what every method learns from (demonstrations) and how it is taught.

A *learner* is built unfitted by a registered method (:mod:`rds_gym.registry`), learns with
``fit(demos) -> self`` and, if its method is incremental (:attr:`rds_gym.registry.Method.incremental`,
the one place that says so), also with ``partial_fit(demos) -> self``. Fitted, it is a
:class:`~rds_gym.ds.DynamicalSystem` or a :class:`~rds_gym.generators.base.MotionGenerator`.

``demos`` is one demonstration or an iterable of them: anything with ``pos`` and ``vel`` arrays of
shape ``(T, d)`` (:class:`rds_gym.data.Demonstration`); :func:`as_demos` and :func:`demo_arrays` are the
one reading of it that every learner shares.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from rds_gym import validation

__all__ = ["Learner", "IncrementalLearner", "as_demos", "demo_arrays", "stack_demos"]


@runtime_checkable
class Learner(Protocol):
    """Learns from demonstrations in one batch: ``fit`` replaces what was learned and returns ``self``."""

    def fit(self, demos: Any) -> Any: ...


@runtime_checkable
class IncrementalLearner(Learner, Protocol):
    """A :class:`Learner` that also adds demonstrations to what it learned (``partial_fit`` returns self)."""

    def partial_fit(self, demos: Any) -> Any: ...


def as_demos(demos: Any) -> list:
    """A list of demonstrations from one demonstration or an iterable of them (never empty)."""
    if hasattr(demos, "pos"):
        return [demos]
    if demos is None or isinstance(demos, (str, bytes)):
        raise TypeError(f"expected a Demonstration or a list of them, got {demos!r}")
    demos = list(demos)
    if not demos:
        raise ValueError("no demonstrations given")
    return demos


def demo_arrays(demo: Any, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """A demonstration's ``(pos, vel)`` as validated ``(T, dim)`` arrays (``T >= 1``)."""
    if not (hasattr(demo, "pos") and hasattr(demo, "vel")):
        raise TypeError(f"a demonstration needs 'pos' and 'vel' arrays, got {type(demo).__name__}")
    if np.size(demo.pos) == 0:
        raise ValueError("empty demonstration: pos has no samples")
    pos, _ = validation.points(demo.pos, dim, "demonstration pos")
    vel, _ = validation.points(demo.vel, dim, "demonstration vel")
    if pos.shape != vel.shape:
        raise ValueError(f"demonstration pos {pos.shape} and vel {vel.shape} differ in shape")
    return pos, vel


def stack_demos(demos: Any, dim: int | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """All positions and velocities of ``demos`` (validated, stacked) and their dimension (``dim``, or
    the first demonstration's when ``None``)."""
    demo_list = as_demos(demos)
    if dim is None:
        first = demo_list[0]
        if not hasattr(first, "pos"):
            raise TypeError(f"a demonstration needs 'pos' and 'vel' arrays, got {type(first).__name__}")
        shape = np.shape(first.pos)
        if len(shape) != 2 or shape[1] == 0:
            raise ValueError(f"demonstration pos must be a (T, d) array, got shape {shape}")
        dim = int(shape[1])
    xs, vs = [], []
    for demo in demo_list:
        pos, vel = demo_arrays(demo, dim)
        xs.append(pos)
        vs.append(vel)
    return np.concatenate(xs), np.concatenate(vs), dim
