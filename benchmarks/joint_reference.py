"""JointReshape's reference numbers: the success tolerance's measurement and the four reference scores.

Run from the repository root::

    python benchmarks/joint_reference.py --out results/joint/reference.md

1. **The success tolerance** (``rds_gym.envs.tasks.joint_reshape.GOAL_TOLERANCE``, how it is chosen is
   in that module's notes): the base DS runs demonstration 6's episode to the reference's end
   and then holds the goal for ``--hold-steps`` more steps, every action perturbed by i.i.d. Gaussian
   noise and clipped to the action box, at std 1 (stable-baselines3's default initial exploration)
   and at ``TOLERANCE_NOISE_STD``; the distances to the goal over the hold give the 95th percentile
   (and the share of steps within the tolerance).
2. **The four reference agents' SEA (rad²) and success** on ``rds_gym/JointReshape-v0``, clean starts,
   through :func:`rds_gym.bench.evaluate.evaluate_agent`: zero action, the unreshaped base DS,
   Linear+RDS fitted on the training demonstrations 0-2 (as the bench fits it), and the tracker of the
   scored demonstration; per start (seen 0-2, held-out 3-6) and their means.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

JOINT = "rds_gym/JointReshape-v0"


def hold_distances(sigma: float, hold_steps: int, seed: int = 0, demo: int = 6) -> np.ndarray:
    """Distances to the goal (rad) of the noisy tracker over ``hold_steps`` steps after the reference
    of ``demo`` has ended (see the module notes)."""
    import gymnasium as gym

    import rds_gym  # noqa: F401  (registers the environments)
    from rds_gym.agents.references import base_ds_agent
    from rds_gym.envs import task_spec

    rng = np.random.default_rng(seed)
    steps = 300 + hold_steps
    env = gym.make(
        JOINT, goal_tolerance=1e-9, max_steps=steps, max_episode_steps=steps
    )  # fmt: skip
    try:
        spec = task_spec(env)
        agent = base_ds_agent(spec)
        obs, _ = env.reset(seed=seed, options={"demo": demo})
        n_ref = env.unwrapped.task.score.n_reference_steps
        dists, state, first = [], None, np.ones(1, dtype=bool)
        for k in range(n_ref + hold_steps):
            action, state = agent.predict(obs[None], state=state, episode_start=first)
            action, first = action[0], np.zeros(1, dtype=bool)
            noisy = np.clip(action + sigma * rng.standard_normal(action.shape), -1.0, 1.0)
            obs, _, terminated, truncated, info = env.step(noisy.astype(np.float32))
            if k >= n_ref:
                dists.append(info["distance_to_goal"])
            assert not (terminated or truncated)
    finally:
        env.close()
    return np.asarray(dists)


def reference_rows() -> list[dict]:
    """Every clean episode of the four reference agents (records of ``evaluate_agent``)."""
    import gymnasium as gym

    import rds_gym  # noqa: F401
    from rds_gym.agents.ds_agent import DSAgent
    from rds_gym.agents.references import TrackerAgent, ZeroAgent, base_ds_agent
    from rds_gym.bench.evaluate import Condition, evaluate_agent
    from rds_gym.envs import task_spec

    env = gym.make(JOINT)
    spec = task_spec(env)
    env.close()
    demos = tuple(range(min(3, len(spec.demonstrations))))  # as rds_gym.bench.runner fits DS agents
    agents = {
        "zero": ZeroAgent(spec),
        "base-ds": base_ds_agent(spec),
        "Linear+RDS": DSAgent.from_spec(spec, "Linear+RDS", demos=demos),
        "tracker": TrackerAgent(spec),
    }
    rows = []
    for name, agent in agents.items():
        for rec in evaluate_agent(agent, JOINT, None, conditions=(Condition("clean"),)):
            rec["agent"] = name
            rows.append(rec)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="write the markdown here (default: print only)")
    parser.add_argument("--hold-steps", type=int, default=2000)
    args = parser.parse_args(argv)

    import rds_gym
    from rds_gym.envs.tasks.joint_reshape import GOAL_TOLERANCE, TOLERANCE_NOISE_STD

    t0 = time.perf_counter()
    lines = [
        "# JointReshape-v0: reference numbers",
        "",
        "Written by `python benchmarks/joint_reference.py --out results/joint/reference.md` (rds-gym "
        f"{rds_gym.__version__}).",
        "",
        "## Success tolerance",
        "",
        f"The base DS holding the goal for {args.hold_steps} steps after the reference of start 6 has "
        "ended, every action perturbed by i.i.d. Gaussian noise (clipped to the action box); distance to "
        "the goal (rad):",
        "",
        "| noise std (action units) | median | 95th percentile | rounded up to 0.01 | share within "
        "`GOAL_TOLERANCE` |",
        "|---|---|---|---|---|",
    ]
    for sigma in sorted({1.0, TOLERANCE_NOISE_STD}, reverse=True):
        d = hold_distances(sigma, args.hold_steps)
        q95 = float(np.quantile(d, 0.95))
        lines.append(
            f"| {sigma:.3f} | {np.median(d):.3f} | {q95:.3f} | {math.ceil(q95 * 100 - 1e-9) / 100:.2f} | "
            f"{np.mean(d <= GOAL_TOLERANCE):.1%} |"
        )
    lines += [
        "",
        f"`GOAL_TOLERANCE` = {GOAL_TOLERANCE:g} rad: the row of std {TOLERANCE_NOISE_STD:.3f} (see "
        "`rds_gym.envs.tasks.joint_reshape`).",
        "",
    ]
    rows = reference_rows()
    names = list(dict.fromkeys(r["agent"] for r in rows))
    demos = sorted({r["demo"] for r in rows})
    lines += [
        "## SEA (rad²) and success, clean starts",
        "",
        "| agent | " + " | ".join(f"{i} ({'seen' if i < 3 else 'held-out'})" for i in demos)
        + " | mean seen | mean held-out | mean all | success |",
        "|---" * (len(demos) + 5) + "|",
    ]
    for name in names:
        mine = {r["demo"]: r for r in rows if r["agent"] == name}
        sea = np.array([mine[i]["sea"] for i in demos])
        seen = np.array([mine[i]["split"] == "seen" for i in demos])
        succ = np.mean([mine[i]["success"] for i in demos])
        lines.append(
            f"| {name} | " + " | ".join(f"{v:.4f}" for v in sea)
            + f" | {sea[seen].mean():.4f} | {sea[~seen].mean():.4f} | {sea.mean():.4f} | {succ:.2f} |"
        )
    floor = np.mean([r["sea_floor"] for r in rows if r["agent"] == "zero"])
    lines += [
        "",
        f"SEA of a reference against its own 100-point sub-sample (the metric's floor): {floor:.2e} rad².",
        f"({time.perf_counter() - t0:.0f} s)",
        "",
    ]
    text = "\n".join(lines)
    print(text)
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
