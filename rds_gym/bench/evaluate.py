"""One evaluation protocol for every agent (DS agents and learned PPO alike).

Every agent learned from the first 3 demonstrations of a shape (:data:`rds_gym.protocol.TRAIN_DEMOS`)
and is evaluated from the starts of **all** the env's demonstrations (LASA: 7; seen = the 3 training
ones, held-out = the other 4), under each :data:`CONDITIONS` entry: clean starts, noisy starts, a
push and a hold perturbation. Episodes run in the plain registered environment (never a training
wrapper), with deterministic actions.

Each episode is one run of the code base's one episode loop, :func:`rds_gym.agents.episodes.run_episode`
(success, loose success, final distance, time to goal, the paper's SEA against that start's reference,
its floor, the shape error, the env's own SEA, whether it stalled away from the goal:
:func:`rds_gym.metrics.stalled`, on the full executed path at the control step's times), plus every
metric of the metric table that an episode computes (:data:`rds_gym.bench.metric_table.METRICS`).

On the protocol's offset shapes (:mod:`rds_gym.protocol`) the LASA agents also run from each seen
start offset by 2–20 mm (condition ``offset``, the same draws for every agent; the start goes through
``reset(options={"start": ...})``); the 0 mm row of that condition is the clean seen episodes, not run
twice.

On the new-demonstration track (``protocol.track == "newdemo"``) every episode is run by the agent
handed the demonstration it is scored against, by the agent's own means: ``agent.with_demonstration(demo)``
returns the updated agent (a copy: the agent itself never changes, so one episode's update never reaches
another's). The update depends only on the agent and the demonstration, so it is made once per
demonstration and that copy runs every episode scored against it (clean, perturbed and offset starts);
each episode records the hand-over's ``update_means`` (the agent's ``demonstration_means``),
``update_seconds`` (its wall time) and ``update_env_samples`` (environment steps it took: 0 for every
means implemented). An agent observing reference points observes that demonstration
(:func:`rds_gym.bench.protocol.track_observation_kwargs`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from rds_gym.agents.episodes import run_episode
from rds_gym.bench.metric_table import Episode, compute_metrics
from rds_gym.bench.protocol import check_information, track_observation_kwargs
from rds_gym.protocol import TRAIN_DEMOS, Protocol, offset_starts

__all__ = ["Condition", "CONDITIONS", "HandOver", "env_kwargs", "evaluate_agent", "start_with_offset"]


@dataclass(frozen=True)
class Condition:
    """An evaluation condition: ``clean`` or one of the perturbations the task declares
    (:func:`rds_gym.envs.perturbations`, in the task's own units)."""

    name: str

    def kwargs(self, env_id: str) -> dict[str, Any]:
        """``gymnasium.make`` keyword arguments of this condition for ``env_id``."""
        if self.name == "clean":
            return {}
        from rds_gym.envs import perturbations

        table = perturbations(env_id)
        if self.name not in table:
            raise ValueError(f"{env_id} declares no {self.name!r} perturbation (it has {', '.join(table)})")
        return table[self.name]


CONDITIONS: tuple[Condition, ...] = (
    Condition("clean"),
    Condition("noise"),
    Condition("push"),
    Condition("hold"),
)
"""Clean starts, then the task's perturbations: uniform start noise, a push, the arm held (LasaDraw:
3 mm per axis; 40 mm/s per axis for 0.5 s from 1 s; held for 1 s from 1 s — see the task's
``PERTURBATIONS``)."""


def start_with_offset(spec: Any, demo: int, offset: np.ndarray) -> np.ndarray:
    """Demonstration ``demo``'s start moved by ``offset``, clipped into the task's position bounds: the
    start an offset episode passes to ``reset(options={"start": ...})``."""
    bounds = spec.position_bounds
    return np.clip(spec.starts[demo] + np.asarray(offset, dtype=float), bounds[:, 0], bounds[:, 1])


class HandOver:
    """The agent each episode runs on ``track``: the agent itself, or on the new-demonstration track the
    copy that was handed the episode's demonstration (``agent.with_demonstration``), made once per
    demonstration, with what the hand-over cost (the episode's ``update_*`` fields)."""

    def __init__(self, agent: Any, track: str | None) -> None:
        self.agent = agent
        self.active = track == "newdemo"
        if self.active and not callable(getattr(agent, "with_demonstration", None)):
            raise TypeError(
                f"{type(agent).__name__} has no with_demonstration(demo): the new-demonstration track "
                "hands every agent the demonstration it is scored against by that method"
            )
        self._made: dict[int, tuple[Any, dict[str, Any]]] = {}

    def __call__(self, spec: Any, demo: int) -> tuple[Any, dict[str, Any]]:
        """``(agent, fields)`` for an episode scored against demonstration ``demo`` of ``spec``."""
        if not self.active:
            return self.agent, {}
        if demo not in self._made:
            t0 = time.perf_counter()
            updated = self.agent.with_demonstration(spec.demonstrations[demo])
            seconds = time.perf_counter() - t0
            fields = {
                "update_means": str(getattr(self.agent, "demonstration_means", None)),
                "update_seconds": seconds,
                # a means that steps an environment says how many steps (none implemented does)
                "update_env_samples": int(getattr(updated, "handover_env_samples", 0)),
            }
            self._made[demo] = (updated, fields)
        agent, fields = self._made[demo]
        return agent, dict(fields)


def evaluate_agent(
    agent: Any,
    env_id: str,
    shape: str | None,
    conditions: tuple[Condition, ...] = CONDITIONS,
    demos: tuple[int, ...] | None = None,
    seen: tuple[int, ...] = TRAIN_DEMOS,
    seed: int = 0,
    protocol: Protocol | None = None,
) -> list[dict[str, Any]]:
    """Episodes of ``agent`` from every start (``demos``, default all) under every condition, then,
    given a ``protocol`` (the bench passes its grid's), from the seen starts offset by each of its
    offsets on the LASA shapes it names."""
    import gymnasium as gym

    import rds_gym  # noqa: F401  (registers the environments)
    from rds_gym import validation
    from rds_gym.envs import ENV_IDS, is_lasa, task_spec

    validation.choice("env_id", env_id, ENV_IDS)  # never gym.make an id gymnasium would import from
    rows = []
    if protocol is not None and not protocol.runs_perturbations(shape):
        conditions = tuple(c for c in conditions if c.name == "clean")
    track = None if protocol is None else protocol.track
    observed = check_information(agent, track, seen)
    hand_over = HandOver(agent, track)
    for cond in conditions:
        env = gym.make(env_id, **cond.kwargs(env_id), **env_kwargs(agent, shape, seen, track))
        try:
            spec = task_spec(env)
            n = len(spec.references)
            for i, demo in enumerate(range(n) if demos is None else demos):
                actor, update = hand_over(spec, demo)
                rec = run_episode(env, actor, demo, seed + 1000 * i, score_stall=cond.name != "hold")
                rec.update(compute_metrics(Episode(rec, env, spec, demo, cond.name)))
                rec.update(condition=cond.name, split="seen" if demo in seen else "held-out", **update)
                if cond.name != "clean":
                    rec.pop("path")  # figures draw clean starts only; keeps the records small
                rows.append(rec)
        finally:
            env.close()
    if protocol is not None and is_lasa(env_id) and protocol.runs_offsets(shape):
        assert shape is not None
        rows += _offset_episodes(hand_over, env_id, shape, seen, seed, protocol, rows)
    for rec in rows:
        rec["observes"] = "+".join(observed)
    return rows


def env_kwargs(
    agent: Any, shape: str | None, seen: tuple[int, ...] = TRAIN_DEMOS, track: str | None = None
) -> dict[str, Any]:
    """``gymnasium.make`` arguments of an evaluation environment for ``agent`` on ``shape``.

    A LASA shape's environment is made with ``demos=seen``: the observation's guide (the phase's
    duration, the reference points) is then chosen among the training demonstrations only, whatever
    the start, so no observation carries a held-out demonstration. The agent's own observation
    arguments (:func:`rds_gym.envs.agent_observation_kwargs`) come last: an agent that names other
    ``demos`` says so in what it observes (:func:`rds_gym.bench.protocol.check_information`). On
    ``track`` ``"newdemo"`` an agent observing reference points observes the scored demonstration
    (:func:`rds_gym.bench.protocol.track_observation_kwargs`).
    """
    kwargs: dict[str, Any] = {} if shape is None else {"shape": shape, "demos": list(seen)}
    kwargs.update(track_observation_kwargs(agent, track))
    return kwargs


def _offset_episodes(
    hand_over: HandOver,
    env_id: str,
    shape: str,
    seen: tuple[int, ...],
    seed: int,
    protocol: Protocol,
    clean_rows: list[dict[str, Any]],
) -> list[dict[str, Any]]:
    import gymnasium as gym

    clean = {r["demo"]: r for r in clean_rows if r["condition"] == "clean"}
    from rds_gym.envs import task_spec

    rows = []
    env = gym.make(env_id, **env_kwargs(hand_over.agent, shape, seen, protocol.track))
    try:
        spec = task_spec(env)
        for demo in seen:
            actor, update = hand_over(spec, demo)
            for offset in protocol.offsets_mm:
                if offset == 0 and demo in clean:
                    rec = {k: v for k, v in clean[demo].items() if k != "path"}
                    rows.append({**rec, "condition": "offset", "split": "seen", "offset_mm": 0.0, "draw": 0})
                    continue
                for k, delta in enumerate(offset_starts(shape, demo, offset, protocol.draws)):
                    start = start_with_offset(spec, demo, delta)
                    rec = run_episode(env, actor, demo, seed + 1000 * demo + k, start=start, score_stall=True)
                    rec.update(compute_metrics(Episode(rec, env, spec, demo, "offset")))
                    rec.pop("path")
                    rec.update(condition="offset", split="seen", offset_mm=float(offset), draw=k, **update)
                    rows.append(rec)
    finally:
        env.close()
    return rows
