"""Scores put on one scale and aggregated as rliable does (Agarwal et al., NeurIPS 2021).

SEA is in mm² and its scale differs by an order of magnitude between shapes, so a median pooled over
shapes is decided by the largest ones and hides reversals. Here each episode's SEA is first placed
between two reference agents of the same shape and split (:mod:`rds_gym.agents.references`), which
learn nothing and are tuned by nothing:

    score = (floor - SEA) / (floor - ceiling)

with ``floor`` the median SEA of the unreshaped base system (``base-ds``) and ``ceiling`` that of the
scripted ``tracker``, which observes the scored demonstration. 0 is the base system, 1 the tracker,
a negative score is worse than not reshaping at all; a score above 1 beats the tracker.

The normalised scores form, per agent and split, a ``(runs, shapes)`` matrix: a *run* is one
evaluation episode of one seed (seeds × starts; the starts are the same for every agent), a *task* one
shape. On it rliable's aggregates give the interquartile mean (IQM), its stratified-bootstrap
interval (episodes resampled within each shape), the probability that one agent's episode scores
better than another's, and performance profiles (the fraction of episodes scoring above ``tau``).

Splits: ``seen`` (clean starts of the 3 training demonstrations), ``held-out`` (the 4 others),
``offset`` (seen starts moved 2-20 mm; scored against the seen demonstration).
"""

from __future__ import annotations

import contextlib
import warnings
from collections import defaultdict
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np

__all__ = [
    "CEILING_AGENT",
    "FLOOR_AGENT",
    "SPLITS",
    "anchors",
    "episode_split",
    "interval_estimates",
    "normalised",
    "performance_profiles",
    "probability_of_improvement",
    "score_matrices",
]

FLOOR_AGENT = "base-ds"
CEILING_AGENT = "tracker"
SPLITS: tuple[str, ...] = ("seen", "held-out", "offset")
N_REPS = 2000
"""Bootstrap resamples (rliable's default for profiles; its 50 000 for intervals costs minutes here)."""


def episode_split(row: dict[str, Any]) -> str | None:
    """The split an episode row belongs to (:data:`SPLITS`), ``None`` for perturbed episodes."""
    if row.get("condition") == "clean":
        return str(row["split"])
    if row.get("condition") == "offset" and float(row.get("offset_mm") or 0.0) > 0:
        return "offset"
    return None


def _sea(row: dict[str, Any]) -> float:
    v = row.get("sea")
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else float("nan")


def anchors(rows: Iterable[dict[str, Any]]) -> dict[tuple[str, str, str], tuple[float, float]]:
    """``(env_id, shape, split) -> (floor, ceiling)``: the median SEA of :data:`FLOOR_AGENT` and of
    :data:`CEILING_AGENT` there (only where both ran and differ)."""
    seas: dict[tuple[str, str, str, str], list[float]] = defaultdict(list)
    for r in rows:
        split = episode_split(r)
        if split is not None and r["agent"] in (FLOOR_AGENT, CEILING_AGENT):
            seas[(r["agent"], r["env_id"], r["shape"], split)].append(_sea(r))
    out = {}
    for (agent, env_id, shape, split), values in seas.items():
        if agent != FLOOR_AGENT:
            continue
        ceiling = seas.get((CEILING_AGENT, env_id, shape, split))
        if not ceiling:
            continue
        floor, top = float(np.nanmedian(values)), float(np.nanmedian(ceiling))
        if np.isfinite(floor) and np.isfinite(top) and floor != top:
            out[(env_id, shape, split)] = (floor, top)
    return out


def normalised(sea: float, floor: float, ceiling: float) -> float:
    """``(floor - sea) / (floor - ceiling)``: 0 at the floor, 1 at the ceiling."""
    return (floor - sea) / (floor - ceiling)


def score_matrices(rows: Sequence[dict[str, Any]], env_id: str, split: str) -> dict[str, np.ndarray]:
    """Per agent, the ``(runs, shapes)`` matrix of normalised scores in ``split`` on ``env_id``.

    Shapes are those every listed agent ran with both anchors (sorted); an agent's runs in a shape
    are its episodes ordered by seed, start and draw. An agent whose shapes hold different numbers of
    episodes (an unfinished grid) is left out of this split rather than padded. Episodes without a
    SEA (none in practice) count as the floor's score, 0.
    """
    table = anchors(rows)
    by: dict[str, dict[str, list[tuple[Any, ...]]]] = defaultdict(lambda: defaultdict(list))
    for r in rows:
        if r["env_id"] != env_id or episode_split(r) != split:
            continue
        key = (env_id, r["shape"], split)
        if key not in table:
            continue
        floor, ceiling = table[key]
        sea = _sea(r)
        score = normalised(sea, floor, ceiling) if np.isfinite(sea) else 0.0
        order = (r["seed"], r.get("demo", 0), float(r.get("offset_mm") or 0.0), r.get("draw", 0))
        by[r["agent"]][r["shape"]].append((*order, score))
    out: dict[str, np.ndarray] = {}
    shapes = sorted({s for agent in by.values() for s in agent})
    for agent, per_shape in by.items():
        if set(per_shape) != set(shapes):
            continue
        counts = {len(v) for v in per_shape.values()}
        if len(counts) != 1:
            continue
        cols = [np.array([t[-1] for t in sorted(per_shape[s])]) for s in shapes]
        out[agent] = np.stack(cols, axis=1)
    return out


def interval_estimates(
    matrices: dict[str, np.ndarray], reps: int = N_REPS, seed: int = 0
) -> dict[str, dict[str, float]]:
    """Per agent: IQM, median and mean of its normalised scores with 95 % stratified-bootstrap
    intervals (rliable's ``get_interval_estimates``), and the number of runs per shape.

    The three are rliable's: the IQM and the mean pool runs x shapes; the median is the median over
    shapes of each shape's mean over runs (so with one shape it is that shape's mean). Each agent's
    bootstrap starts from ``seed`` (:func:`_rliable`): its interval is the same in every run, whatever
    other agents a table holds, and the same as :func:`rds_gym.bench.score_agent` gives it alone."""
    from rliable import library as rly
    from rliable import metrics

    def aggregates(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x), metrics.aggregate_median(x), metrics.aggregate_mean(x)])

    out = {}
    for agent, m in matrices.items():
        with _rliable(seed):
            point, ci = rly.get_interval_estimates(
                {agent: m}, aggregates, reps=reps, random_state=np.random.RandomState(seed)
            )
        p, c = point[agent], ci[agent]
        out[agent] = {
            "iqm": float(p[0]), "iqm_low": float(c[0, 0]), "iqm_high": float(c[1, 0]),
            "median": float(p[1]), "median_low": float(c[0, 1]), "median_high": float(c[1, 1]),
            "mean": float(p[2]), "mean_low": float(c[0, 2]), "mean_high": float(c[1, 2]),
            "runs_per_shape": int(m.shape[0]), "shapes": int(m.shape[1]),
        }  # fmt: skip
    return out


def probability_of_improvement(
    matrices: dict[str, np.ndarray], x: str, y: str, reps: int = N_REPS, seed: int = 0
) -> tuple[float, float, float]:
    """``P(X > Y)``: the probability that an episode of agent ``x`` scores higher than one of ``y``
    on the same shape, averaged over shapes, with its stratified-bootstrap interval (rliable)."""
    from rliable import library as rly
    from rliable import metrics

    pair = {f"{x},{y}": (matrices[x], matrices[y])}
    with _rliable(seed):
        point, ci = rly.get_interval_estimates(
            pair, metrics.probability_of_improvement, reps=reps, random_state=np.random.RandomState(seed)
        )
    key = f"{x},{y}"
    low, high = np.ravel(ci[key])
    return float(point[key]), float(low), float(high)


def performance_profiles(
    matrices: dict[str, np.ndarray], taus: np.ndarray, reps: int = N_REPS, seed: int = 0
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Per agent, the fraction of episodes whose normalised score exceeds each ``tau`` and its 95 %
    interval (rliable's ``create_performance_profile``), each agent's bootstrap from ``seed``."""
    from rliable import library as rly

    profiles: dict[str, np.ndarray] = {}
    cis: dict[str, np.ndarray] = {}
    for agent, m in matrices.items():
        with _rliable(seed):
            p, c = rly.create_performance_profile({agent: m}, taus, reps=reps)
        profiles[agent], cis[agent] = p[agent], c[agent]
    return profiles, cis


@contextlib.contextmanager
def _rliable(seed: int) -> Iterator[None]:
    """Around one rliable call: numpy's global generator seeded with ``seed``, the caller's state put
    back after. rliable 1.2's stratified bootstraps draw their indices from ``np.random``'s global state
    (``np.random.choice`` in ``StratifiedBootstrap.update_indices``), not from the ``random_state``
    they are given, so without this an interval changes from run to run and with every call before it.
    Its ``random_state`` keyword also makes arch warn that the keyword will change: silenced, since it
    tells a user of this module nothing."""
    state = np.random.get_state()  # noqa: NPY002  (the legacy global state is what rliable reads)
    np.random.seed(seed)  # noqa: NPY002
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=FutureWarning, module="arch")
            yield
    finally:
        np.random.set_state(state)  # noqa: NPY002
