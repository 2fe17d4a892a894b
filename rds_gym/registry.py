"""The method registry's machinery: a :class:`Method` entry, its data-dependent defaults
(:class:`DataRule`) and the ordered :class:`Registry` that looks entries up by name.

It imports no method: the entries themselves, in table order, are in :mod:`rds_gym.catalogue`, which
also holds the one registry every part of rds-gym reads (``catalogue.get_method``, ``method_names``,
``make_learner``, ``fit_method``, ``register_method``).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.learner import IncrementalLearner, Learner, as_demos

__all__ = ["DataRule", "Method", "Registry"]


@dataclass(frozen=True)
class DataRule:
    """A default computed from the training demonstrations: ``rule(demos) -> value``."""

    rule: Callable[[list], Any]
    doc: str

    def __call__(self, demos: list) -> Any:
        return self.rule(demos)

    def __repr__(self) -> str:
        return f"DataRule({self.doc!r})"


@dataclass(frozen=True)
class Method:
    """One registered method.

    ``build(dim, goal, **params)`` returns an unfitted :class:`~rds_gym.learner.Learner`; ``defaults`` are
    its settings (overridable per call; :class:`DataRule` values are resolved on the training
    demonstrations); ``incremental`` says whether its learner has ``partial_fit`` -- the one place that
    says so (:meth:`learner` checks the built object against it).
    """

    name: str
    summary: str
    build: Callable[..., Any]
    defaults: Mapping[str, Any] = field(default_factory=dict)
    incremental: bool = False

    def params(self, demos: list | None = None, **overrides: Any) -> dict[str, Any]:
        """The settings for one fit: defaults, then ``overrides``, data rules among them resolved on
        ``demos``."""
        unknown = sorted(set(overrides) - set(self.defaults))
        if unknown:
            raise ValueError(
                f"{self.name} has no setting(s) {unknown}; its settings: {sorted(self.defaults)}"
            )
        out = {}
        for key, default in self.defaults.items():
            value = overrides.get(key, default)  # an override may be a data rule too (a t_f factor)
            if isinstance(value, DataRule):
                if demos is None:
                    raise ValueError(f"{self.name}'s {key} ({value.doc}) needs the training demonstrations")
                out[key] = value(demos)
            else:
                out[key] = value
        return out

    def learner(
        self, dim: int, goal: np.ndarray | None = None, demos: Any = None, **overrides: Any
    ) -> Learner:
        """An unfitted learner in ``dim`` dimensions converging to ``goal`` (default the origin)."""
        dim = validation.positive_int("dim", dim)
        goal_arr = np.zeros(dim) if goal is None else validation.vector("goal", goal, dim)
        demo_list = None if demos is None else as_demos(demos)
        learner = self.build(dim, goal_arr, **self.params(demo_list, **overrides))
        kind = IncrementalLearner if self.incremental else Learner
        if not isinstance(learner, kind):
            raise TypeError(
                f"method {self.name!r} built a {type(learner).__name__} without "
                f"{'partial_fit' if self.incremental else 'fit'}, but it is registered as "
                f"{'' if self.incremental else 'non-'}incremental"
            )
        return learner


class Registry:
    """Methods by name, in the order they were registered (the order tables use)."""

    def __init__(self, methods: tuple[Method, ...] = ()) -> None:
        self._methods: dict[str, Method] = {}
        for method in methods:
            self.register(method)

    def register(self, method: Method) -> Method:
        """Add ``method`` (its name must be new); returns it."""
        if not isinstance(method, Method):
            raise TypeError(f"register_method takes a Method, got {type(method).__name__}")
        if method.name in self._methods:
            raise ValueError(f"a method named {method.name!r} is already registered")
        self._methods[method.name] = method
        return method

    def names(self) -> tuple[str, ...]:
        """Every registered name, in registration order."""
        return tuple(self._methods)

    def get(self, name: str) -> Method:
        """The method ``name``; an unknown name raises ``ValueError`` listing the known ones."""
        validation.choice("method", name, list(self._methods))
        return self._methods[name]

    def __contains__(self, name: object) -> bool:
        return name in self._methods

    def __iter__(self) -> Iterator[Method]:
        return iter(tuple(self._methods.values()))

    def __len__(self) -> int:
        return len(self._methods)
