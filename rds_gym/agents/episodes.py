"""The one episode loop and the evaluation protocol's starts, for every agent (DS and learned alike).

:func:`run_episode` runs one deterministic episode of any agent with stable-baselines3's
``predict(obs, state, episode_start, deterministic)`` in an environment (the plain registered one to
evaluate; never a training wrapper) and returns its record (:data:`RECORD_KEYS`). The bench
(:mod:`rds_gym.bench.evaluate`), training's learning curve (:mod:`rds_gym.agents.training`), the
hyper-parameter search (:mod:`rds_gym.agents.search`) and ``rds-gym evaluate`` all call it.

Per episode: success is the environment's own (``info["is_success"]`` at the end); loose success is
ending within :data:`LOOSE_FACTOR` times the goal tolerance of the goal; final distance; time to goal
(the first step within the tolerance); the paper's SEA of the executed path against that start's
reference (``spec.references[demo]``: LASA, the demonstration; JointReshape, the whole motion)
sub-sampled to 100 points (Table I's protocol: path re-sampling), its floor (what a perfect tracing
scores), the floor-free :func:`rds_gym.metrics.shape_error`; and the environment's own end-of-episode
SEA (``env_sea``, the reward's time-aligned area); on request whether it stalled away from the goal
(``stalled``, :func:`rds_gym.metrics.stalled`).

The starts: every agent learns from the first :data:`TRAIN_DEMOS` demonstrations of a task (fewer
if it has fewer; :func:`train_demos`) and is evaluated from all of them, ``"seen"`` (the training
ones) and ``"held-out"`` (:func:`evaluation_starts`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from rds_gym import metrics, validation
from rds_gym.protocol import TRAIN_DEMOS

__all__ = [
    "LOOSE_FACTOR",
    "N_REFERENCE",
    "PATH_POINTS",
    "RECORD_KEYS",
    "TRAIN_DEMOS",
    "evaluate_starts",
    "evaluation_starts",
    "run_episode",
    "summarize",
    "train_demos",
]

LOOSE_FACTOR = 5.0
"""Loose success: the episode ends within ``LOOSE_FACTOR x goal_tolerance`` of the goal (LASA: 5 mm)."""
N_REFERENCE = 100
"""The reference is sub-sampled to this many points for the SEA (Table I's protocol)."""
PATH_POINTS = 120
"""An episode's executed path is kept with at most this many points (for figures)."""
RECORD_KEYS: tuple[str, ...] = (
    "demo", "steps", "return", "success", "success_loose", "final_distance", "time_to_goal", "sea",
    "sea_floor", "shape_error", "env_sea", "stalled", "path",
)  # fmt: skip
"""The keys of :func:`run_episode`'s record."""


def train_demos(spec: Any) -> tuple[int, ...]:
    """:data:`TRAIN_DEMOS` that the task has (JointReshape: ``(0,)``)."""
    n = len(spec.demonstrations)
    return tuple(i for i in TRAIN_DEMOS if i < n)


def evaluation_starts(spec: Any) -> list[tuple[int, str]]:
    """``(demo, split)`` for every reference of the task: ``"seen"`` for :func:`train_demos`, else
    ``"held-out"``."""
    seen = train_demos(spec)
    return [(i, "seen" if i in seen else "held-out") for i in range(len(spec.references))]


def _thin(path: np.ndarray, n: int = PATH_POINTS) -> list[list[float]]:
    idx = np.unique(np.linspace(0, len(path) - 1, min(n, len(path))).round().astype(int))
    return np.asarray(path)[idx].round(3).tolist()


def run_episode(
    env: Any,
    agent: Any,
    demo: int,
    seed: int,
    keep_path: bool = True,
    start: np.ndarray | None = None,
    score_stall: bool = False,
) -> dict[str, Any]:
    """One deterministic episode of ``agent`` from reference ``demo``'s start (or ``start``); returns its
    record.

    Parameters
    ----------
    env : an rds_gym environment (evaluate in the plain registered one).
    agent : anything with SB3's ``predict``; it is called with a batch of one observation.
    demo : the reference index, ``reset(options={"demo": demo})``.
    seed : the reset's seed (start noise, perturbation draws).
    keep_path : include the executed path (thinned to :data:`PATH_POINTS`) in the record.
    start : ``None`` (the reference's own start) or a start position inside the task's position
        bounds, ``reset(options={"start": start})``; the episode is still scored against ``demo``.
    score_stall : record in ``stalled`` whether the motion stalled away from the goal
        (:func:`rds_gym.metrics.stalled` on the full executed path at the control step's times,
        against the reference's mean path speed); ``None`` otherwise.
    """
    from rds_gym.envs import task_spec

    spec = task_spec(env)
    demo = validation.non_negative_int("demo", demo)
    if demo >= len(spec.references):
        raise ValueError(f"demo {demo} out of range: the env has {len(spec.references)} references")
    options: dict[str, Any] = {"demo": demo} if start is None else {"demo": demo, "start": start}
    obs, info = env.reset(seed=validation.non_negative_int("seed", seed), options=options)
    state = None
    first = np.ones(1, dtype=bool)
    ret, steps = 0.0, 0
    dists = [float(info["distance_to_goal"])]
    while True:
        action, state = agent.predict(
            np.asarray(obs)[None], state=state, episode_start=first, deterministic=True
        )
        first = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(np.asarray(action)[0])
        ret += float(reward)
        steps += 1
        dists.append(float(info["distance_to_goal"]))
        if terminated or truncated:
            break
    path = np.asarray(info["path"], dtype=float)
    reference = spec.references[demo]
    ref100 = reference.subsample(min(N_REFERENCE, reference.n_samples))
    d = np.asarray(dists)
    inside = np.nonzero(d <= spec.goal_tolerance)[0]
    record: dict[str, Any] = {
        "demo": demo,
        "steps": steps,
        "return": ret,
        "success": bool(info["is_success"]),
        "success_loose": bool(d[-1] <= LOOSE_FACTOR * spec.goal_tolerance),
        "final_distance": float(d[-1]),
        "time_to_goal": float(inside[0] * spec.control_dt) if inside.size else float("nan"),
        "sea": metrics.swept_error_area(path, ref100),
        "sea_floor": metrics.swept_error_area(reference.pos, ref100),
        "shape_error": metrics.shape_error(path, ref100),
        "env_sea": float(info["sea"]),
    }
    record["stalled"] = _stalled(env, spec, demo, steps) if score_stall else None
    if keep_path:
        record["path"] = _thin(path)
    return record


def _stalled(env: Any, spec: Any, demo: int, steps: int) -> bool:
    path = np.asarray(env.unwrapped.task.score.path[: steps + 1], dtype=float)  # every step
    reference = spec.references[demo]
    times = spec.control_dt * np.arange(len(path))
    speed = metrics.path_speed(reference.pos, reference.t)
    return metrics.stalled(times, path, spec.goal, speed, spec.goal_tolerance)


def evaluate_starts(
    agent: Any, env: Any, starts: Sequence[tuple[int, str]], seed: int = 0, keep_path: bool = False
) -> list[dict[str, Any]]:
    """:func:`run_episode` from each ``(demo, split)`` of ``starts`` (reset seed ``seed + 1000 i``, as the
    bench draws them); each record also carries its ``split``."""
    out = []
    for i, (demo, split) in enumerate(starts):
        rec = run_episode(env, agent, demo, seed + 1000 * i, keep_path=keep_path)
        rec["split"] = split
        out.append(rec)
    return out


def summarize(records: Sequence[dict[str, Any]]) -> dict[str, float]:
    """Means per split, keyed ``train_*`` (seen starts) and ``heldout_*``: success, loose success,
    the environment's SEA (``*_sea``, the reward's area), the path SEA (``*_path_sea``), final
    distance, return."""
    row: dict[str, float] = {}
    for split, key in (("seen", "train"), ("held-out", "heldout")):
        group = [r for r in records if r.get("split") == split]
        if not group:
            continue
        row[f"{key}_success"] = float(np.mean([r["success"] for r in group]))
        row[f"{key}_loose_success"] = float(np.mean([r["success_loose"] for r in group]))
        row[f"{key}_sea"] = float(np.mean([r["env_sea"] for r in group]))
        row[f"{key}_path_sea"] = float(np.mean([r["sea"] for r in group]))
        row[f"{key}_final_distance"] = float(np.mean([r["final_distance"] for r in group]))
        row[f"{key}_return"] = float(np.mean([r["return"] for r in group]))
    return row
