"""The simulated teacher: it watches the arm, takes over where the arm goes wrong, and what it drives
the arm through is what it teaches.

Intent
    From a demonstration's own start the teacher's intent is that demonstration (its positions, at its
    speed). From an offset start (the bench's offsets, 2-20 mm off a seen start) the intent first
    *joins* the demonstration: a straight line from the actual start to the demonstration's point
    :attr:`TeacherSettings.join_s` seconds in, travelled in those seconds, then the demonstration from
    there on (a person redraws the skill from where the arm is, rejoining the shape soon, not by going
    back to its first point). The episode is scored against the demonstration as the bench scores it.
Taking over
    At every control step the teacher measures how far the arm is from its intent: the distance to the
    nearest intent point within :attr:`TeacherSettings.search_s` after its progress so far (progress
    never goes back and never jumps ahead, so neither a shape that crosses itself nor an arm cutting
    to the goal short-cuts it). It decides to take over when that distance exceeds ``δ``
    (:meth:`TeacherSettings.delta`: mm in LasaDraw, rad in JointReshape) or the arm stalls (the
    bench's stall, :func:`rds_gym.metrics.stalled`, on the last :data:`~rds_gym.metrics.STALL_SECONDS`
    of learner control), and acts :attr:`TeacherSettings.reaction_s` later (the arm goes on under the
    learner meanwhile). An arm at the goal (within the task's goal tolerance) is never taken over:
    there is nothing left to correct, and it is where a take-over hands back.
Driving back
    In control, it commands the velocity along its intent at the demonstration's local speed, aimed at
    the intent point :attr:`TeacherSettings.lookahead_s` of travel ahead of the nearest one (so it
    first closes the gap, then follows), plus hand noise (Gaussian, per axis, a fraction of that
    speed: :attr:`TeacherSettings.noise_fraction`), drawn from a generator seeded by the episode's seed
    only: the teacher is deterministic given it. It hands back once the arm has stayed within ``δ/2``
    for :attr:`TeacherSettings.settle_s` or is at the goal (within the task's goal tolerance), or when
    the episode ends.
What it teaches
    Each take-over's *segment*: the path of the teacher's hand from the arm's position at the take-over
    to the hand-back, at the control period (the hand moves by the velocity it commands, the arm's
    set-point; the arm follows it within its controller's lag), as a :class:`~rds_gym.data.Demonstration`
    (:func:`rds_gym.teach.correction.correction_from_path`, time stamps from the take-over's time in
    the episode), with the observations the arm saw and the teacher's actions (HG-DAgger's pairs).
    Teacher seconds are the control steps it was in control times the control period. Not the arm's
    measured positions: their finite differences carry the arm's lag (near rest for the first steps of
    a take-over from a start at rest), and a point taught with velocity near 0 away from the goal is an
    equilibrium RDS learns (a stall); what a teacher means is the velocity it commands.
What an RL learner takes
    Every step of the episode as a transition (:class:`Transitions`, :attr:`TeachingEpisode.transitions`:
    the observation, the executed action, the reward, the next observation, whether the episode
    terminated or was truncated there, and who drove the step), the raw observations of the episode's
    environment: the teacher's steps are demonstration data, the learner's own are its online data.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rds_gym import metrics, validation
from rds_gym.data import Demonstration
from rds_gym.teach.correction import correction_from_path

__all__ = [
    "DEFAULT_TEACHER",
    "Intent",
    "TakeOver",
    "TeacherSettings",
    "TeachingEpisode",
    "Transitions",
    "teach_episode",
]


@dataclass(frozen=True)
class TeacherSettings:
    """The simulated teacher's settings, each with its reason.

    delta_mm : ``δ`` in LasaDraw, 5 mm. LASA's 7 demonstrations of a shape lie within a few mm of each
        other over most of their length (people repeat a shape that closely), so 5 mm off the intent is
        a deviation a person sees as wrong and not as another way of drawing it. Swept on the tuning
        shapes (3, 5, 10 mm; ``rds-gym teach --tune``).
    delta_rad : ``δ`` in JointReshape, 0.05 rad (2.9°) over the 7 joints: the demonstrated line moves
        each joint by 20° (0.35 rad); 0.05 is to that what 5 mm is to a LASA shape's ~40 mm strokes.
        JointReshape has no tuning shapes, so it is stated, not swept.
    reaction_s : 0.2 s, a person's simple reaction time (about 200-250 ms), 8 control steps.
    settle_s : 0.5 s within ``δ/2`` before handing back (the issue's rule): back on the intent, not
        merely crossing it.
    lookahead_s : 0.25 s of travel along the intent ahead of the nearest point, the point the hand
        aims at: far enough to move along the shape rather than only towards it, near enough to rejoin
        within a fraction of a second (10 control steps).
    noise_fraction : 0.1: the hand's velocity noise per axis, as a fraction of the local speed (a
        person does not trace at a constant speed; a tenth is a steady hand).
    join_s : 0.5 s: from an offset start, the intent joins the demonstration at its point 0.5 s in.
    min_speed_fraction : 0.2: near its end a demonstration slows to rest; the hand keeps at least a
        fifth of the demonstration's mean speed so that it reaches the goal.
    search_s : 1 s: the teacher's progress along its intent advances to the nearest point within the
        next second of it (never back): an arm cutting straight to the goal has left the intent, it has
        not finished it.
    """

    delta_mm: float = 5.0
    delta_rad: float = 0.05
    reaction_s: float = 0.2
    settle_s: float = 0.5
    lookahead_s: float = 0.25
    noise_fraction: float = 0.1
    join_s: float = 0.5
    min_speed_fraction: float = 0.2
    search_s: float = 1.0

    def __post_init__(self) -> None:
        for name in (
            "delta_mm",
            "delta_rad",
            "settle_s",
            "lookahead_s",
            "join_s",
            "min_speed_fraction",
            "search_s",
        ):
            validation.positive(name, getattr(self, name))
        for name in ("reaction_s", "noise_fraction"):
            validation.non_negative(name, getattr(self, name))

    def delta(self, units: str) -> float:
        """``δ`` in the task's ``units`` (``"mm"`` or ``"rad"``)."""
        table = {"mm": self.delta_mm, "rad": self.delta_rad}
        return table[validation.choice("units", units, tuple(table))]


DEFAULT_TEACHER = TeacherSettings()


@dataclass(frozen=True)
class Intent:
    """The path the teacher means: dense positions ``(n, d)``, their arc length and local speed."""

    pos: np.ndarray
    speed: np.ndarray
    arc: np.ndarray
    mean_speed: float

    @classmethod
    def from_positions(cls, pos: np.ndarray, t: np.ndarray, dt: float) -> Intent:
        """The path through ``pos`` at times ``t``, re-sampled every ``dt`` (linear interpolation)."""
        t = np.asarray(t, dtype=float) - float(t[0])
        grid = np.arange(0.0, t[-1] + 1e-12, dt)
        dense = np.stack([np.interp(grid, t, pos[:, i]) for i in range(pos.shape[1])], axis=1)
        step = np.linalg.norm(np.diff(dense, axis=0), axis=1)
        speed = np.append(step, step[-1] if step.size else 0.0) / dt
        arc = np.concatenate([[0.0], np.cumsum(step)])
        duration = max(float(grid[-1]), dt)
        return cls(dense, speed, arc, float(arc[-1] / duration))

    @classmethod
    def from_demonstration(cls, demo: Demonstration, dt: float) -> Intent:
        return cls.from_positions(np.asarray(demo.pos), np.asarray(demo.t), dt)

    @classmethod
    def joining(cls, start: np.ndarray, demo: Demonstration, join_s: float, dt: float) -> Intent:
        """From ``start``, a straight line reaching ``demo``'s point ``join_s`` in after ``join_s``,
        then ``demo`` from there."""
        t = np.asarray(demo.t, dtype=float) - float(demo.t[0])
        join_s = min(float(join_s), float(t[-1]))
        k = int(np.searchsorted(t, join_s))
        joint = np.array([np.interp(join_s, t, demo.pos[:, i]) for i in range(demo.dim)])
        pos = np.concatenate([np.asarray(start, dtype=float)[None], joint[None], demo.pos[k:]])
        times = np.concatenate([[0.0, join_s], t[k:]])
        keep = np.concatenate([[True], np.diff(times) > 1e-9])
        return cls.from_positions(pos[keep], times[keep], dt)

    def nearest(self, x: np.ndarray, progress: int, window: int) -> tuple[float, int]:
        """Distance from ``x`` to the nearest intent point among indices ``progress`` to
        ``progress + window``, and its index."""
        d = np.linalg.norm(self.pos[progress : progress + window + 1] - x, axis=1)
        j = int(np.argmin(d))
        return float(d[j]), progress + j

    def ahead(self, index: int, distance: float) -> np.ndarray:
        """The intent point ``distance`` of arc length after point ``index`` (its end at most)."""
        j = int(np.searchsorted(self.arc, self.arc[index] + distance))
        return self.pos[min(j, len(self.pos) - 1)]


@dataclass
class TakeOver:
    """One intervention: when, what the arm was driven through, the HG-DAgger pairs."""

    start_step: int
    trigger: str
    """``"strayed"`` (farther than ``δ``) or ``"stalled"``."""
    positions: list[np.ndarray] = field(default_factory=list)
    observations: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    end_step: int = -1
    ended_by: str = ""
    """``"settled"``, ``"goal"`` or ``"episode end"``."""

    @property
    def steps(self) -> int:
        return len(self.actions)


@dataclass(frozen=True)
class Transitions:
    """An episode's steps as an RL learner stores them: row ``k`` is step ``k``.

    Attributes
    ----------
    obs : ``(n, n_obs)`` the raw observation the step was taken from.
    actions : ``(n, dim)`` the executed action (the teacher's while it drove, else the learner's),
        clipped into the action space ``[-1, 1]`` as the environment applies it.
    rewards : ``(n,)`` the environment's reward.
    next_obs : ``(n, n_obs)`` the raw observation after the step (the final one, not a reset's).
    terminated, truncated : ``(n,)`` booleans: the episode ended in a terminal state (no bootstrap) /
        was cut by its time limit (bootstrap from ``next_obs``).
    teacher : ``(n,)`` booleans: the teacher drove the step.
    """

    obs: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    next_obs: np.ndarray
    terminated: np.ndarray
    truncated: np.ndarray
    teacher: np.ndarray

    def __post_init__(self) -> None:
        obs = validation.finite_array("transitions.obs", self.obs, ndim=2)
        n = obs.shape[0]
        nxt = validation.finite_array("transitions.next_obs", self.next_obs, ndim=2)
        actions = validation.finite_array("transitions.actions", self.actions, ndim=2)
        rewards = validation.finite_array("transitions.rewards", self.rewards, ndim=1)
        if nxt.shape != obs.shape or actions.shape[0] != n or rewards.shape != (n,):
            raise ValueError(
                f"transitions must have one row per step: obs {obs.shape}, next_obs {nxt.shape}, actions "
                f"{actions.shape}, rewards {rewards.shape}"
            )
        flags = {}
        for name in ("terminated", "truncated", "teacher"):
            arr = np.asarray(getattr(self, name))
            if arr.shape != (n,) or arr.dtype.kind not in "bi":
                raise ValueError(
                    f"transitions.{name} must be {n} booleans, got shape {arr.shape} {arr.dtype}"
                )
            flags[name] = arr.astype(bool)
        object.__setattr__(self, "obs", obs.astype(np.float32))
        object.__setattr__(self, "next_obs", nxt.astype(np.float32))
        object.__setattr__(self, "actions", np.clip(actions, -1.0, 1.0).astype(np.float32))
        object.__setattr__(self, "rewards", rewards.astype(np.float32))
        for name, arr in flags.items():
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return int(self.obs.shape[0])

    @property
    def n_teacher(self) -> int:
        """Steps the teacher drove."""
        return int(self.teacher.sum())


@dataclass
class TeachingEpisode:
    """One episode with the teacher watching: its record and its take-overs."""

    demo: int
    offset: np.ndarray | None
    steps: int
    success: bool
    final_distance: float
    path: np.ndarray
    teacher_steps: np.ndarray
    """``(steps + 1,)`` booleans: whether the teacher drove the step leading to each path point."""
    distance: np.ndarray
    """``(steps + 1,)``: each path point's distance to the intent, as the teacher measured it."""
    take_overs: list[TakeOver]
    control_dt: float
    transitions: Transitions | None = None
    """Every step of the episode (:class:`Transitions`), for a learner that learns from them."""

    @property
    def teacher_seconds(self) -> float:
        return float(sum(t.steps for t in self.take_overs) * self.control_dt)

    @property
    def interventions(self) -> int:
        return len(self.take_overs)

    def segments(self, spec: Any) -> list[Demonstration]:
        """Each take-over's segment as a correction (take-overs of fewer than 2 points are dropped)."""
        out = []
        for t in self.take_overs:
            if len(t.positions) >= 2:
                out.append(
                    correction_from_path(
                        np.stack(t.positions), self.control_dt, spec, t0=t.start_step * self.control_dt
                    )
                )
        return out

    def pairs(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per segment (as :meth:`segments`), the observations the arm saw and the teacher's actions."""
        return [
            (np.stack(t.observations).astype(np.float32), np.stack(t.actions).astype(np.float32))
            for t in self.take_overs
            if len(t.positions) >= 2
        ]


def intent_for(
    spec: Any, demo: int, start: np.ndarray, offset: np.ndarray | None, settings: TeacherSettings
) -> Intent:
    """The teacher's intent for an episode scored against ``demo`` that starts at ``start``."""
    reference = spec.references[demo]
    dt = float(spec.control_dt)
    if offset is None or not np.any(offset):
        return Intent.from_demonstration(reference, dt)
    return Intent.joining(start, reference, settings.join_s, dt)


def teach_episode(
    env: Any,
    agent: Any,
    demo: int,
    seed: int,
    offset: np.ndarray | None = None,
    settings: TeacherSettings = DEFAULT_TEACHER,
    on_step: Callable[[int, np.ndarray, bool], None] | None = None,
) -> TeachingEpisode:
    """One episode of ``agent`` from demonstration ``demo``'s start (plus ``offset``) with the teacher
    watching and taking over (module docstring). ``seed`` seeds the reset and the hand noise.

    The agent is asked for its action at every step, also while the teacher drives (its own state,
    e.g. RDS's clock, goes on as in any episode); the teacher's action replaces it then.
    ``on_step(k, x, teacher_in_control)`` is called after every step (figures, tests). Every step is
    recorded in the episode's :attr:`TeachingEpisode.transitions` (an RL learner's data).
    """
    from rds_gym.bench.evaluate import start_with_offset
    from rds_gym.envs import task_spec

    spec = task_spec(env)
    seed = validation.non_negative_int("seed", seed)
    dt = float(spec.control_dt)
    delta = settings.delta(spec.units)
    reaction = int(round(settings.reaction_s / dt))
    settle = max(1, int(round(settings.settle_s / dt)))
    window = int(round(metrics.STALL_SECONDS / dt))
    reference = spec.references[demo]
    ref_speed = metrics.path_speed(reference.pos, reference.t)  # the bench stall's reference speed
    bounds = np.asarray(spec.position_bounds, dtype=float)
    rng = np.random.default_rng([seed, 7919])  # the hand's noise: the episode's seed only
    options: dict[str, Any] = {"demo": int(demo)}
    if offset is not None:
        options["start"] = start_with_offset(spec, demo, offset)
    obs, info = env.reset(seed=seed, options=options)
    x = spec.position(obs)
    intent = intent_for(spec, demo, x, offset, settings)
    min_speed = settings.min_speed_fraction * intent.mean_speed
    search = max(1, int(round(settings.search_s / dt)))  # intent points are dt apart
    progress = 0
    state = None
    first = np.ones(1, dtype=bool)
    path = [x]
    driven = [False]
    distances: list[float] = []
    take_overs: list[TakeOver] = []
    current: TakeOver | None = None
    decided_at: int | None = None
    trigger = ""
    learner_since = 0  # first path index of the current stretch of learner control
    close = 0
    k = 0
    terminated = truncated = False
    steps: dict[str, list[Any]] = {k: [] for k in ("obs", "actions", "rewards", "next_obs", "term", "trunc")}
    while True:
        learner_action, state = agent.predict(
            np.asarray(obs)[None], state=state, episode_start=first, deterministic=True
        )
        first = np.zeros(1, dtype=bool)
        dist, j = intent.nearest(x, progress, search)
        progress = j
        distances.append(dist)
        at_goal = float(np.linalg.norm(x - spec.goal)) <= spec.goal_tolerance
        if current is None and decided_at is None and not at_goal:  # at the goal there is nothing to correct
            stalled = False
            if k - learner_since >= window:
                seg = np.asarray(path[k - window : k + 1])
                stalled = metrics.stalled(
                    dt * np.arange(len(seg)), seg, spec.goal, ref_speed, spec.goal_tolerance
                )
            if dist > delta or stalled:
                decided_at, trigger = k, ("strayed" if dist > delta else "stalled")
        if current is None and decided_at is not None and k - decided_at >= reaction:
            current = TakeOver(start_step=k, trigger=trigger, positions=[x.copy()])
            decided_at, close = None, 0
        if current is not None:
            speed = max(float(intent.speed[j]), min_speed)
            target = intent.ahead(j, speed * settings.lookahead_s)
            gap = target - x
            norm = float(np.linalg.norm(gap))
            v = gap / dt if norm <= speed * dt else speed * gap / norm
            v = v + settings.noise_fraction * speed * rng.standard_normal(spec.dim)
            action = spec.action(v)
            current.observations.append(np.asarray(obs, dtype=float).copy())
            current.actions.append(np.asarray(action, dtype=float).copy())
        else:
            action = np.asarray(learner_action)[0]
        steps["obs"].append(np.asarray(obs, dtype=np.float32).copy())
        steps["actions"].append(np.asarray(action, dtype=np.float32).copy())
        obs, reward, terminated, truncated, info = env.step(action)
        for key, value in (
            ("rewards", reward),
            ("next_obs", obs),
            ("term", terminated),
            ("trunc", truncated),
        ):
            steps[key].append(np.asarray(value).copy())
        k += 1
        x = spec.position(obs)
        path.append(x)
        driven.append(current is not None)
        if on_step is not None:
            on_step(k, x, current is not None)
        if current is not None:
            hand = current.positions[-1] + float(spec.max_speed) * np.asarray(action, dtype=float) * dt
            current.positions.append(np.clip(hand, bounds[:, 0], bounds[:, 1]))
            d_now, j_now = intent.nearest(x, progress, search)
            progress = j_now
            close = close + 1 if d_now <= delta / 2 else 0
            at_goal = float(np.linalg.norm(x - spec.goal)) <= spec.goal_tolerance  # x after the step
            ended = "settled" if close >= settle else "goal" if at_goal else ""
            if terminated or truncated:
                ended = ended or "episode end"
            if ended:
                current.end_step, current.ended_by = k, ended
                take_overs.append(current)
                current = None
                learner_since = k
        if terminated or truncated:
            break
    distances.append(intent.nearest(x, progress, search)[0])
    return TeachingEpisode(
        demo=int(demo),
        offset=None if offset is None else np.asarray(offset, dtype=float),
        steps=k,
        success=bool(info.get("is_success", False)),
        final_distance=float(np.linalg.norm(x - spec.goal)),
        path=np.asarray(path),
        teacher_steps=np.asarray(driven),
        distance=np.asarray(distances),
        take_overs=take_overs,
        control_dt=dt,
        transitions=Transitions(
            obs=np.stack(steps["obs"]),
            actions=np.stack(steps["actions"]),
            rewards=np.asarray(steps["rewards"], dtype=float),
            next_obs=np.stack(steps["next_obs"]),
            terminated=np.asarray(steps["term"], dtype=bool),
            truncated=np.asarray(steps["trunc"], dtype=bool),
            teacher=np.asarray(driven[1:], dtype=bool),
        ),
    )
