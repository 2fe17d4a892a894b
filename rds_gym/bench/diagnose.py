"""Why a learned run fails to trace its shape: its policy's actions against the action bounds.

``python -m rds_gym.bench.diagnose RUN_DIR [RUN_DIR ...] [--out FILE.md]`` takes trained agents' directories
(``results/bench/models/<job>``, written by ``rds-gym bench``) and runs one deterministic episode of the
plain environment from each seen start (:data:`~rds_gym.agents.episodes.TRAIN_DEMOS`, reset seed 0, as the
bench's clean condition). Per run (medians over those episodes): the SEA, the final distance, the fraction
of steps whose action sits at a bound (``|a| >= 1 - 1e-3`` on some axis) and, for a PPO-family agent, the
largest per-axis median of the unclipped Gaussian's ``|mean|`` and the smallest per-axis median of its
standard deviation (:meth:`~rds_gym.agents.learned.LearnedAgent.action_distribution`). A mean beyond 1 by
more than about two deviations means nearly every sampled action is clipped to the same bound: the policy
is stuck there.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rds_gym.agents.episodes import TRAIN_DEMOS, run_episode
from rds_gym.envs import agent_observation_kwargs, registered_env_id

AT_BOUND = 1.0 - 1e-3
"""An action component at or beyond this magnitude counts as at the bound."""


class _Recorder:
    """An agent whose ``predict`` also keeps each action and (if it has one) its unclipped Gaussian."""

    def __init__(self, agent: Any) -> None:
        self.agent = agent
        self.actions: list[np.ndarray] = []
        self.means: list[np.ndarray] = []
        self.stds: list[np.ndarray] = []
        self.gaussian = hasattr(agent, "action_distribution")

    def predict(self, observation: np.ndarray, **kwargs: Any) -> tuple[np.ndarray, Any]:
        action, state = self.agent.predict(observation, **kwargs)
        self.actions.append(np.asarray(action, dtype=float).reshape(-1))
        if self.gaussian:
            try:
                mean, std = self.agent.action_distribution(observation)
            except TypeError:  # a squashed (off-policy) policy: actions only
                self.gaussian = False
            else:
                self.means.append(np.asarray(mean, dtype=float).reshape(-1))
                self.stds.append(np.asarray(std, dtype=float).reshape(-1))
        return action, state


def saturation(agent: Any, demos: tuple[int, ...] = TRAIN_DEMOS, seed: int = 0) -> list[dict[str, Any]]:
    """One record per deterministic episode of ``agent`` (an rds_gym agent with ``env_id`` / ``shape``)
    from each of ``demos``' starts: ``demo``, ``sea``, ``success``, ``final_distance``, ``steps``,
    ``at_bound`` (fraction of steps), ``mean_abs`` / ``std`` (per-axis medians over the episode's steps of
    the unclipped Gaussian's ``|mean|`` and deviation; ``None`` without one)."""
    from rds_gym import validation

    env_id = registered_env_id(agent.env_id, f"the agent {validation.short_repr(agent)}")
    env = gym.make(env_id, shape=agent.shape, **agent_observation_kwargs(agent))
    out = []
    try:
        for demo in demos:
            rec = _Recorder(agent)
            ep = run_episode(env, rec, demo, seed, keep_path=False)
            actions = np.array(rec.actions)
            out.append({
                "demo": demo, "sea": float(ep["sea"]), "success": bool(ep["success"]),
                "final_distance": float(ep["final_distance"]), "steps": int(ep["steps"]),
                "at_bound": float(np.mean(np.any(np.abs(actions) >= AT_BOUND, axis=1))),
                "mean_abs": np.median(np.abs(rec.means), axis=0).tolist() if rec.means else None,
                "std": np.median(rec.stds, axis=0).tolist() if rec.stds else None,
            })  # fmt: skip
    finally:
        env.close()
    return out


def table(runs: dict[str, list[dict[str, Any]]]) -> str:
    """A Markdown table, one row per run: medians over its episodes."""
    lines = [
        "| run | episodes | SEA [mm²] | success | final distance [mm] | actions at a bound | "
        "max axis median abs(mean) | min axis median std |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, eps in runs.items():
        med = {k: float(np.median([e[k] for e in eps])) for k in ("sea", "final_distance", "at_bound")}
        gauss = [e for e in eps if e["mean_abs"] is not None]
        mean_abs = f"{np.median([max(e['mean_abs']) for e in gauss]):.2f}" if gauss else "–"
        std = f"{np.median([min(e['std']) for e in gauss]):.3f}" if gauss else "–"
        ok = np.mean([e["success"] for e in eps])
        lines.append(
            f"| {name} | {len(eps)} | {med['sea']:.0f} | {ok:.2f} | {med['final_distance']:.1f} | "
            f"{med['at_bound']:.2f} | {mean_abs} | {std} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    from rds_gym.agents import load_agent

    parser = argparse.ArgumentParser(
        prog="python -m rds_gym.bench.diagnose", description=__doc__.split("\n\n")[0]
    )
    parser.add_argument("runs", nargs="+", type=Path, help="trained agents' directories")
    parser.add_argument("--out", type=Path, help="also write the table to this Markdown file")
    args = parser.parse_args(argv)
    text = table({d.name: saturation(load_agent(d)) for d in args.runs})
    print(text, end="")
    if args.out:
        from rds_gym.persistence import atomic_write_bytes

        command = "python -m rds_gym.bench.diagnose " + " ".join(str(d) for d in args.runs)
        atomic_write_bytes(args.out, f"Written by `{command}`.\n\n{text}".encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
