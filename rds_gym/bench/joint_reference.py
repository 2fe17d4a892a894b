"""JointReshape's reference measurements: the success tolerance's hold and the four reference agents.

Used by ``benchmarks/joint_reference.py`` (which prints them) and by the tests that keep
:data:`rds_gym.envs.tasks.joint_reshape.GOAL_TOLERANCE` and the task's ranking honest.
"""

from __future__ import annotations

from typing import Any

import numpy as np

JOINT = "rds_gym/JointReshape-v0"

REFERENCE_AGENTS = ("zero", "base-ds", "Linear+RDS", "tracker")
"""The reference agents scored, floors first, the ceiling last."""


def hold_distances(sigma: float, hold_steps: int, seed: int = 0, demo: int = 6) -> np.ndarray:
    """Distances to the goal (rad) over ``hold_steps`` steps after the reference of ``demo`` has ended,
    the base DS acting with every action perturbed by i.i.d. Gaussian noise of std ``sigma`` (action
    units) and clipped to the action box, from the episode's start on (the noise seeded by ``seed``).
    """
    import gymnasium as gym

    import rds_gym  # noqa: F401  (registers the environments)
    from rds_gym import validation
    from rds_gym.agents.references import base_ds_agent
    from rds_gym.envs import task_spec

    sigma = validation.non_negative("sigma", sigma)
    hold_steps = validation.positive_int("hold_steps", hold_steps)
    rng = np.random.default_rng(seed)
    steps = 300 + hold_steps
    env = gym.make(JOINT, goal_tolerance=1e-9, max_steps=steps, max_episode_steps=steps)
    try:
        agent = base_ds_agent(task_spec(env))
        obs, _ = env.reset(seed=seed, options={"demo": demo})
        n_ref = env.unwrapped.task.score.n_reference_steps  # type: ignore[attr-defined]
        dists, state, first = [], None, np.ones(1, dtype=bool)
        for k in range(n_ref + hold_steps):
            action, state = agent.predict(obs[None], state=state, episode_start=first)
            first = np.zeros(1, dtype=bool)
            noisy = np.clip(action[0] + sigma * rng.standard_normal(action.shape[1]), -1.0, 1.0)
            obs, _, terminated, truncated, info = env.step(noisy.astype(np.float32))
            if k >= n_ref:
                dists.append(info["distance_to_goal"])
            if terminated or truncated:
                raise RuntimeError(f"the hold ended early at step {k} (terminated={terminated})")
    finally:
        env.close()
    return np.asarray(dists)


def hold_quantile(sigma: float, hold_steps: int = 2000, seeds: int = 5, q: float = 0.95) -> float:
    """The ``q`` quantile of :func:`hold_distances` pooled over noise seeds ``0 .. seeds - 1`` (rad)."""
    d = np.concatenate([hold_distances(sigma, hold_steps, seed) for seed in range(int(seeds))])
    return float(np.quantile(d, q))


def reference_agents(spec: Any) -> dict[str, Any]:
    """The four reference agents on ``spec``: zero action, the base DS, Linear+RDS fitted on the
    training demonstrations 0-2 (as the bench fits DS agents) and the tracker of the scored demonstration."""
    from rds_gym.agents.ds_settings import fit_bench_agent
    from rds_gym.agents.references import TrackerAgent, ZeroAgent, base_ds_agent

    return {
        "zero": ZeroAgent(spec),
        "base-ds": base_ds_agent(spec),
        "Linear+RDS": fit_bench_agent(spec, "Linear+RDS"),
        "tracker": TrackerAgent(spec),
    }


def reference_rows(demos: tuple[int, ...] | None = None) -> list[dict[str, Any]]:
    """Clean episodes (records of :func:`rds_gym.bench.evaluate.evaluate_agent`, ``agent`` added) of
    the four reference agents from the starts ``demos`` (default all seven)."""

    import rds_gym  # noqa: F401
    from rds_gym.bench.evaluate import Condition, evaluate_agent
    from rds_gym.envs import task_spec

    spec = task_spec(JOINT)
    rows = []
    for name, agent in reference_agents(spec).items():
        for rec in evaluate_agent(agent, JOINT, None, conditions=(Condition("clean"),), demos=demos):
            rec["agent"] = name
            rows.append(rec)
    return rows
