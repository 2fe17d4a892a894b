"""Replay an environment's own reference open loop: a smoke test and a picture of each task.

Not an agent: the actions are the reference's finite-difference velocities over each control step,
divided by ``max_speed`` (so they are clipped only where the reference is faster than that).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from rds_gym.envs import ENV_IDS, make, task_spec
from rds_gym.envs.tasks import aligned_reference


@dataclass(frozen=True)
class ReplayResult:
    """One replayed episode: return, length, success, SEA and final distance (task units), last frame."""

    episode_return: float
    steps: int
    is_success: bool
    sea: float
    distance_to_goal: float
    frame: np.ndarray | None


def replay_reference(env: gym.Env | str, seed: int = 0, **make_kwargs: Any) -> ReplayResult:
    """Run one episode whose actions replay the episode's reference; render the last frame if able.

    Parameters
    ----------
    env : an rds_gym environment (wrapped or not), or one of :data:`rds_gym.envs.ENV_IDS`, which is
        made with ``make_kwargs`` (e.g. ``shape="Sshape"``, ``render_mode="rgb_array"``) and closed after.
    seed : the reset seed.

    A foreign environment or id, an unknown shape or robot raise ``ValueError`` naming the valid values.
    """
    if isinstance(env, str):
        made = make(env, **make_kwargs)
        try:
            return replay_reference(made, seed=seed)
        finally:
            made.close()
    if make_kwargs:
        raise TypeError(f"make_kwargs {sorted(make_kwargs)} apply only when env is an id, one of {ENV_IDS}")
    spec = task_spec(env)
    _, info = env.reset(seed=seed)
    ref = aligned_reference(spec.references[info["demo"]], spec.control_dt, spec.max_steps)
    actions = spec.action(np.diff(ref, axis=0) / spec.control_dt)
    total, steps = 0.0, 0
    for a in actions:
        _, reward, terminated, truncated, info = env.step(a)
        total += float(reward)
        steps += 1
        if terminated or truncated:
            break
    frame = env.render() if env.render_mode == "rgb_array" else None
    assert frame is None or isinstance(frame, np.ndarray)
    return ReplayResult(
        episode_return=total,
        steps=steps,
        is_success=bool(info.get("is_success", False)),
        sea=float(info.get("sea", np.nan)),
        distance_to_goal=float(info["distance_to_goal"]),
        frame=frame,
    )
