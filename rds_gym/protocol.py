"""The comparison protocol: which shapes, which starts, what is measured, and how sure we are.

Everything here is fixed from principle before any agent's number was looked at (issue 12, "A
protocol that separates agents"); change it only for a reason stated here, never to move a result.

This is the protocol's one home, on the ground floor: it imports nothing of rds-gym but the data and
the metrics, so the agents (the hyper-parameter search's shapes), the bench and the experiments all
read it. The checks of what an agent observes need the environments and live in
:mod:`rds_gym.bench.protocol`, which also re-exports everything here.

Training demonstrations
    Every agent learns a shape from its first three demonstrations, :data:`TRAIN_DEMOS` (the *seen*
    ones); the other four are held out.

Shapes
    The 26 LASA single shapes are ordered by a property of the data alone: the **total turning
    angle** of demonstration 0 sub-sampled to 100 points (:func:`turning_angle`, the summed absolute
    change of the direction of motion). A motion that turns more is harder to trace and to generalise.
    :data:`TEST_SHAPES` span easy to hard (Angle 226°, GShape 529°, Sshape 534°, Snake 649°) and are
    the only shapes the offsets track (:data:`FULL_PROTOCOL`) reports learned agents on; the skill and
    new-demonstration tracks report on the 8 :data:`SKILL_TEST_SHAPES` (those 4 and 4 more by a stated
    rule). :data:`TUNING_SHAPES` (Trapezoid 293°, Sine 493°, Leaf_2 628°) interleave them on the same
    scale, belong to neither list and are the only shapes any hyper-parameter search may use — never
    reported as results. DS agents, which have no hyper-parameters tuned here, run on all 26
    (:data:`DS_SHAPES`).

Starts
    Generalisation is measured where it is hard: from each *seen* demonstration's start (the 3 an
    agent learned from) offset by :data:`OFFSETS_MM` = 0, 2, 5, 10, 20 mm in a uniformly random
    direction, :data:`N_DRAWS` draws per non-zero offset (0 mm is the one clean start), scored
    against that demonstration. The draws are seeded from (shape, demonstration, offset, draw) only —
    never from the agent or its seed — so every agent meets the very same starts
    (:func:`offset_starts`). The 4 held-out LASA starts stay as their own row (``split = held-out``
    of the clean condition). Checkpoint selection, if any, uses :func:`validation_starts`: a
    separately seeded set (other salt, offsets drawn in 1–10 mm) that is never reported. The
    perturbation conditions (noisy starts, push, hold) run on the test shapes; the other shapes run
    the 7 clean starts (that keeps the DS part of the full bench near an hour on 2 workers).

Measures (per episode; :mod:`rds_gym.bench.evaluate`)
    SEA and shape error against the reference, success (within the goal tolerance at the end),
    final distance, time to goal, and the **stall** (:func:`rds_gym.metrics.stalled`, the one
    definition; the constants live there and are re-exported here): an episode stalls if, over some
    window of :data:`STALL_SECONDS` lying wholly farther than :data:`STALL_RADIUS_FACTOR` × the goal
    tolerance from the goal, it moves less than :data:`STALL_SPEED_FRACTION` of its reference's mean
    speed × the window (its displacement over the window, on the executed path) — it has
    stopped short of the goal (the spurious equilibria of ``f + u`` away from the data, until the
    clock switches ``u`` off). A demonstration never does that: its slowest second away from the goal
    moves far more (checked by the tests on all 26 shapes). Under the ``hold`` perturbation the arm is
    held by force, so the stall is not scored there.

Tracks (:data:`TRACKS`, each with its own tables)
    ``skill``: no agent observes the demonstration an episode is scored against
    (:func:`rds_gym.bench.protocol.check_information`). ``newdemo`` (:data:`NEWDEMO_PROTOCOL`, the
    skill track's shapes and starts): before each episode that demonstration is handed to the agent
    by its own means (``with_demonstration``, :class:`rds_gym.bench.evaluate.HandOver`) and what the
    hand-over cost is recorded; an agent observing reference points observes it
    (:func:`rds_gym.bench.protocol.track_observation_kwargs`).

Intervals
    Every headline number carries a percentile bootstrap 95 % interval (:func:`bootstrap_ci`,
    :data:`N_BOOTSTRAP` resamples), resampling the *runs* (agent × shape × seed) within each shape
    (stratified), and the episodes within each run, so an interval reflects both seeds and starts;
    a ratio of two agents' numbers is bootstrapped as a ratio of the paired resamples.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from rds_gym.metrics import STALL_RADIUS_FACTOR, STALL_SECONDS, STALL_SPEED_FRACTION

__all__ = [
    "TRAIN_DEMOS",
    "TEST_SHAPES",
    "TUNING_SHAPES",
    "DS_SHAPES",
    "TURNING_ANGLES_DEG",
    "OFFSETS_MM",
    "N_DRAWS",
    "N_VALIDATION_DRAWS",
    "VALIDATION_OFFSETS_MM",
    "STALL_SECONDS",
    "STALL_SPEED_FRACTION",
    "STALL_RADIUS_FACTOR",
    "N_BOOTSTRAP",
    "Protocol",
    "SKILL_PROTOCOL",
    "SKILL_TEST_SHAPES",
    "NEWDEMO_PROTOCOL",
    "QUICK_NEWDEMO_PROTOCOL",
    "QUICK_SKILL_PROTOCOL",
    "PROTOCOLS",
    "TRACKS",
    "skill_test_shapes",
    "FULL_PROTOCOL",
    "QUICK_PROTOCOL",
    "turning_angle",
    "offset_starts",
    "validation_starts",
    "bootstrap_ci",
    "bootstrap_ratio_ci",
]

TRAIN_DEMOS: tuple[int, ...] = (0, 1, 2)
"""The training demonstrations (Table I's protocol): every agent learns a LASA shape from its first three
demonstrations (the paper shows them; the other four are held out). The seen starts are theirs."""

TEST_SHAPES: tuple[str, ...] = ("Angle", "GShape", "Sshape", "Snake")
"""Reported shapes for every agent, easy to hard by :func:`turning_angle` (226°, 529°, 534°, 649°)."""

TUNING_SHAPES: tuple[str, ...] = ("Trapezoid", "Sine", "Leaf_2")
"""Hyper-parameter search only, never reported (293°, 493°, 628°: interleaved with the test shapes)."""

SKILL_TEST_SHAPES: tuple[str, ...] = (
    "Angle", "JShape", "CShape", "PShape", "GShape", "Sshape", "Snake", "WShape",
)  # fmt: skip
"""The skill track's reported shapes (8), easy to hard by :func:`turning_angle`. Chosen by a rule stated
before any run of that track: keep :data:`TEST_SHAPES`; rank the 19 single shapes that are neither test
nor tuning shapes by turning angle and add those of ranks ``round(i * 18 / 3)``, ``i = 0..3`` (the
easiest, the hardest and two evenly between): JShape 230°, CShape 322°, PShape 437°, WShape 663°
(:func:`skill_test_shapes` recomputes them; a test checks)."""

TURNING_ANGLES_DEG: dict[str, float] = {
    "Angle": 226.0,
    "Trapezoid": 293.0,
    "Sine": 493.0,
    "GShape": 529.0,
    "Sshape": 534.0,
    "Leaf_2": 628.0,
    "Snake": 649.0,
}
"""The turning angles the shape lists were chosen by (rounded; recomputed by the tests)."""


def _all_single() -> tuple[str, ...]:
    from rds_gym.data import lasa

    return tuple(lasa.SINGLE_NAMES)


DS_SHAPES = "*"
"""DS agents run on every LASA single shape (``"*"``: :data:`rds_gym.data.lasa.SINGLE_NAMES`)."""

OFFSETS_MM: tuple[float, ...] = (0.0, 2.0, 5.0, 10.0, 20.0)
"""Start offsets around each seen demonstration's start (mm). The held-out LASA starts sit a median
1.9 mm from a seen one, so 2 mm is the LASA spread and 5–20 mm is where generalisation is tested."""

N_DRAWS = 20
"""Draws (directions) per non-zero offset and seen demonstration."""

N_VALIDATION_DRAWS = 5
"""Draws per validation offset (checkpoint selection only, never reported)."""

VALIDATION_OFFSETS_MM: tuple[float, ...] = (1.0, 3.0, 7.0)

N_BOOTSTRAP = 2000
"""Bootstrap resamples per interval."""


@dataclass(frozen=True)
class Protocol:
    """One evaluation protocol: the offsets and draws, and on which shapes they run.

    ``offset_shapes`` ``None`` means every shape an agent runs on. ``name`` goes into each record, so a
    record evaluated under another protocol is recomputed rather than mixed in.
    """

    name: str
    offsets_mm: tuple[float, ...] = OFFSETS_MM
    draws: int = N_DRAWS
    offset_shapes: tuple[str, ...] | None = TEST_SHAPES
    perturbation_shapes: tuple[str, ...] | None = TEST_SHAPES
    """Shapes that also run the perturbation conditions (noise, push, hold); the others run clean starts
    only (all 7: seen and held-out). ``None``: every shape. Tasks without shapes always run them."""
    track: str | None = None
    """The information track (:data:`TRACKS`): under ``"skill"`` no agent may observe the scored
    demonstration (:func:`rds_gym.bench.protocol.check_information`); under ``"newdemo"`` it is
    handed to every agent before its episode (:mod:`rds_gym.bench.evaluate`); ``None``: the earlier
    protocols, which did not check."""

    def runs_perturbations(self, shape: str | None) -> bool:
        """Whether the perturbation conditions run for ``shape``."""
        return shape is None or self.perturbation_shapes is None or shape in self.perturbation_shapes

    def runs_offsets(self, shape: str | None) -> bool:
        """Whether episodes from offset starts run for ``shape`` (LASA shapes only)."""
        if shape is None or self.draws < 1:
            return False
        return self.offset_shapes is None or shape in self.offset_shapes


def skill_test_shapes(n_added: int = 4) -> tuple[str, ...]:
    """:data:`TEST_SHAPES` plus ``n_added`` shapes spread over the turning-angle ranking of the single
    shapes that are neither test nor tuning shapes (the rule of :data:`SKILL_TEST_SHAPES`), ordered by
    turning angle."""
    from rds_gym.data import lasa

    angle = {s: turning_angle(lasa.load(s).demos[0].pos) for s in lasa.SINGLE_NAMES}
    rest = sorted((s for s in angle if s not in TEST_SHAPES + TUNING_SHAPES), key=angle.__getitem__)
    last = len(rest) - 1
    added = [rest[round(i * last / (n_added - 1))] for i in range(n_added)]
    return tuple(sorted((*TEST_SHAPES, *added), key=angle.__getitem__))


FULL_PROTOCOL = Protocol("offsets-v1")
"""The reported protocol: 0/2/5/10/20 mm × 20 draws around the seen starts of the test shapes, the
perturbations on the test shapes, clean starts (seen and held-out) on every shape."""

QUICK_PROTOCOL = Protocol("offsets-quick-v1", draws=2, offset_shapes=("Sshape",))
"""``--quick``: the same offsets with 2 draws on Sshape only (the wiring and the same tables and
figures, not a result)."""

SKILL_PROTOCOL = Protocol(
    "skill-v1", offset_shapes=SKILL_TEST_SHAPES, perturbation_shapes=SKILL_TEST_SHAPES, track="skill"
)
"""The skill track (the paper's setting): the offsets, draws and perturbations of :data:`FULL_PROTOCOL`
on the 8 :data:`SKILL_TEST_SHAPES`; an agent observing the scored demonstration is refused."""

QUICK_SKILL_PROTOCOL = Protocol("skill-quick-v1", draws=2, offset_shapes=("Sshape",), track="skill")
"""``--quick`` of the skill track (the wiring, not a result)."""

NEWDEMO_PROTOCOL = Protocol(
    "newdemo-v1", offset_shapes=SKILL_TEST_SHAPES, perturbation_shapes=SKILL_TEST_SHAPES, track="newdemo"
)
"""The new-demonstration track: the starts, offsets, draws and perturbations of :data:`SKILL_PROTOCOL`
on the same 8 shapes; every start is scored against its own demonstration, which is handed to the agent
before its episode by the agent's own means (``with_demonstration``: :mod:`rds_gym.bench.evaluate`)."""

QUICK_NEWDEMO_PROTOCOL = Protocol("newdemo-quick-v1", draws=2, offset_shapes=("Sshape",), track="newdemo")
"""``--quick`` of the new-demonstration track (the wiring, not a result)."""

PROTOCOLS = {
    p.name: p
    for p in (
        FULL_PROTOCOL, QUICK_PROTOCOL, SKILL_PROTOCOL, QUICK_SKILL_PROTOCOL, NEWDEMO_PROTOCOL,
        QUICK_NEWDEMO_PROTOCOL,
    )
}  # fmt: skip


def turning_angle(pos: np.ndarray, n: int = 100) -> float:
    """Total turning angle (degrees) of a path ``pos`` ``(T, 2)`` sub-sampled to ``n`` points in time.

    The sum of the absolute angles between successive displacement vectors (zero-length steps skipped).
    """
    pos = np.asarray(pos, dtype=float)
    idx = np.unique(np.linspace(0, len(pos) - 1, min(n, len(pos))).round().astype(int))
    d = np.diff(pos[idx], axis=0)
    d = d[np.linalg.norm(d, axis=1) > 1e-12]
    if len(d) < 2:
        return 0.0
    heading = np.arctan2(d[:, 1], d[:, 0])
    turn = np.angle(np.exp(1j * np.diff(heading)))
    return float(np.degrees(np.abs(turn).sum()))


def _rng(*key: object) -> np.random.Generator:
    digest = hashlib.sha256("/".join(map(str, key)).encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def _directions(salt: str, shape: str, demo: int, offset: float, draws: int) -> np.ndarray:
    angles = np.array([_rng(salt, shape, demo, f"{offset:g}", k).uniform(0, 2 * np.pi) for k in range(draws)])
    return np.stack([np.cos(angles), np.sin(angles)], axis=1)


def offset_starts(shape: str, demo: int, offset_mm: float, draws: int = N_DRAWS) -> np.ndarray:
    """``(draws, 2)`` offsets (mm) of length ``offset_mm`` to add to demonstration ``demo``'s start.

    Draw ``k``'s direction depends only on (shape, demo, offset, k): the same for every agent and seed,
    and the first ``k`` draws of a longer list are the same draws. 0 mm gives one zero offset.
    """
    if offset_mm == 0:
        return np.zeros((1, 2))
    return offset_mm * _directions("test", shape, demo, offset_mm, draws)


def validation_starts(shape: str, demo: int, draws: int = N_VALIDATION_DRAWS) -> np.ndarray:
    """Offsets for checkpoint selection: :data:`VALIDATION_OFFSETS_MM` × ``draws``, another salt."""
    return np.concatenate(
        [r * _directions("validation", shape, demo, r, draws) for r in VALIDATION_OFFSETS_MM]
    )


TRACKS: dict[str, str] = {
    "skill": "every agent has the training demonstrations (0-2), the goal and its own state; a learned "
    "agent may observe a reference made from the training demonstrations, or time, and nothing of the "
    "demonstration an episode is scored against",
    "newdemo": "as skill, and before each episode the demonstration it is scored against is handed to the "
    "agent by the agent's own means (with_demonstration: DS agents add it incrementally or refit, "
    "behaviour cloning refits on its data plus it, an agent observing a reference observes it); what "
    "each spends on it is recorded",
}
"""The information tracks and what each lets an agent observe (each has its own tables)."""


_NAN_STATS: dict[Callable[..., Any], Callable[..., Any]] = {
    np.mean: np.nanmean,
    np.median: np.nanmedian,
    np.nanmean: np.nanmean,
    np.nanmedian: np.nanmedian,
}


def _resample_stats(
    groups: list[list[np.ndarray]], statistic: Callable[..., Any], n: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` stratified two-level resamples (strata kept, runs resampled within each stratum, episodes
    within each drawn run) reduced by ``statistic``; batched with NaN padding for the mean and median."""
    blocks = []
    for runs in groups:
        width = max(len(r) for r in runs)
        values = np.full((len(runs), width), np.nan)
        for i, r in enumerate(runs):
            values[i, : len(r)] = r
        lengths = np.array([len(r) for r in runs])
        blocks.append((values, lengths))
    nan_stat = _NAN_STATS.get(statistic)
    out = np.empty(n)
    chunk = 256
    for start in range(0, n, chunk):
        m = min(chunk, n - start)
        parts = []
        for values, lengths in blocks:
            k, width = values.shape
            pick = rng.integers(0, k, (m, k))  # runs, per resample
            size = lengths[pick]  # (m, k)
            ep = np.floor(rng.random((m, k, width)) * size[..., None]).astype(int)
            drawn = values[pick[..., None], ep]
            drawn[np.arange(width)[None, None, :] >= size[..., None]] = np.nan
            parts.append(drawn.reshape(m, -1))
        sample = np.concatenate(parts, axis=1)
        if nan_stat is not None:
            out[start : start + m] = nan_stat(sample, axis=1)
        else:
            out[start : start + m] = [statistic(row[np.isfinite(row)]) for row in sample]
    return out


def _strata(runs: Sequence[Sequence[float]], strata: Sequence[object] | None) -> list[list[np.ndarray]]:
    keys = list(strata) if strata is not None else [0] * len(runs)
    if len(keys) != len(runs):
        raise ValueError(f"strata has {len(keys)} labels for {len(runs)} runs")
    by: dict[object, list[np.ndarray]] = {}
    for key, run in zip(keys, runs, strict=True):
        arr = np.asarray(run, dtype=float)
        arr = arr[np.isfinite(arr)]
        if arr.size:
            by.setdefault(key, []).append(arr)
    return list(by.values())


def bootstrap_ci(
    runs: Sequence[Sequence[float]],
    statistic: Callable[[np.ndarray], float] = np.mean,
    strata: Sequence[object] | None = None,
    n: int = N_BOOTSTRAP,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float, float]:
    """``(estimate, low, high)``: ``statistic`` of all episodes and its percentile bootstrap interval.

    ``runs`` holds each run's episode values (non-finite ones dropped); ``strata`` labels each run
    (e.g. its shape) and resampling keeps every stratum's number of runs. All-NaN input gives NaNs.
    """
    groups = _strata(runs, strata)
    if not groups:
        return (float("nan"),) * 3
    rng = np.random.default_rng(seed)
    estimate = float(statistic(np.concatenate([r for g in groups for r in g])))
    boot = _resample_stats(groups, statistic, n, rng)
    lo, hi = np.nanquantile(boot, [(1 - level) / 2, (1 + level) / 2])
    return estimate, float(lo), float(hi)


def bootstrap_ratio_ci(
    num: Sequence[Sequence[float]],
    den: Sequence[Sequence[float]],
    statistic: Callable[[np.ndarray], float] = np.median,
    num_strata: Sequence[object] | None = None,
    den_strata: Sequence[object] | None = None,
    n: int = N_BOOTSTRAP,
    seed: int = 0,
    level: float = 0.95,
) -> tuple[float, float, float]:
    """``(ratio, low, high)`` of ``statistic(num) / statistic(den)``, both resampled independently."""
    g_num, g_den = _strata(num, num_strata), _strata(den, den_strata)
    if not g_num or not g_den:
        return (float("nan"),) * 3
    rng = np.random.default_rng(seed)

    def stat(groups: list[list[np.ndarray]]) -> float:
        return float(statistic(np.concatenate([r for g in groups for r in g])))

    with np.errstate(divide="ignore", invalid="ignore"):
        estimate = stat(g_num) / stat(g_den)
        boot = _resample_stats(g_num, statistic, n, rng) / _resample_stats(g_den, statistic, n, rng)
    lo, hi = np.nanquantile(boot, [(1 - level) / 2, (1 + level) / 2])
    return float(estimate), float(lo), float(hi)
