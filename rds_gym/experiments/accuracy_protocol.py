"""The accuracy protocol of Table I (:mod:`rds_gym.experiments.accuracy`): every free choice in one
place (:class:`Protocol`, :data:`PROTOCOL`), in words for ``accuracy.md`` (:func:`protocol_text`), and the
demonstrations it prepares (:func:`reference_demos`, :func:`training_demos`, :func:`heldout_demos`).
Its history and rationale: :mod:`rds_gym.experiments.accuracy`'s docs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal

import numpy as np

from rds_gym import catalogue, validation
from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.protocol import TRAIN_DEMOS

N_HELDOUT = 4  # LASA has 7 demonstrations per shape; the paper trains on the first 3


@dataclass(frozen=True)
class Protocol:
    """Every free choice of the accuracy test, in one place (see the module docs).

    Attributes
    ----------
    n_demos, n_samples, n_drop : the paper's data: first ``n_demos`` demonstrations, ``n_samples``
        samples each, the last ``n_drop`` removed for training.
    t_f_factor : ``t_f = t_f_factor ×`` the longest training demonstration's duration (methods
        with a clock only).
    velocities : ``"recorded"`` (LASA's recorded velocities at the kept samples) or
        ``"finite-difference"`` (``np.gradient`` of the kept positions).
    offset : sub-sampling offset, in full-rate samples: indices ``round(linspace(offset, T-1, n))``.
    subsampling : ``"linspace"`` (the indices above) or ``"authors"``: the authors' ``1:10:1000``
        (indices 0, 10, ..., 990), the reference demonstration those plus the last sample (it ends at
        the goal like the reproductions), the training set the 100 without their last ``n_drop``;
        a SEDS base is then trained on the reference (the 100 plus the last point, as the authors'
        models were).
    dt : integration step (s).
    tol : a full rollout ends once within ``tol`` (mm) of the goal with the method's input off.
    arrival_tol : radius (mm) of the first arrival at which the second reproduction is cut.
    """

    n_demos: int = len(TRAIN_DEMOS)
    n_samples: int = 100
    n_drop: int = 10
    t_f_factor: float = catalogue.T_F_FACTOR
    velocities: Literal["recorded", "finite-difference"] = "recorded"
    offset: int = 0
    subsampling: Literal["linspace", "authors"] = "linspace"
    dt: float = 0.01
    tol: float = 0.1
    arrival_tol: float = 1.0

    def __post_init__(self) -> None:
        validation.positive("t_f_factor", self.t_f_factor)
        validation.choice("velocities", self.velocities, ["recorded", "finite-difference"])
        validation.non_negative_int("offset", self.offset)
        validation.choice("subsampling", self.subsampling, ["linspace", "authors"])
        validation.positive("dt", self.dt)
        validation.positive("arrival_tol", self.arrival_tol)


PROTOCOL = Protocol()


def protocol_text(protocol: Protocol = PROTOCOL) -> str:
    """The protocol in words (for ``accuracy.md`` and the README)."""
    vel = (
        "the recorded LASA velocities at the kept samples"
        if protocol.velocities == "recorded"
        else "finite differences of the kept positions"
    )
    return (
        f"**Protocol** (one for every row). Data as the paper's Sec. V-A: the first {protocol.n_demos} "
        f"demonstrations of each of the 26 LASA shapes, sub-sampled to {protocol.n_samples} samples at "
        f"indices round(linspace({protocol.offset}, 999, {protocol.n_samples})) — the authors' code "
        "takes 1:10:1000 (every 10th sample from the first, without the last; their SEDS models were "
        "trained on those plus the last point), a different sub-sampling that ours shifts by up to "
        f"9 samples; velocities = {vel}, the last {protocol.n_drop} samples removed, all "
        f"{protocol.n_samples - protocol.n_drop} points used (no sparsity); every method with its "
        "registry defaults, the RDS and LMDS rows in three GP regimes (see the row suffixes). Clock: "
        f"t_f = {protocol.t_f_factor:g} × the longest training demonstration of the shape (the paper: "
        "larger than the demonstration time), the same rule for every method with a clock. This rule "
        "came last: t_f was 10 s, then 0.9 and 0.92 × the demonstration (chosen from a t_f sweep "
        "whose Linear+RDS numbers had been looked at), before it was set to this rule. One reproduction "
        "from each training demonstration's start, each rolled out on its own (RK4, dt = "
        f"{protocol.dt:g} s, divided where a model is too stiff for it: rollout_dt_s) until it "
        f"converges (within {protocol.tol:g} mm with the input off); each "
        "reproduction is scored twice: the full rollout, and the rollout stopped at its first arrival "
        f"within {protocol.arrival_tol:g} mm of the goal (independent of t_f). This is not what the "
        "authors' MATLAB loop (main_LASA.m) does: it runs Multi_Models_4 with demonstrations 1, 3, 5, "
        "7, blends f + w (GP − f) with the GP on the velocities, takes Euler steps of 10 × the data's "
        "dt, cuts the blend at step 95 (≈ 0.98 × the mean demonstration time) and then decays it as "
        "exp(−13 t), stops within 1e-3 mm of the goal, and scores a per-axis DTW. SEA as the paper: the "
        "reproduction re-sampled equidistantly along its path to the 100 samples of the demonstration "
        "it starts from (not the trimmed 90); shape error: the floor-free variant (both paths "
        "re-sampled along their arc length). V_rmse: the field with the clock on (s = 1) at the "
        "training points against their velocities, and at the points of the "
        f"{N_HELDOUT} held-out demonstrations of the shape (same sub-sampling)."
    )


# -- data ---------------------------------------------------------------------------------------------
def subsample(demo: Demonstration, protocol: Protocol = PROTOCOL) -> Demonstration:
    """``protocol.n_samples`` samples of ``demo`` from index ``protocol.offset`` to its last (the goal)."""
    n = demo.n_samples
    if protocol.offset >= n - protocol.n_samples:
        raise ValueError(f"offset {protocol.offset} leaves fewer than {protocol.n_samples} samples of {n}")
    if protocol.subsampling == "authors":  # 1:10:1000 plus the last sample (the goal)
        step = n // protocol.n_samples
        idx = np.r_[np.arange(protocol.offset, n, step)[: protocol.n_samples], n - 1]
    else:
        idx = np.round(np.linspace(protocol.offset, n - 1, protocol.n_samples)).astype(int)
    pos, t = demo.pos[idx], demo.t[idx]
    vel = demo.vel[idx] if protocol.velocities == "recorded" else np.gradient(pos, t, axis=0)
    return Demonstration(pos, vel, t)


def reference_demos(shape: str, protocol: Protocol = PROTOCOL) -> list[Demonstration]:
    """The demonstrations scored against: sub-sampled, ending at the goal like the reproductions."""
    return [subsample(d, protocol) for d in lasa.load(shape).demos[: protocol.n_demos]]


def training_demos(shape: str, protocol: Protocol = PROTOCOL) -> list[Demonstration]:
    """The paper's training set of one shape: the reference demonstrations without their last samples
    (with the authors' sub-sampling also without the appended last sample)."""
    extra = 1 if protocol.subsampling == "authors" else 0
    return [d.drop_last(protocol.n_drop + extra) for d in reference_demos(shape, protocol)]


def heldout_demos(shape: str, protocol: Protocol = PROTOCOL) -> list[Demonstration]:
    """The shape's other demonstrations, prepared like the training set (for held-out V_rmse)."""
    demos = lasa.load(shape).demos[protocol.n_demos : protocol.n_demos + N_HELDOUT]
    extra = 1 if protocol.subsampling == "authors" else 0
    return [subsample(d, protocol).drop_last(protocol.n_drop + extra) for d in demos]


def protocol_summary(protocol: Protocol = PROTOCOL) -> dict[str, Any]:
    """The protocol's fields (JSON-able, for model files' metadata)."""
    return {k: getattr(protocol, k) for k in protocol.__dataclass_fields__}


def with_protocol(**changes: Any) -> Protocol:
    """:data:`PROTOCOL` with some fields changed (for sensitivity studies)."""
    return replace(PROTOCOL, **changes)
