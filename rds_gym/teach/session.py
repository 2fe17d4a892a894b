"""The teaching protocol: a session of K episodes with the teacher, the learner updating after each,
evaluations without the teacher, and what it all cost.

Starts (fixed before any run; the same for every learner and seed)
    LasaDraw: teaching episodes cycle over :data:`LASA_TEACH_STARTS`, held-out starts (demonstrations
    3 and 4) and seen starts offset by 10 and 20 mm (the bench's offset draws,
    :func:`rds_gym.bench.protocol.offset_starts`); evaluations use other starts,
    :data:`LASA_EVAL_STARTS`: held-out 5 and 6 and seen starts offset by 5, 10 and 20 mm in draws no
    teaching episode uses. JointReshape (no offsets: they are LASA's millimetres): teaching from its
    held-out starts 3 and 4, evaluation from 5, 6 and the seen start 2. An offset episode is scored
    against the seen demonstration, as on the bench.
Session
    The learner is fitted on the training demonstrations (as the bench fits it), evaluated, then runs
    ``episodes`` teaching episodes (:func:`rds_gym.teach.teacher.teach_episode`), updating after each
    on its take-over segments (:meth:`rds_gym.teach.learners.Learner.update`; an episode without a
    take-over updates nothing), and is evaluated again every ``eval_every`` episodes and after the last.
    An RL learner (``sac-demo``) updates on the episode's transitions instead (the teacher's steps and
    its own: it updates after every episode), and its fit's environment steps are recorded
    (``fit_env_samples``; 0 for the learners whose fit steps none).
    An evaluation runs the bench's episode (:func:`rds_gym.bench.evaluate.run_episode`) from every
    evaluation start without the teacher.
Scores
    Each evaluation episode's SEA is normalised as the skill track normalises it
    (:func:`rds_gym.bench.aggregate.normalised`: 0 the unreshaped base system ``base-ds``, 1 the
    ``tracker`` ceiling, their median SEA over the same evaluation starts,
    :func:`rds_gym.bench.aggregate.anchors`). An evaluation's score is the mean over its starts. It is
    **stable** when no start stalls (the bench's stall) or diverges (ends farther than
    :data:`rds_gym.agents.episodes.LOOSE_FACTOR` goal tolerances from the goal, or farther from it than
    it started). The target, stated before any run: :data:`TARGET_SCORE` = 0.9 (within 0.1 of the
    tracker on the normalised scale). *Teacher seconds to target* is the cumulative teacher time at the
    first evaluation that is stable and scores at least the target; a session that never gets there
    has not reached it (reported as such, and as :data:`NOT_REACHED` seconds in the intervals, so a
    median is finite only if most sessions reach it). An update that makes an evaluation unstable
    counts against the learner twice: that evaluation cannot reach the target, and it is counted
    (``unstable_evaluations``).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.teach.teacher import DEFAULT_TEACHER, TeacherSettings, TeachingEpisode, teach_episode

__all__ = [
    "JOINT_EVAL_STARTS",
    "JOINT_TEACH_STARTS",
    "LASA_EVAL_STARTS",
    "LASA_TEACH_STARTS",
    "NOT_REACHED",
    "TARGET_SCORE",
    "SessionPlan",
    "Start",
    "run_session",
    "starts_for",
]

TARGET_SCORE = 0.9
"""The normalised evaluation score a learner must reach (0 base system, 1 tracker): stated before any
run, as the skill track's scale."""

NOT_REACHED = 1.0e6
"""Teacher seconds recorded for a session that never reached the target (far beyond any session's
teacher time, so a median over sessions is finite only if most reach it)."""


@dataclass(frozen=True)
class Start:
    """An episode's start: demonstration ``demo``'s, moved by the bench's offset draw ``draw`` of
    ``offset_mm`` (0: the clean start)."""

    demo: int
    offset_mm: float = 0.0
    draw: int = 0

    @property
    def kind(self) -> str:
        return "offset" if self.offset_mm > 0 else "start"

    def offset(self, shape: str | None) -> np.ndarray | None:
        if self.offset_mm <= 0:
            return None
        from rds_gym.bench.protocol import offset_starts

        assert shape is not None
        return np.asarray(offset_starts(shape, self.demo, self.offset_mm, self.draw + 1)[self.draw])

    def label(self) -> str:
        return f"demo {self.demo}" + (f" +{self.offset_mm:g} mm #{self.draw}" if self.offset_mm > 0 else "")


LASA_TEACH_STARTS: tuple[Start, ...] = (
    Start(3), Start(0, 10.0, 0), Start(4), Start(1, 20.0, 0), Start(1, 10.0, 0), Start(0, 20.0, 0),
)  # fmt: skip
LASA_EVAL_STARTS: tuple[Start, ...] = (
    Start(5), Start(6), Start(2, 5.0, 0), Start(2, 20.0, 0), Start(0, 10.0, 1), Start(1, 5.0, 1),
)  # fmt: skip
JOINT_TEACH_STARTS: tuple[Start, ...] = (Start(3), Start(4))
JOINT_EVAL_STARTS: tuple[Start, ...] = (Start(5), Start(6), Start(2))


def starts_for(env_id: str) -> tuple[tuple[Start, ...], tuple[Start, ...]]:
    """``(teaching starts, evaluation starts)`` of ``env_id``."""
    from rds_gym.envs import is_lasa

    if is_lasa(env_id):
        return LASA_TEACH_STARTS, LASA_EVAL_STARTS
    return JOINT_TEACH_STARTS, JOINT_EVAL_STARTS


@dataclass(frozen=True)
class SessionPlan:
    """A session's length: ``episodes`` (K) teaching episodes, an evaluation every ``eval_every``.

    K = 4 by default: each teaching start of LasaDraw's six once would be K = 6; on the two cores this
    grid shares, four episodes (the two held-out starts and two offset ones) kept it within its time.
    """

    episodes: int = 4
    eval_every: int = 2
    teacher: TeacherSettings = field(default_factory=lambda: DEFAULT_TEACHER)

    def __post_init__(self) -> None:
        validation.positive_int("episodes", self.episodes)
        validation.positive_int("eval_every", self.eval_every)


def _episode_seed(seed: int, index: int) -> int:
    return 100_003 * int(seed) + int(index)


def _diverged(rec: dict[str, Any], start_distance: float, tolerance: float) -> bool:
    from rds_gym.agents.episodes import LOOSE_FACTOR

    final = float(rec["final_distance"])
    return (not math.isfinite(final)) or (final > LOOSE_FACTOR * tolerance and final > start_distance)


def _eval_episodes(
    agent: Any, env_id: str, shape: str | None, starts: Sequence[Start]
) -> list[dict[str, Any]]:
    """The bench's episode from every evaluation start (no teacher), in the agent's own environment."""
    import gymnasium as gym

    from rds_gym.agents.episodes import run_episode
    from rds_gym.bench.evaluate import env_kwargs, start_with_offset
    from rds_gym.envs import task_spec

    env = gym.make(env_id, **env_kwargs(agent, shape))
    out = []
    try:
        spec = task_spec(env)
        for i, s in enumerate(starts):
            offset = s.offset(shape)
            start = None if offset is None else start_with_offset(spec, s.demo, offset)
            rec = run_episode(env, agent, s.demo, 1000 * i, start=start, score_stall=True)
            start = np.asarray(rec["path"][0], dtype=float)
            distance = float(np.linalg.norm(start - spec.goal))
            out.append(
                {
                    "start": s.label(),
                    "demo": s.demo,
                    "offset_mm": s.offset_mm,
                    "draw": s.draw,
                    "sea": float(rec["sea"]),
                    "success": bool(rec["success"]),
                    "stalled": bool(rec["stalled"]),
                    "diverged": _diverged(rec, distance, spec.goal_tolerance),
                    "final_distance": float(rec["final_distance"]),
                    "path": rec["path"],
                }
            )
    finally:
        env.close()
    return out


def anchor_rows(env_id: str, shape: str | None, starts: Sequence[Start]) -> list[dict[str, Any]]:
    """Episode rows of the floor (``base-ds``) and the ceiling (``tracker``) on the evaluation starts,
    in the form :func:`rds_gym.bench.aggregate.anchors` reads."""

    from rds_gym.agents.references import make_reference_agent
    from rds_gym.bench.aggregate import CEILING_AGENT, FLOOR_AGENT
    from rds_gym.envs import task_spec

    kwargs: dict[str, Any] = {} if shape is None else {"shape": shape}
    spec = task_spec(env_id, **kwargs)
    rows = []
    for name in (FLOOR_AGENT, CEILING_AGENT):
        agent = make_reference_agent(name, spec)
        for rec in _eval_episodes(agent, env_id, shape, starts):
            rows.append(
                {"agent": name, "env_id": env_id, "shape": shape or "JointReshape", "split": "teach-eval",
                 "condition": "clean", "sea": rec["sea"], "start": rec["start"]}
            )  # fmt: skip
    return rows


_ANCHORS: dict[tuple[str, str | None, tuple[Start, ...]], tuple[float, float]] = {}
"""Anchors already computed in this process (they depend on the task and the starts only)."""


def _anchors(env_id: str, shape: str | None, starts: Sequence[Start]) -> tuple[float, float]:
    """``(floor, ceiling)``: the median SEA of ``base-ds`` and ``tracker`` over ``starts``."""
    from rds_gym.bench.aggregate import anchors

    cache_key = (env_id, shape, tuple(starts))
    if cache_key in _ANCHORS:
        return _ANCHORS[cache_key]
    table = anchors(anchor_rows(env_id, shape, starts))
    key = (env_id, shape or "JointReshape", "teach-eval")
    if key not in table:
        raise RuntimeError(f"no floor/ceiling anchors for {key}: base-ds and tracker scored the same")
    _ANCHORS[cache_key] = table[key]
    return table[key]


def _evaluation(
    learner: Any, env_id: str, shape: str | None, starts: Sequence[Start], floor: float, ceiling: float
) -> dict[str, Any]:
    from rds_gym.bench.aggregate import normalised

    eps = _eval_episodes(learner.policy(), env_id, shape, starts)
    for e in eps:
        e["score"] = normalised(e["sea"], floor, ceiling) if math.isfinite(e["sea"]) else 0.0
    stable = not any(e["stalled"] or e["diverged"] for e in eps)
    return {
        "score": float(np.mean([e["score"] for e in eps])),
        "success": float(np.mean([e["success"] for e in eps])),
        "stall_rate": float(np.mean([e["stalled"] for e in eps])),
        "diverge_rate": float(np.mean([e["diverged"] for e in eps])),
        "stable": bool(stable),
        "episodes": eps,
    }


def _episode_record(ep: TeachingEpisode, start: Start, update: dict[str, Any]) -> dict[str, Any]:
    from rds_gym.agents.episodes import PATH_POINTS

    idx = np.unique(np.linspace(0, len(ep.path) - 1, min(4 * PATH_POINTS, len(ep.path))).round().astype(int))
    return {
        "start": start.label(),
        "demo": start.demo,
        "offset_mm": start.offset_mm,
        "draw": start.draw,
        "steps": ep.steps,
        "success": ep.success,
        "final_distance": ep.final_distance,
        "teacher_seconds": ep.teacher_seconds,
        "interventions": ep.interventions,
        "take_overs": [
            {"start_step": t.start_step, "end_step": t.end_step, "trigger": t.trigger, "ended_by": t.ended_by}
            for t in ep.take_overs
        ],
        "path": ep.path[idx].round(4).tolist(),
        "teacher": ep.teacher_steps[idx].astype(int).tolist(),
        "update": update,
    }


def run_session(
    learner_name: str,
    env_id: str,
    shape: str | None,
    seed: int,
    plan: SessionPlan = SessionPlan(),
    learner_opts: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """One teaching session (module docstring); returns its record (JSON-ready)."""
    from rds_gym.teach.learners import make_learner

    t_start = time.perf_counter()
    _, eval_starts = starts_for(env_id)
    floor, ceiling = _anchors(env_id, shape, eval_starts)
    learner = make_learner(learner_name, env_id, shape, seed, **(learner_opts or {}))
    try:
        record = _teach(learner, learner_name, env_id, shape, seed, plan, floor, ceiling)
    finally:
        learner.close()
    record["wall_seconds"] = time.perf_counter() - t_start
    return record


def _teach(
    learner: Any,
    learner_name: str,
    env_id: str,
    shape: str | None,
    seed: int,
    plan: SessionPlan,
    floor: float,
    ceiling: float,
) -> dict[str, Any]:
    """The session of a fitted ``learner`` (:func:`run_session`), its record without the wall clock."""
    import gymnasium as gym

    teach_starts, eval_starts = starts_for(env_id)
    fit_seconds = float(getattr(learner, "fit_seconds", 0.0))
    fit_env_samples = int(getattr(learner, "fit_env_samples", 0))
    evaluations = []
    teacher_s = 0.0
    interventions = 0
    update_s = 0.0
    env_samples = 0

    def evaluate(after: int) -> None:
        ev = _evaluation(learner, env_id, shape, eval_starts, floor, ceiling)
        ev.update(
            after_episodes=after, teacher_seconds=teacher_s, interventions=interventions,
            update_seconds=update_s, env_samples=env_samples, dataset_size=learner.dataset_size(),
        )  # fmt: skip
        evaluations.append(ev)

    evaluate(0)
    episodes = []
    env = gym.make(env_id, **learner.env_kwargs())
    try:
        from rds_gym.envs import task_spec

        spec = task_spec(env)
        for e in range(plan.episodes):
            start = teach_starts[e % len(teach_starts)]
            ep = teach_episode(
                env, learner.policy(), start.demo, _episode_seed(seed, e), start.offset(shape), plan.teacher
            )
            teacher_s += ep.teacher_seconds
            interventions += ep.interventions
            try:
                rec = learner.update(ep.segments(spec), ep.pairs(), transitions=ep.transitions)
                update = {**asdict(rec), "error": None}
            except Exception as exc:  # an update that fails changes nothing (all or nothing): recorded
                update = {"error": f"{type(exc).__name__}: {exc}", "seconds": 0.0, "env_samples": 0}
            update_s += float(update["seconds"])
            env_samples += int(update["env_samples"])
            episodes.append(_episode_record(ep, start, update))
            if (e + 1) % plan.eval_every == 0 or e + 1 == plan.episodes:
                evaluate(e + 1)
    finally:
        env.close()
    reached = next(
        (ev["teacher_seconds"] for ev in evaluations if ev["stable"] and ev["score"] >= TARGET_SCORE), None
    )
    return {
        "learner": learner_name,
        "env_id": env_id,
        "shape": shape or "JointReshape",
        "seed": int(seed),
        "plan": {"episodes": plan.episodes, "eval_every": plan.eval_every, "teacher": asdict(plan.teacher)},
        "target_score": TARGET_SCORE,
        "anchors": {"floor": floor, "ceiling": ceiling},
        "fit_seconds": fit_seconds,
        "fit_env_samples": fit_env_samples,
        "teacher_seconds": teacher_s,
        "interventions": interventions,
        "update_seconds": update_s,
        "env_samples": env_samples,
        "update_errors": sum(1 for ep in episodes if ep["update"].get("error")),
        "unstable_evaluations": sum(1 for ev in evaluations[1:] if not ev["stable"]),
        "seconds_to_target": reached,
        "evaluations": evaluations,
        "episodes": episodes,
    }


def record_path(root: Path, env_id: str, shape: str | None, learner: str, seed: int) -> Path:
    """Where a session's record lives: one file per learner × shape × seed (a rerun skips it)."""
    env = env_id.split("/")[-1]
    safe = learner.replace("+", "_")
    return Path(root) / "runs" / env / (shape or "JointReshape") / f"{safe}__seed{int(seed)}.json"


def write_record(path: Path, record: dict[str, Any]) -> Path:
    from rds_gym.persistence import atomic_write_bytes

    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(path, json.dumps(record, default=_json_default).encode())
    return path


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
