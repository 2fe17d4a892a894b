"""Score your own agent under the bench's protocol, on the bench's scale, in one call.

:func:`score_agent` takes any object with stable-baselines3's ``predict`` (an SB3 model, a DS agent,
a script) for one shape, or a mapping ``{shape: agent}``, and runs exactly the episodes a bench job
runs (:func:`rds_gym.bench.evaluate.evaluate_agent` under the skill track's protocol: the clean seen
and held-out starts, the 2-20 mm offsets and the perturbations on the skill track's test shapes). It
runs the two reference agents (:mod:`rds_gym.agents.references`) on the same shapes in the same
process, so the normalised score (0 = the unreshaped base system, 1 = the scripted tracker;
:mod:`rds_gym.bench.aggregate`) is computed on this machine with this code, never read from a file.

An agent whose observation carries the scored demonstration is refused
(:class:`~rds_gym.bench.protocol.InformationError`): the skill track allows the training
demonstrations' reference or time, nothing more (:func:`rds_gym.envs.observed_information`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rds_gym import validation

__all__ = ["ScoreReport", "score_agent"]

LASA = "rds_gym/LasaDraw-v0"


@dataclass
class ScoreReport:
    """What :func:`score_agent` measured: every episode, and one row per split."""

    name: str
    episodes: list[dict[str, Any]] = field(repr=False)
    """Episode rows of the agent and of the reference agents (``agent`` tells them apart)."""
    rows: list[dict[str, Any]]
    """Per split (seen, held-out, offset): the normalised IQM / median / mean with 95 % intervals,
    and the raw median SEA, success and stall rates."""

    def markdown(self) -> str:
        """The rows as a Markdown table."""
        head = "| split | shapes | episodes | IQM | median | SEA median | success | stall rate | observes |"
        lines = [head, "|---|---|---|---|---|---|---|---|---|"]
        for r in self.rows:
            lines.append(
                f"| {r['split']} | {r['shapes']} | {r['episodes']} | {_ci(r, 'iqm')} | {_ci(r, 'median')} "
                f"| {r['sea_median']:.4g} | {r['success']:.2f} | {r['stall_rate']:.2f} | {r['observes']} |"
            )
        return "\n".join(lines)


def _ci(r: dict[str, Any], key: str) -> str:
    return f"{r[key]:.3f} [{r[key + '_low']:.3f}, {r[key + '_high']:.3f}]"


def score_agent(
    agent: Any,
    shape: str | None = None,
    env_id: str = LASA,
    *,
    name: str = "agent",
    quick: bool = False,
    seed: int = 0,
) -> ScoreReport:
    """Evaluate ``agent`` under the skill track's protocol and score it between the reference agents.

    Parameters
    ----------
    agent : an object with ``predict(obs, state, episode_start, deterministic)`` acting on ``shape``,
        or a mapping ``{shape: agent}`` (one agent per shape, as the bench trains them).
    shape : the LASA shape of a single agent (``None`` for JointReshape).
    env_id : the environment (its agents' observations are what the agent declares in
        ``observation_kwargs``; see :data:`rds_gym.envs.OBSERVATION_KWARGS`).
    name : the agent's name in the report.
    quick : 2 offset draws instead of 20 (a smoke test; its numbers are not the bench's).
    seed : the evaluation seed (the bench's is 0).
    """
    from rds_gym.agents.references import make_reference_agent
    from rds_gym.bench import aggregate
    from rds_gym.bench.evaluate import evaluate_agent
    from rds_gym.bench.protocol import check_information
    from rds_gym.envs import ENV_IDS, is_lasa, task_spec
    from rds_gym.protocol import SKILL_PROTOCOL, TRAIN_DEMOS

    validation.choice("environment id", env_id, ENV_IDS)
    agents = dict(agent) if isinstance(agent, Mapping) else {shape: agent}
    if not agents:
        raise ValueError("score_agent needs an agent (or a non-empty {shape: agent} mapping)")
    lasa = is_lasa(env_id)
    for s, a in agents.items():
        if lasa and s is None:
            raise ValueError(f"score_agent on {env_id} needs the agent's shape (shape='Sshape', ...)")
        if not callable(getattr(a, "predict", None)):
            raise TypeError(f"the agent for shape {s!r} has no predict method: {type(a).__name__}")
        check_information(a, SKILL_PROTOCOL.track, TRAIN_DEMOS)  # refuse before any episode runs
    protocol = SKILL_PROTOCOL
    if quick:
        from dataclasses import replace

        protocol = replace(SKILL_PROTOCOL, name="skill-score-quick", draws=2)
    episodes: list[dict[str, Any]] = []
    for s, a in agents.items():
        spec = task_spec(env_id, **({} if s is None else {"shape": s}))
        contenders = {name: a, **{r: make_reference_agent(r, spec) for r in ("base-ds", "tracker")}}
        for label, who in contenders.items():
            for rec in evaluate_agent(who, env_id, s, seed=seed, protocol=protocol):
                rec.pop("path", None)
                episodes.append({**rec, "agent": label, "env_id": env_id, "shape": "-" if s is None else s,
                                 "seed": seed})  # fmt: skip
    return ScoreReport(name, episodes, _rows(episodes, env_id, name, aggregate))


def _rows(episodes: list[dict[str, Any]], env_id: str, name: str, aggregate: Any) -> list[dict[str, Any]]:
    rows = []
    for split in aggregate.SPLITS:
        matrices = aggregate.score_matrices(episodes, env_id, split)
        if name not in matrices:
            continue
        est = aggregate.interval_estimates({name: matrices[name]})[name]
        mine = [e for e in episodes if e["agent"] == name and aggregate.episode_split(e) == split]
        seas = [float(e["sea"]) for e in mine if isinstance(e.get("sea"), (int, float))]
        stalls = [bool(e["stalled"]) for e in mine if e.get("stalled") is not None]
        rows.append({
            "split": split, "shapes": est["shapes"], "episodes": len(mine), **est,
            "sea_median": float(np.median(seas)) if seas else float("nan"),
            "success": float(np.mean([bool(e["success"]) for e in mine])),
            "stall_rate": float(np.mean(stalls)) if stalls else float("nan"),
            "observes": mine[0].get("observes", ""),
        })  # fmt: skip
    return rows
