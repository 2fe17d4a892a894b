"""One evaluation protocol for every agent (DS agents and learned PPO alike).

Every agent learned from the first 3 demonstrations of a shape (:data:`~rds_gym.agents.ds_agent.TRAIN_DEMOS`)
and is evaluated from the starts of **all** the env's demonstrations (LASA: 7; seen = the 3 training
ones, held-out = the other 4), under each :data:`CONDITIONS` entry: clean starts, noisy starts, a
push and a hold perturbation. Episodes run in the plain registered environment (never a training
wrapper), with deterministic actions.

Per episode: success at the env's goal tolerance and at :data:`LOOSE_TOLERANCE_FACTOR` × that
tolerance, final distance, time to goal, the paper's SEA of the executed path against that start's
reference (the env's ``references[i]``: LASA, the demonstration; JointReshape, the whole motion)
sub-sampled to 100 points (Table I's protocol; path re-sampling), its floor (the SEA a perfect
tracing scores: the full reference against its 100-sample version), the floor-free
:func:`rds_gym.metrics.shape_error`, and whether it stalled away from the goal
(:func:`rds_gym.bench.protocol.stalled`).

On the protocol's offset shapes (:mod:`rds_gym.bench.protocol`) the LASA agents also run from each seen
start offset by 2–20 mm (condition ``offset``, the same draws for every agent); the 0 mm row of that
condition is the clean seen episodes, not run twice.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rds_gym import metrics
from rds_gym.bench.protocol import Protocol, offset_starts, stalled

__all__ = ["Condition", "CONDITIONS", "LOOSE_TOLERANCE_FACTOR", "evaluate_agent", "run_episode"]

LOOSE_TOLERANCE_FACTOR = 5.0
"""The looser success radius, in multiples of the env's goal tolerance (LASA: 5 mm)."""

N_REFERENCE = 100
PATH_POINTS = 120
"""Executed paths of clean-start episodes are kept with at most this many points (for figures)."""


@dataclass(frozen=True)
class Condition:
    """An evaluation condition: extra keyword arguments of ``gym.make``, in task units per env kind."""

    name: str
    lasa: dict[str, Any] = field(default_factory=dict)
    joint: dict[str, Any] = field(default_factory=dict)

    def kwargs(self, env_id: str) -> dict[str, Any]:
        return dict(self.joint if "JointReshape" in env_id else self.lasa)


CONDITIONS: tuple[Condition, ...] = (
    Condition("clean"),
    Condition("noise", {"start_noise": 3.0}, {"start_noise": 0.05}),
    Condition(
        "push",
        {"perturbation": {"kind": "push", "start": 1.0, "duration": 0.5, "velocity": (40.0, -40.0)}},
        {"perturbation": {"kind": "push", "start": 0.5, "duration": 0.3, "velocity": (0.8,) * 7}},
    ),
    Condition(
        "hold",
        {"perturbation": {"kind": "hold", "start": 1.0, "duration": 1.0}},
        {"perturbation": {"kind": "hold", "start": 0.5, "duration": 0.5}},
    ),
)
"""Clean starts; uniform start noise (3 mm / 0.05 rad per axis); a 0.5 s push of 40 mm/s per axis at
1 s (0.3 s of 0.8 rad/s per joint at 0.5 s); the arm held for 1 s from 1 s (0.5 s from 0.5 s)."""


def _thin(path: np.ndarray, n: int = PATH_POINTS) -> list[list[float]]:
    idx = np.unique(np.linspace(0, len(path) - 1, min(n, len(path))).round().astype(int))
    return np.asarray(path)[idx].round(3).tolist()


@contextlib.contextmanager
def _start_offset(env: Any, offset: np.ndarray | None) -> Iterator[None]:
    """Resets of ``env`` start at ``starts[i] + offset`` (clipped into the bounds) inside the block.

    The environments take no start position in ``reset``'s options yet; this overrides the task's
    start on the instance and restores it afterwards.
    """
    if offset is None:
        yield
        return
    task = env.unwrapped.task
    original = task.start_state

    def shifted(index: int, noise: float, rng: np.random.Generator) -> np.ndarray:
        p = np.asarray(original(index, noise, rng), dtype=float) + offset
        return np.clip(p, task.bounds[:, 0], task.bounds[:, 1])

    task.start_state = shifted
    try:
        yield
    finally:
        del task.start_state  # back to the class's method


def run_episode(
    env: Any, agent: Any, demo: int, seed: int, offset: np.ndarray | None = None, score_stall: bool = True
) -> dict[str, Any]:
    """One episode of ``agent`` from demonstration ``demo``'s start (plus ``offset``); returns its record."""
    from rds_gym.envs import task_spec

    spec = task_spec(env)
    with _start_offset(env, offset):
        obs, info = env.reset(seed=seed, options={"demo": demo})
    state = None
    start = np.ones(1, dtype=bool)
    ret, steps = 0.0, 0
    dists = [float(info["distance_to_goal"])]
    while True:
        action, state = agent.predict(obs[None], state=state, episode_start=start, deterministic=True)
        start = np.zeros(1, dtype=bool)
        obs, reward, terminated, truncated, info = env.step(action[0])
        ret += float(reward)
        steps += 1
        dists.append(float(info["distance_to_goal"]))
        if terminated or truncated:
            break
    path = np.asarray(info["path"], dtype=float)
    reference = spec.references[demo]
    ref100 = reference.subsample(min(N_REFERENCE, reference.n_samples))
    loose = LOOSE_TOLERANCE_FACTOR * spec.goal_tolerance
    d = np.asarray(dists)
    inside = np.nonzero(d <= spec.goal_tolerance)[0]
    ref_speed = float(np.linalg.norm(np.diff(reference.pos, axis=0), axis=1).sum() / reference.duration)
    stall = stalled(path, spec.goal, spec.control_dt, ref_speed, spec.goal_tolerance) if score_stall else None
    return {
        "demo": int(demo),
        "steps": steps,
        "return": ret,
        "success": bool(info["is_success"]),
        "success_loose": bool(d.min() <= loose and d[-1] <= loose),
        "final_distance": float(d[-1]),
        "time_to_goal": float(inside[0] * spec.control_dt) if inside.size else float("nan"),
        "sea": metrics.swept_error_area(path, ref100),
        "sea_floor": metrics.swept_error_area(reference.pos, ref100),
        "shape_error": metrics.shape_error(path, ref100),
        "stalled": stall,
        "path": _thin(path),
    }


def evaluate_agent(
    agent: Any,
    env_id: str,
    shape: str | None,
    conditions: tuple[Condition, ...] = CONDITIONS,
    demos: tuple[int, ...] | None = None,
    seen: tuple[int, ...] = (0, 1, 2),
    seed: int = 0,
    protocol: Protocol | None = None,
) -> list[dict[str, Any]]:
    """Episodes of ``agent`` from every start (``demos``, default all) under every condition, then,
    given a ``protocol`` (the bench passes its grid's), from the seen starts offset by each of its
    offsets on the LASA shapes it names."""
    import gymnasium as gym

    import rds_gym  # noqa: F401  (registers the environments)
    from rds_gym.envs import task_spec

    rows = []
    for cond in conditions:
        kwargs = cond.kwargs(env_id)
        if shape is not None:
            kwargs["shape"] = shape
        env = gym.make(env_id, **kwargs)
        try:
            n = len(task_spec(env).references)
            for i, demo in enumerate(range(n) if demos is None else demos):
                rec = run_episode(env, agent, demo, seed + 1000 * i, score_stall=cond.name != "hold")
                rec.update(condition=cond.name, split="seen" if demo in seen else "held-out")
                if cond.name != "clean":
                    rec.pop("path")  # figures draw clean starts only; keeps the records small
                rows.append(rec)
        finally:
            env.close()
    if protocol is not None and "LasaDraw" in env_id and protocol.runs_offsets(shape):
        assert shape is not None
        rows += _offset_episodes(agent, env_id, shape, seen, seed, protocol, rows)
    return rows


def _offset_episodes(
    agent: Any,
    env_id: str,
    shape: str,
    seen: tuple[int, ...],
    seed: int,
    protocol: Protocol,
    clean_rows: list[dict[str, Any]],
) -> list[dict[str, Any]]:
    import gymnasium as gym

    clean = {r["demo"]: r for r in clean_rows if r["condition"] == "clean"}
    rows = []
    env = gym.make(env_id, shape=shape)
    try:
        for demo in seen:
            for offset in protocol.offsets_mm:
                if offset == 0 and demo in clean:
                    rec = {k: v for k, v in clean[demo].items() if k != "path"}
                    rows.append({**rec, "condition": "offset", "split": "seen", "offset_mm": 0.0, "draw": 0})
                    continue
                for k, delta in enumerate(offset_starts(shape, demo, offset, protocol.draws)):
                    rec = run_episode(env, agent, demo, seed + 1000 * demo + k, offset=delta)
                    rec.pop("path")
                    rec.update(condition="offset", split="seen", offset_mm=float(offset), draw=k)
                    rows.append(rec)
    finally:
        env.close()
    return rows
