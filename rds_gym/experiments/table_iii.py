"""Paper Table III's settings, cases and results, shared by the experiment and its report.

:mod:`rds_gym.experiments.multimodel` runs the cases, :mod:`rds_gym.experiments.multimodel_report`
writes ``multimodel.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rds_gym.data.demonstration import Demonstration
from rds_gym.ds.gpds import PAPER_GP
from rds_gym.ds.wsaqf import WSAQF
from rds_gym.ds.wsaqf_learning import PAPER_N_COMPONENTS

N_SAMPLES = 100
START_GROUP_FRACTION = 0.5
GP_PARAMS: dict[str, float] = dict(PAPER_GP)  # σ_k² = 1 (mm/s)², l = 3 mm², σ_n² = 0.4 (mm/s)²
N_COMPONENTS = PAPER_N_COMPONENTS
C_BAR = 10.0  # mm/s, the paper's 0.01 m/s
C_BAR_SENSITIVITY = (0.01, 1.0, 3.0, 5.0)  # mm/s: the paper's number read in the data's units, and between
T_F = 10.0  # s
DT = 0.01  # s
TOL = 0.1  # mm: a reproduction has converged within this distance of the goal
DURATION = T_F + 10.0  # s
CASE_NAMES = {
    1: "GP + SEDSII (initial CLF, GP updated)",
    2: "GP + SEDSII (CLF re-trained)",
    3: "GP + SEDSII + RDS (initial CLF)",
}


@dataclass
class CaseResult:
    """One case on one LASA set: the final model, its reproductions, its updates."""

    case: int
    label: str
    model: Any
    paths: list[np.ndarray]
    converged: np.ndarray
    update_times: list[float] = field(default_factory=list)
    kept: list[tuple[int, int]] = field(default_factory=list)


@dataclass
class SetResult:
    """Everything about one ``Multi_Models_*`` set."""

    name: str
    demos: list[Demonstration]
    demo_indices: list[int]
    full: list[Demonstration]
    cases: dict[Any, CaseResult]
    initial_violation: list[float]
    rows: list[dict]
    clfs: dict[int, WSAQF] = field(default_factory=dict)
    """The CLFs used, by the number of motions each was learned on (1: the initial one)."""
