"""Replay an environment's own reference open loop: a smoke test and a picture of each task.

Not an agent: the actions are the reference's finite-difference velocities over each control step,
divided by ``max_speed`` (so they are clipped only where the reference is faster than that).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rds_gym.envs import ENV_IDS, make, task_spec
from rds_gym.envs.tasks import aligned_reference

FRAME_SUFFIXES: tuple[str, ...] = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
"""File suffixes :func:`save_frame` writes (lower or upper case)."""


def check_frame_path(path: str | os.PathLike[str]) -> Path:
    """``path`` as a :class:`~pathlib.Path` if its suffix is one of :data:`FRAME_SUFFIXES`, else
    ``ValueError`` listing them."""
    out = Path(path)
    if out.suffix.lower() not in FRAME_SUFFIXES:
        raise ValueError(
            f"cannot save a frame as {str(out)!r}: unsupported suffix {out.suffix or '(none)'!r}; "
            f"use one of {', '.join(FRAME_SUFFIXES)}"
        )
    return out


def save_frame(path: str | os.PathLike[str], frame: np.ndarray) -> Path:
    """Write an ``(H, W, 3)`` uint8 image to ``path`` atomically (a temporary file in the same directory,
    then a rename: an existing file is replaced whole or not at all). The suffix picks the format
    (:func:`check_frame_path`)."""
    import matplotlib.pyplot as plt

    out = check_frame_path(path)
    img = np.asarray(frame)
    if img.ndim != 3 or img.shape[2] not in (3, 4) or img.dtype != np.uint8:
        raise ValueError(f"frame must be an (H, W, 3) uint8 image, got {img.dtype} {img.shape}")
    fd, tmp = tempfile.mkstemp(prefix=f".{out.name}.", suffix=out.suffix, dir=out.parent or Path("."))
    try:
        with os.fdopen(fd, "wb") as f:
            plt.imsave(f, img, format=out.suffix.lower().lstrip(".").replace("jpg", "jpeg"))
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, out)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return out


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
