"""The method registry: every learning method by name, with its default settings.

A *method* builds a *learner* (``fit(demonstrations) -> self``, and ``partial_fit(demonstration)``
where incremental) whose fitted form is a motion generator (:func:`rds_gym.generators.as_generator`).
The experiments, the CLI, the agents and the bench take methods from here, so adding a method is one
:func:`register_method` call::

    register_method(Method(
        name="Linear+RDS",
        summary="the linear DS xdot = -3 (x - goal) reshaped by RDS",
        build=lambda dim, goal, gain, **rds: RDS(LinearDS(gain, goal=goal), **rds),
        defaults={"gain": 3.0, "optimize_hyperparameters": True, "t_f": DataRule(...)},
        incremental=True,
    ))

Defaults that depend on the demonstrations (RDS's ``t_f``) are :class:`DataRule` values, evaluated
on the training demonstrations when :func:`fit_method` runs.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.ds import LinearDS
from rds_gym.ds.seds import SEDS
from rds_gym.generators import MotionGenerator, as_generator
from rds_gym.rds import RDS, as_demos

__all__ = [
    "DataRule",
    "Method",
    "register_method",
    "method_names",
    "get_method",
    "make_learner",
    "fit_method",
    "T_F_FACTOR",
    "t_f_rule",
]

T_F_FACTOR = 1.2
"""RDS's ``t_f`` is this many times the training demonstrations' end time: the paper uses values
"larger than the demonstration time" (Sec. V-E) so that ``u`` is not cut off mid-motion."""


@dataclass(frozen=True)
class DataRule:
    """A default computed from the training demonstrations: ``rule(demos) -> value``."""

    rule: Callable[[list], Any]
    doc: str

    def __call__(self, demos: list) -> Any:
        return self.rule(demos)

    def __repr__(self) -> str:
        return f"DataRule({self.doc!r})"


def t_f_rule(factor: float = T_F_FACTOR) -> DataRule:
    """``t_f = factor ×`` the latest end time of the demonstrations (their time stamps count from the
    start of the motion: for LASA that is each demonstration's duration)."""
    factor = validation.positive("factor", factor)
    return DataRule(
        lambda demos: factor * max(float(d.t[-1]) for d in demos),
        f"{factor} x the latest demonstration end time",
    )


@dataclass(frozen=True)
class Method:
    """One registered method.

    ``build(dim, goal, **params)`` returns an unfitted learner; ``defaults`` are its settings
    (overridable per call); ``incremental`` says whether the learner has ``partial_fit``.
    """

    name: str
    summary: str
    build: Callable[..., Any]
    defaults: Mapping[str, Any] = field(default_factory=dict)
    incremental: bool = False

    def params(self, demos: list | None = None, **overrides: Any) -> dict[str, Any]:
        """The settings for one fit: defaults, data rules resolved on ``demos``, then ``overrides``."""
        unknown = sorted(set(overrides) - set(self.defaults))
        if unknown:
            raise ValueError(
                f"{self.name} has no setting(s) {unknown}; its settings: {sorted(self.defaults)}"
            )
        out = {}
        for key, value in self.defaults.items():
            if key in overrides:
                out[key] = overrides[key]
            elif isinstance(value, DataRule):
                if demos is None:
                    raise ValueError(f"{self.name}'s {key} ({value.doc}) needs the training demonstrations")
                out[key] = value(demos)
            else:
                out[key] = value
        return out


_METHODS: dict[str, Method] = {}


def register_method(method: Method) -> Method:
    """Add ``method`` to the registry (its name must be new)."""
    if not isinstance(method, Method):
        raise TypeError(f"register_method takes a Method, got {type(method).__name__}")
    if method.name in _METHODS:
        raise ValueError(f"a method named {method.name!r} is already registered")
    _METHODS[method.name] = method
    return method


def method_names() -> tuple[str, ...]:
    """Names of every registered method, in registration order."""
    return tuple(_METHODS)


def get_method(name: str) -> Method:
    """The registered method ``name``; an unknown name raises ``ValueError`` listing the known ones."""
    validation.choice("method", name, list(_METHODS))
    return _METHODS[name]


def make_learner(
    name: str, dim: int, goal: np.ndarray | None = None, demos: Any = None, **overrides: Any
) -> Any:
    """An unfitted learner of method ``name`` in ``dim`` dimensions converging to ``goal`` (default 0)."""
    method = get_method(name)
    dim = validation.positive_int("dim", dim)
    goal_arr = np.zeros(dim) if goal is None else validation.vector("goal", goal, dim)
    demo_list = None if demos is None else as_demos(demos)
    return method.build(dim, goal_arr, **method.params(demo_list, **overrides))


def fit_method(name: str, demos: Any, goal: np.ndarray | None = None, **overrides: Any) -> MotionGenerator:
    """Fit method ``name`` on ``demos`` and return the fitted motion generator."""
    demo_list = as_demos(demos)
    dim = int(np.shape(demo_list[0].pos)[1])
    learner = make_learner(name, dim, goal, demos=demo_list, **overrides)
    learner.fit(demo_list)
    return as_generator(learner)


def _linear_rds(dim: int, goal: np.ndarray, gain: float, **rds: Any) -> RDS:
    return RDS(LinearDS(gain, goal=goal), **rds)


def _seds(dim: int, goal: np.ndarray, **params: Any) -> SEDS:
    return SEDS(goal=goal, **params)


def _seds_rds(dim: int, goal: np.ndarray, seds: Mapping[str, Any], **rds: Any) -> RDS:
    return RDS(SEDS(goal=goal, **dict(seds)), fit_base=True, **rds)


SEDS_DEFAULTS: dict[str, Any] = {
    k: v.default for k, v in inspect.signature(SEDS.__init__).parameters.items() if k not in ("self", "goal")
}
"""SEDS's own defaults (see :class:`rds_gym.ds.seds.SEDS` for why)."""

RDS_DEFAULTS: dict[str, Any] = {
    "optimize_hyperparameters": True,
    "relative_length_bounds": (0.1, 0.3),
    "n_restarts": 3,
    "random_state": 0,
    "signal_variance": 1.0,
    "squared_length_scale": 1.0,
    "noise_variance": 0.1,
    "c_bar": 0.0,
    "alpha": 10.0,
    "t_f": t_f_rule(),
}
"""RDS's settings on every base: maximum-likelihood GP hyper-parameters with the length bounded to
0.1-0.3 × the data's extent (locality), every point used by ``fit`` (``c_bar`` applies to
``partial_fit``), the paper's ``alpha = 10``, ``t_f`` from :func:`t_f_rule`."""


register_method(
    Method(
        name="Linear+RDS",
        summary="the linear DS xdot = -gain (x - goal) reshaped by RDS (paper Sec. V-A)",
        build=_linear_rds,
        defaults={"gain": 3.0, **RDS_DEFAULTS},
        incremental=True,
    )
)
register_method(
    Method(
        name="SEDS",
        summary="SEDS (Khansari-Zadeh & Billard 2011): a stable GMM dynamical system",
        build=_seds,
        defaults=SEDS_DEFAULTS,
    )
)
register_method(
    Method(
        name="SEDS+RDS",
        summary="SEDS fitted on the demonstrations, then reshaped by RDS (paper Sec. V-A)",
        build=_seds_rds,
        defaults={"seds": SEDS_DEFAULTS, **RDS_DEFAULTS},
        incremental=True,
    )
)


def _register_builtin() -> None:
    # Imported here: those modules build their Method entries from this (already defined) module.
    from rds_gym import dmp, lmds, rds_variants
    from rds_gym.ds import clfdm

    for method in (
        *rds_variants.METHODS,
        *lmds.registry_entries(),
        *dmp.registry_entries(),
        *clfdm.registry_entries(),
    ):
        register_method(method)


_register_builtin()
_ORDER = ("Linear+RDS", "Linear+RDS-gated", "Linear+LMDS", "SEDS", "SEDS+RDS", "SEDS+LMDS", "DMP")
_METHODS = {**{n: _METHODS[n] for n in _ORDER if n in _METHODS}, **_METHODS}  # Table I's row order
