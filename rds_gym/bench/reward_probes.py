"""Does the reward define the task? The tracer against degenerate scripted policies, on every shape.

Each probe of :mod:`rds_gym.envs.tasks.probes` runs one episode in the environment itself (the
PyBullet arm's lag included) from a demonstration's start, scored against that demonstration. For
each episode this records the discounted return at every gamma of :data:`GAMMAS`, split into the
reward's three terms (the time-aligned area, the success bonus, the distance penalty after the
reference has ended), and the paper's SEA of the executed path (path re-sampling, as the bench
reports it). Per episode group (one task, one start) it then says:

- the **margin** of tracing: the tracer's return minus the best degenerate probe's, at each gamma;
- the **Spearman rank correlation** of return and ``-SEA`` over the probes;
- the **disagreements**: pairs of probes where the return prefers the one whose SEA is larger, by
  more than :data:`RETURN_TOL` in return and :data:`SEA_RTOL` in SEA.

:mod:`rds_gym.bench.reward_report` writes the report (``summary.md``, ``probes.png``) and is the
command ``rds-gym reward-probes``.
"""

from __future__ import annotations

import csv
import io
import math
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.envs.tasks.probes import PROBES, TRACER, Plan, plan, probe_velocity
from rds_gym.persistence import atomic_write_bytes

__all__ = [
    "GAMMAS",
    "JOINT",
    "LASA",
    "RETURN_TOL",
    "SEA_RTOL",
    "Episode",
    "disagreements",
    "fast_demo",
    "margins",
    "run_probes",
    "spearman",
    "read_csv",
    "write_csv",
]

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"
GAMMAS = (1.0, 0.99)
RETURN_TOL = 0.5
"""A pair disagrees only if the return prefers the larger-SEA probe by more than this (reward units) ..."""
SEA_RTOL = 0.10
"""... and that probe's SEA is more than this fraction larger than the other's."""
N_STARTS = 7
"""Demonstrations (starts) per LASA shape."""

Episode = dict[str, Any]
"""One probe's episode: ``task``, ``shape``, ``demo``, ``probe``, ``steps``, ``success``, ``sea``,
``aligned_area`` and, per gamma ``g`` (``g1``, ``g0.99``), ``return_g``, ``area_g``, ``bonus_g``,
``penalty_g`` (the return's three terms)."""


def gamma_key(g: float) -> str:
    """``1.0`` → ``"g1"``, ``0.99`` → ``"g0.99"``."""
    return f"g{g:g}"


def fast_demo(shape: str) -> int:
    """The one start of ``shape`` a partial run uses: the shape's index in ``lasa.NAMES`` modulo 7
    (consecutive shapes, consecutive starts: every start is used on some shape)."""
    from rds_gym.data import lasa

    return lasa.NAMES.index(validation.choice("shape", shape, lasa.NAMES)) % N_STARTS


def run_episode(env: Any, demo: int, probe: str) -> Episode:
    """One episode of ``probe`` from the start of reference ``demo``, scored against it."""
    from rds_gym.envs import task_spec

    spec = task_spec(env)
    c = spec.reward
    obs, _ = env.reset(seed=0, options={"demo": demo})
    x = spec.position(obs)
    targets = plan(
        probe, Plan(spec.references[demo], spec.control_dt, spec.max_steps, x, spec.goal, spec.max_speed)
    )
    terms: dict[str, list[float]] = {"area": [], "bonus": [], "penalty": []}
    aligned_area = 0.0
    info: dict[str, Any] = {}
    for k in range(spec.max_steps):
        obs, r, terminated, truncated, info = env.step(
            spec.action(probe_velocity(targets, k, x, spec.control_dt))
        )
        x = spec.position(obs)
        area = -float(info["area"]) / c.area_scale
        bonus = c.success_bonus if info["is_success"] else 0.0
        terms["area"].append(area)
        terms["bonus"].append(bonus)
        terms["penalty"].append(float(r) - area - bonus)
        aligned_area += float(info["area"])
        if terminated or truncated:
            break
    steps = len(terms["area"])
    rec: Episode = {
        "task": spec.task,
        "shape": spec.shape if spec.shape is not None else "JointReshape",
        "demo": demo,
        "probe": probe,
        "steps": steps,
        "success": bool(info.get("is_success", False)),
        "sea": float(info["sea"]),
        "aligned_area": aligned_area,
        "final_distance": float(info["distance_to_goal"]),
    }
    for g in GAMMAS:
        w = g ** np.arange(steps)
        key = gamma_key(g)
        parts = {name: float(np.dot(w, v)) for name, v in terms.items()}
        rec[f"return_{key}"] = sum(parts.values())
        for name, v in parts.items():
            rec[f"{name}_{key}"] = v
    return rec


def run_group(env: Any, demo: int, probes: Iterable[str] = tuple(PROBES)) -> list[Episode]:
    """Every probe in ``probes`` from the start of reference ``demo``."""
    return [run_episode(env, demo, name) for name in probes]


def run_probes(
    shapes: Sequence[str],
    demos: Callable[[str, int], Sequence[int]],
    joint: bool = True,
    progress: Callable[[str], None] | None = None,
) -> list[Episode]:
    """Every probe on every LASA shape in ``shapes`` and, with ``joint``, on JointReshape, from the
    starts ``demos(label, n)`` (``label``: the shape or ``"JointReshape"``; ``n``: how many references
    the environment has)."""
    import gymnasium as gym

    import rds_gym.envs  # noqa: F401  (registers the environments)
    from rds_gym.envs import task_spec

    out: list[Episode] = []
    jobs: list[tuple[str, dict[str, Any], str]] = [(LASA, {"shape": s}, s) for s in shapes]
    if joint:
        jobs.append((JOINT, {}, "JointReshape"))
    for env_id, kwargs, label in jobs:
        t0 = time.perf_counter()
        env = gym.make(env_id, **kwargs)
        try:
            starts = demos(label, len(task_spec(env).references))
            for demo in starts:
                out.extend(run_group(env, int(demo)))
        finally:
            env.close()
        if progress is not None:
            progress(f"{label}: {len(starts)} start(s) in {time.perf_counter() - t0:.1f} s")
    return out


# -- analysis ------------------------------------------------------------------------------------------
def groups(records: Iterable[Episode]) -> dict[tuple[str, int], list[Episode]]:
    """Episodes by ``(shape, demo)``, in first-seen order."""
    out: dict[tuple[str, int], list[Episode]] = defaultdict(list)
    for r in records:
        out[(str(r["shape"]), int(r["demo"]))].append(r)
    return dict(out)


def margins(group: Sequence[Episode], g: float) -> tuple[float, str]:
    """The tracer's return minus the best other probe's at ``g``, and that probe's name."""
    key = f"return_{gamma_key(g)}"
    trace = [r for r in group if r["probe"] == TRACER]
    others = [r for r in group if r["probe"] != TRACER]
    if len(trace) != 1 or not others:
        raise ValueError(
            f"a group needs one {TRACER!r} episode and others, got {[r['probe'] for r in group]}"
        )
    best = max(others, key=lambda r: r[key])
    return float(trace[0][key] - best[key]), str(best["probe"])


def _ranks(v: np.ndarray) -> np.ndarray:
    """Average ranks (ties share the mean of their ranks), 1-based."""
    order = np.argsort(v, kind="mergesort")
    ranks = np.empty(len(v))
    sv = v[order]
    i = 0
    while i < len(v):
        j = i
        while j + 1 < len(v) and sv[j + 1] == sv[i]:
            j += 1
        ranks[order[i : j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return ranks


def spearman(a: Sequence[float], b: Sequence[float]) -> float:
    """Spearman's rank correlation of ``a`` and ``b`` (average ranks for ties; NaN if either is constant)."""
    x, y = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if x.shape != y.shape or x.ndim != 1 or x.size < 2:
        raise ValueError(
            f"spearman needs two equal-length sequences of >= 2 numbers, got {x.shape}, {y.shape}"
        )
    rx, ry = _ranks(x), _ranks(y)
    rx, ry = rx - rx.mean(), ry - ry.mean()
    den = math.sqrt(float(rx @ rx) * float(ry @ ry))
    return float(rx @ ry / den) if den > 0 else math.nan


def group_spearman(group: Sequence[Episode], g: float, against: str = "sea") -> float:
    """Rank correlation of the return at ``g`` and ``-against`` over a group's probes (``"sea"``: the
    paper's SEA; ``"aligned_area"``: the time-aligned area the reward's area term sums)."""
    return spearman([r[f"return_{gamma_key(g)}"] for r in group], [-r[against] for r in group])


def disagreements(group: Sequence[Episode], g: float) -> list[tuple[Episode, Episode]]:
    """Pairs ``(a, b)`` where the return at ``g`` prefers ``a`` by more than :data:`RETURN_TOL` although
    ``a``'s SEA exceeds ``b``'s by more than :data:`SEA_RTOL` (relative)."""
    key = f"return_{gamma_key(g)}"
    return [
        (a, b)
        for a in group
        for b in group
        if a is not b and a[key] - b[key] > RETURN_TOL and a["sea"] > (1.0 + SEA_RTOL) * b["sea"]
    ]


# -- output --------------------------------------------------------------------------------------------
def _columns() -> list[str]:
    cols = ["task", "shape", "demo", "probe", "steps", "success", "sea", "aligned_area", "final_distance"]
    for g in GAMMAS:
        k = gamma_key(g)
        cols += [f"return_{k}", f"area_{k}", f"bonus_{k}", f"penalty_{k}"]
    return cols


def write_csv(records: Sequence[Episode], path: Path) -> Path:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_columns(), lineterminator="\n")
    w.writeheader()
    for r in records:
        w.writerow({c: (repr(r[c]) if isinstance(r[c], float) else r[c]) for c in _columns()})
    return atomic_write_bytes(path, buf.getvalue().encode())


def read_csv(path: Path) -> list[Episode]:
    """Records written by :func:`write_csv`."""
    out: list[Episode] = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            rec: Episode = dict(row)
            rec["demo"], rec["steps"] = int(row["demo"]), int(row["steps"])
            rec["success"] = row["success"] == "True"
            for c in _columns()[6:]:
                rec[c] = float(row[c])
            out.append(rec)
    return out
