"""Replay an environment's own reference open loop: a smoke test and a picture of each task.

Not an agent: the actions are the reference's finite-difference velocities over each control step,
divided by ``max_speed`` (so they are clipped only where the reference is faster than that).
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from rds_gym.envs.tasks import aligned_reference


@dataclass(frozen=True)
class ReplayResult:
    episode_return: float
    steps: int
    is_success: bool
    sea: float
    distance_to_goal: float
    frame: np.ndarray | None


def replay_reference(env: gym.Env, seed: int = 0) -> ReplayResult:
    """Run one episode whose actions replay ``env.unwrapped.reference``; render the last frame if able."""
    env.reset(seed=seed)
    u = env.unwrapped
    ref = aligned_reference(u.reference, u.control_dt, u.max_steps)
    actions = np.clip(np.diff(ref, axis=0) / u.control_dt / u.max_speed, -1.0, 1.0).astype(np.float32)
    total, info, steps = 0.0, {}, 0
    for a in actions:
        _, reward, terminated, truncated, info = env.step(a)
        total += float(reward)
        steps += 1
        if terminated or truncated:
            break
    frame = env.render() if env.render_mode == "rgb_array" else None
    return ReplayResult(
        episode_return=total,
        steps=steps,
        is_success=bool(info.get("is_success", False)),
        sea=float(info.get("sea", np.nan)),
        distance_to_goal=float(info["distance_to_goal"]),
        frame=frame,
    )
