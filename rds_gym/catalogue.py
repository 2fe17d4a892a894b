"""The catalogue: every built-in method, in the order the tables show them, and the defaults they share
(RDS's ``t_f`` rule; the training demonstrations are the protocol's, :data:`rds_gym.protocol.TRAIN_DEMOS`).

This is the registry every part of rds-gym reads -- the experiments, the CLI, :class:`~rds_gym.agents.DSAgent`
and the bench -- so adding a method is one :func:`register_method` call (the machinery is in
:mod:`rds_gym.registry`, which imports no method)::

    register_method(Method(
        name="Linear+RDS",
        summary="the linear DS xdot = -3 (x - goal) reshaped by RDS",
        build=lambda dim, goal, gain, **rds: RDS(LinearDS(gain, goal=goal), **rds),
        defaults={"gain": 3.0, "optimize_hyperparameters": True, "t_f": t_f_rule()},
        incremental=True,
    ))

Defaults that depend on the demonstrations (RDS's ``t_f``) are :class:`~rds_gym.registry.DataRule`
values, evaluated on the training demonstrations when :func:`fit_method` runs.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.ds.clfdm import CLFDM
from rds_gym.ds.linear import LinearDS
from rds_gym.ds.seds import SEDS
from rds_gym.generators.base import MotionGenerator, as_generator
from rds_gym.generators.clfdm_rds import CLFDMRDS, PAPER_RDS
from rds_gym.generators.dmp import DMP
from rds_gym.generators.gated import GatedRDS
from rds_gym.generators.lmds import LMDS
from rds_gym.generators.rds import RDS
from rds_gym.generators.rotations import check_dim
from rds_gym.generators.stall_switch import StallSwitchRDS
from rds_gym.learner import Learner, as_demos
from rds_gym.registry import DataRule, Method, Registry

__all__ = [
    "GP_REGIMES",
    "T_F_FACTOR",
    "t_f_rule",
    "TABLE_I",
    "register_method",
    "method_names",
    "get_method",
    "make_learner",
    "fit_method",
]

T_F_FACTOR = 1.2
"""RDS's ``t_f`` is this many times the training demonstrations' end time: the paper uses values
"larger than the demonstration time" (Sec. V-D) so that ``u`` is not cut off mid-motion."""


def t_f_rule(factor: float = T_F_FACTOR) -> DataRule:
    """``t_f = factor ×`` the latest end time of the demonstrations (their time stamps count from the
    start of the motion: for LASA that is each demonstration's duration)."""
    factor = validation.positive("factor", factor)
    return DataRule(
        lambda demos: factor * max(float(d.t[-1]) for d in demos),
        f"{factor} x the latest demonstration end time",
    )


# -- the settings the entries share -------------------------------------------------------------------
SEDS_DEFAULTS: dict[str, Any] = {
    k: v.default for k, v in inspect.signature(SEDS.__init__).parameters.items() if k not in ("self", "goal")
}
"""SEDS's own defaults (see :class:`rds_gym.ds.seds.SEDS` for why)."""

RESHAPING_GP: dict[str, Any] = {
    "optimize_hyperparameters": True,
    "relative_length_bounds": (0.1, 0.3),
    "n_restarts": 3,
    "random_state": 0,
    "signal_variance": 1.0,
    "squared_length_scale": 1.0,
    "noise_variance": 0.1,
    "c_bar": 0.0,
}
"""The GP of RDS and LMDS on every base: maximum-likelihood hyper-parameters with the length bounded to
0.1-0.3 × the data's extent (locality), every point used by ``fit`` (``c_bar`` applies to
``partial_fit``)."""

ML_RELATIVE_BOUNDS = (1e-3, 10.0)
"""Plain maximum likelihood: the length bounded only to 0.001-10 × the data's extent (0.1 mm to
metres on LASA), so wide that it is reported, per row, whether it ever binds."""

AUTHORS_GP: dict[str, Any] = {
    "optimize_hyperparameters": False,
    "signal_variance": 1.0,
    "squared_length_scale": 2.0,
    "noise_variance": 0.3,
}
"""The authors' fixed GP (their ``main_LASA.m``: ``logtheta = [log(2); log(sqrt(1)); log(sqrt(.3))]``
with the kernel ``exp(-|d|²/(2 l))``): σ_k² = 1, l = 2 mm² (a 1.41 mm length), σ_n² = 0.3."""

GP_REGIMES: dict[str, dict[str, Any]] = {
    "bounded": {},
    "ml": {"relative_length_bounds": ML_RELATIVE_BOUNDS},
    "authors": AUTHORS_GP,
}
"""The GP hyper-parameter regimes of the reshaping methods (RDS, LMDS), as overrides of
:data:`RESHAPING_GP`: the registry's maximum likelihood with the length bounded to 0.1-0.3 × the
data's extent (``"bounded"``, the default), plain maximum likelihood as the paper's Sec. V-A says
(``"ml"``), and the authors' short fixed GP (``"authors"``)."""

RDS_DEFAULTS: dict[str, Any] = {**RESHAPING_GP, "alpha": 10.0, "t_f": t_f_rule()}
"""RDS's settings: :data:`RESHAPING_GP`, the paper's ``alpha = 10``, ``t_f`` from :func:`t_f_rule`."""

LMDS_DEFAULTS: dict[str, Any] = {**RESHAPING_GP, "speed_ratio_bounds": (0.01, 100.0)}
"""LMDS's settings: :data:`RESHAPING_GP` and the speed ratio's clip (see :mod:`rds_gym.generators.lmds`)."""

GATE_DEFAULTS: dict[str, Any] = {
    k: v.default
    for k, v in inspect.signature(GatedRDS.__init__).parameters.items()
    if k not in ("self", "base_ds", "rds")
}
"""The gate's own settings (see :class:`rds_gym.generators.gated.GatedRDS`)."""

SWITCH_DEFAULTS: dict[str, Any] = {
    k: v.default
    for k, v in inspect.signature(StallSwitchRDS.__init__).parameters.items()
    if k not in ("self", "base_ds", "rds")
}
"""The stall switch's own settings (see :class:`rds_gym.generators.stall_switch.StallSwitchRDS`)."""

CLFDM_DEFAULTS: dict[str, Any] = {k: v for k, v in CLFDM().get_params().items() if k != "goal"}
"""CLF-DM's settings (the paper's Table II GP, ``k = 3``; see :class:`rds_gym.ds.clfdm.CLFDM`)."""


# -- the builders ---------------------------------------------------------------------------------------
def _linear_rds(dim: int, goal: np.ndarray, gain: float, **rds: Any) -> RDS:
    return RDS(LinearDS(gain, goal=goal), **rds)


def _linear_gated_rds(dim: int, goal: np.ndarray, gain: float, **params: Any) -> GatedRDS:
    return GatedRDS(LinearDS(gain, goal=goal), **params)


def _linear_switch_rds(dim: int, goal: np.ndarray, gain: float, **params: Any) -> StallSwitchRDS:
    return StallSwitchRDS(LinearDS(gain, goal=goal), **params)


def _seds_switch_rds(dim: int, goal: np.ndarray, seds: Mapping[str, Any], **params: Any) -> StallSwitchRDS:
    return StallSwitchRDS(SEDS(goal=goal, **dict(seds)), fit_base=True, **params)


def _seds(dim: int, goal: np.ndarray, **params: Any) -> SEDS:
    return SEDS(goal=goal, **params)


def _seds_rds(dim: int, goal: np.ndarray, seds: Mapping[str, Any], **rds: Any) -> RDS:
    return RDS(SEDS(goal=goal, **dict(seds)), fit_base=True, **rds)


def _linear_lmds(dim: int, goal: np.ndarray, gain: float, **lmds: Any) -> LMDS:
    check_dim(dim)
    return LMDS(LinearDS(gain, goal=goal), **lmds)


def _seds_lmds(dim: int, goal: np.ndarray, seds: Mapping[str, Any], **lmds: Any) -> LMDS:
    check_dim(dim)
    return LMDS(SEDS(goal=goal, **dict(seds)), fit_base=True, **lmds)


def _dmp(dim: int, goal: np.ndarray, **params: Any) -> DMP:
    return DMP(goal=goal, **params)


def _clfdm(dim: int, goal: np.ndarray, **params: Any) -> CLFDM:
    return CLFDM(goal=goal, **params)


def _clfdm_rds(dim: int, goal: np.ndarray, base_params: dict, rds_params: dict) -> CLFDMRDS:
    return CLFDMRDS({**base_params, "goal": goal}, rds_params)


# -- the entries, in table order --------------------------------------------------------------------------
TABLE_I_ENTRIES: tuple[Method, ...] = (
    Method(
        name="Linear+RDS",
        summary="the linear DS xdot = -gain (x - goal) reshaped by RDS (paper Sec. V-A)",
        build=_linear_rds,
        defaults={"gain": 3.0, **RDS_DEFAULTS},
        incremental=True,
    ),
    Method(
        name="Linear+LMDS",
        summary="the linear DS xdot = -gain (x - goal) locally modulated by LMDS (paper Table I)",
        build=_linear_lmds,
        defaults={"gain": 3.0, **LMDS_DEFAULTS},
        incremental=True,
    ),
    Method(
        name="SEDS",
        summary="SEDS (Khansari-Zadeh & Billard 2011): a stable GMM dynamical system",
        build=_seds,
        defaults=SEDS_DEFAULTS,
    ),
    Method(
        name="SEDS+RDS",
        summary="SEDS fitted on the demonstrations, then reshaped by RDS (paper Sec. V-A)",
        build=_seds_rds,
        defaults={"seds": SEDS_DEFAULTS, **RDS_DEFAULTS},
        incremental=True,
    ),
    Method(
        name="SEDS+LMDS",
        summary="a SEDS fitted on the demonstrations, then locally modulated by LMDS (paper Table I)",
        build=_seds_lmds,
        defaults={"seds": SEDS_DEFAULTS, **LMDS_DEFAULTS},
        incremental=True,
    ),
    Method(
        name="DMP",
        summary="a discrete dynamic movement primitive (Ijspeert et al. 2013) per shape, weights "
        "averaged over the demonstrations",
        build=_dmp,
        defaults={
            "n_weights_per_dim": 10,
            "alpha_y": 25.0,
            "beta_y": 6.25,
            "final_phase": 0.01,
            "overlap": 0.8,
            "regularization": 0.0,
            # A DMP is a reference generator; executed on a robot it is tracked, as its users do.
            # 10/s: a perturbation decays with a 0.1 s time constant (4 control periods). In a
            # rollout x follows y exactly, so the tracking term is 0 and Table I is unaffected.
            "feedback_gain": 10.0,
        },
    ),
    Method(
        name="Linear+RDS-gated",
        summary=(
            "rds-gym's variant (not the paper's): Linear+RDS whose u cannot push outward against f near "
            "the goal, so f + s u has no equilibrium but the goal within R of it (generators.gated.GatedRDS)"
        ),
        build=_linear_gated_rds,
        defaults={"gain": 3.0, **RDS_DEFAULTS, **GATE_DEFAULTS},
        incremental=True,
    ),
)
"""Table I's rows, in order: the paper's methods, then rds-gym's variant."""

TABLE_I: tuple[str, ...] = tuple(m.name for m in TABLE_I_ENTRIES)
"""The names of :data:`TABLE_I_ENTRIES`: what the accuracy table and the bench's DS agents show."""

MULTIMODEL_ENTRIES: tuple[Method, ...] = (
    Method(
        name="GP+CLFDM",
        summary="SEDS II: a GP DS stabilised by a learned WSAQF CLF (paper Sec. V-B; partial_fit "
        "adds to the GP, the CLF is kept)",
        build=_clfdm,
        defaults=CLFDM_DEFAULTS,
        incremental=True,
    ),
    Method(
        name="GP+CLFDM+RDS",
        summary="SEDS II on a GP with RDS learned incrementally on later demonstrations (paper Eq. "
        "seds2_rds, Sec. V-B case 3)",
        build=_clfdm_rds,
        defaults={"base_params": CLFDM_DEFAULTS, "rds_params": PAPER_RDS},
        incremental=True,
    ),
)
"""The multi-model experiment's methods (paper Table III)."""

SWITCH_ENTRIES: tuple[Method, ...] = (
    Method(
        name="Linear+RDS-switch",
        summary=(
            "rds-gym's variant (not the paper's): Linear+RDS whose clock switches u off early, latched, once "
            "the motion has stood still away from the goal (generators.stall_switch.StallSwitchRDS)"
        ),
        build=_linear_switch_rds,
        defaults={"gain": 3.0, **RDS_DEFAULTS, **SWITCH_DEFAULTS},
        incremental=True,
    ),
    Method(
        name="SEDS+RDS-switch",
        summary=(
            "rds-gym's variant (not the paper's): SEDS+RDS with the same state-based switch-off "
            "(generators.stall_switch.StallSwitchRDS)"
        ),
        build=_seds_switch_rds,
        defaults={"seds": SEDS_DEFAULTS, **RDS_DEFAULTS, **SWITCH_DEFAULTS},
        incremental=True,
    ),
)
"""rds-gym's answer to RDS's stalls (``rds-gym reproduce stall``): registered after the tables' methods,
so Table I keeps its rows and the full bench runs them as DS agents of their own."""

_REGISTRY = Registry((*TABLE_I_ENTRIES, *MULTIMODEL_ENTRIES, *SWITCH_ENTRIES))


def register_method(method: Method) -> Method:
    """Add ``method`` to the catalogue (its name must be new): every consumer sees it from then on."""
    return _REGISTRY.register(method)


def method_names() -> tuple[str, ...]:
    """Names of every registered method, in table order (then the ones registered later)."""
    return _REGISTRY.names()


def get_method(name: str) -> Method:
    """The registered method ``name``; an unknown name raises ``ValueError`` listing the known ones."""
    return _REGISTRY.get(name)


def make_learner(
    name: str, dim: int, goal: np.ndarray | None = None, demos: Any = None, **overrides: Any
) -> Learner:
    """An unfitted learner of method ``name`` in ``dim`` dimensions converging to ``goal`` (default 0)."""
    return get_method(name).learner(dim, goal, demos, **overrides)


def fit_method(name: str, demos: Any, goal: np.ndarray | None = None, **overrides: Any) -> MotionGenerator:
    """Fit method ``name`` on ``demos`` and return the fitted motion generator."""
    demo_list = as_demos(demos)
    dim = int(np.shape(demo_list[0].pos)[1])
    learner = make_learner(name, dim, goal, demos=demo_list, **overrides)
    learner.fit(demo_list)
    return as_generator(learner)
