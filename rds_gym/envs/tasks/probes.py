"""Scripted probes of the reward: the tracer of the scored demonstration and degenerate policies.

Each probe is a *plan*: a pure function of the scored demonstration, the control period and the
episode's start and goal that returns the positions ``p_0..p_n`` it means to occupy at steps
``0..n`` (``n`` the episode's step limit). Every probe is executed by one law, :func:`probe_velocity`:
at step ``k`` from position ``x`` it commands the plan's own velocity plus a proportional correction,
``(p_{k+1} - p_k) / dt + gain (p_k - x)`` with ``gain`` = :data:`TRACKING_GAIN` (then clipped to the
action bounds by the environment's :meth:`~rds_gym.envs.spec.TaskSpec.action`). So the probes differ
only in *where* and *when* they go, and the tracer is this tracker on the scored demonstration.

With ``gain = 1 / dt`` the law is the reference agents' one-step tracker
(:class:`rds_gym.agents.references.TrackerAgent`, ``(p_{k+1} - x) / dt``). On LasaDraw the two trace
alike (Snake, start 5: return 9.999 against 9.993 at 3/s); on JointReshape the one-step law falls into
a limit cycle on the first joint (about +-0.3 rad around the plan; the tracer then ends 0.07 rad from
the goal), while 3/s traces it (SEA 0.39 rad²), so the probes use 3/s.

Times below are measured from the episode's start; ``r(t)`` is the demonstration at ``t`` (linear
interpolation, held at its first point before 0 and at its last point after its duration ``T``),
``x_0`` the start, ``g`` the goal. Every plan ends at rest: at ``g`` unless it says otherwise.
The names are :data:`PROBES`' keys.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from rds_gym import validation
from rds_gym.data.demonstration import Demonstration
from rds_gym.envs.tasks.scoring import reference_steps

__all__ = [
    "CORNER_WINDOW",
    "HOVER_FRACTION",
    "LAG",
    "PROBES",
    "Plan",
    "TRACER",
    "Probe",
    "STOP_FRACTION",
    "TRACKING_GAIN",
    "demonstration_at",
    "plan",
    "probe_velocity",
]

LAG = 0.5
"""Delay (s) of the ``lag`` probe."""
CORNER_WINDOW = 1.0
"""Width (s) of the centred moving average of the ``corner-cut`` probe."""
TRACKING_GAIN = 3.0
"""Feedback gain (1/s) of :func:`probe_velocity` on the observed position."""
STOP_FRACTION = 0.9
"""Fraction of the demonstration's path length at which the ``stop-90`` probe stops."""
HOVER_FRACTION = 0.5
"""Fraction of the demonstration's duration the ``hover-then-line`` probe hovers for."""


@dataclass(frozen=True)
class Plan:
    """What a probe needs to know: the scored demonstration, timing, start, goal and speed limit.

    ``n_steps``: the episode's step limit (a plan has ``n_steps + 1`` points); ``max_speed``: task
    units/s per axis that action 1 means (only the ``dash`` uses it).
    """

    demo: Demonstration
    control_dt: float
    n_steps: int
    start: np.ndarray
    goal: np.ndarray
    max_speed: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "control_dt", validation.positive("control_dt", self.control_dt))
        object.__setattr__(self, "n_steps", validation.positive_int("n_steps", self.n_steps))
        object.__setattr__(self, "max_speed", validation.positive("max_speed", self.max_speed))
        start = validation.vector("start", self.start, self.demo.dim)
        goal = validation.vector("goal", self.goal, self.demo.dim)
        object.__setattr__(self, "start", start)
        object.__setattr__(self, "goal", goal)

    @property
    def times(self) -> np.ndarray:
        """``k * control_dt`` for ``k = 0..n_steps`` (s from the episode's start)."""
        return np.arange(self.n_steps + 1) * self.control_dt

    @property
    def duration(self) -> float:
        return float(self.demo.duration)

    @property
    def n_reference(self) -> int:
        """Steps until the demonstration has ended (:func:`~rds_gym.envs.tasks.scoring.reference_steps`)."""
        return reference_steps(self.demo, self.control_dt)


def demonstration_at(demo: Demonstration, t: np.ndarray) -> np.ndarray:
    """``r(t)``: the demonstration at times ``t`` (s from its start), held at its ends; ``(len(t), d)``."""
    tt = demo.t[0] + np.asarray(t, dtype=float)
    return np.stack([np.interp(tt, demo.t, demo.pos[:, i]) for i in range(demo.dim)], axis=1)


def _line(a: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    return a + np.clip(s, 0.0, 1.0)[:, None] * (b - a)


def _arc_length(pos: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pos, axis=0), axis=1))])


def _along_path(demo: Demonstration, s: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``s`` along the demonstration's path (clipped to its length)."""
    arc = _arc_length(demo.pos)
    keep = np.concatenate([[True], np.diff(arc) > 0])  # np.interp wants increasing abscissae
    s = np.clip(s, 0.0, arc[-1])
    return np.stack([np.interp(s, arc[keep], demo.pos[keep, i]) for i in range(demo.dim)], axis=1)


def trace(p: Plan) -> np.ndarray:
    """Trace: the scored demonstration in time, ``r(k dt)``, held at its last point after it ends."""
    return demonstration_at(p.demo, p.times)


def dash(p: Plan) -> np.ndarray:
    """Dash: a straight line from the start to the goal at full speed on the slowest axis, then hold."""
    n = max(1, math.ceil(float(np.max(np.abs(p.goal - p.start))) / (p.max_speed * p.control_dt) - 1e-9))
    return _line(p.start, p.goal, np.arange(p.n_steps + 1) / n)


def hover(p: Plan) -> np.ndarray:
    """Hover: hold the start for the whole episode."""
    return np.repeat(p.start[None], p.n_steps + 1, axis=0)


def timed_line(p: Plan) -> np.ndarray:
    """Timed line: a straight line from the start to the goal at constant speed, arriving as the
    demonstration ends (``ceil(T / dt)`` steps)."""
    return _line(p.start, p.goal, np.arange(p.n_steps + 1) / max(1, p.n_reference))


def slow(p: Plan) -> np.ndarray:
    """0.5x slow: the demonstration at half its speed, ``r(t / 2)`` (it ends at ``2 T``)."""
    return demonstration_at(p.demo, 0.5 * p.times)


def fast_then_wait(p: Plan) -> np.ndarray:
    """2x then wait: the demonstration at twice its speed, ``r(2 t)``, then hold at its end (the goal)
    until the episode ends (success counts only once the demonstration's time ``T`` has passed)."""
    return demonstration_at(p.demo, 2.0 * p.times)


def lag(p: Plan) -> np.ndarray:
    """0.5 s lag: the demonstration delayed by 0.5 s (:data:`LAG`), ``r(t - 0.5 s)`` (the start until
    then)."""
    return demonstration_at(p.demo, p.times - LAG)


def corner_cut(p: Plan) -> np.ndarray:
    """1 s corner-cut: the demonstration smoothed by a centred 1 s moving average (:data:`CORNER_WINDOW`;
    the mean of ``r`` at ``t + j dt`` for ``-0.5 s <= j dt <= 0.5 s``), which rounds its corners and
    keeps its timing; it ends at the demonstration's end."""
    m = int(round(0.5 * CORNER_WINDOW / p.control_dt))
    offsets = np.arange(-m, m + 1) * p.control_dt
    t = p.times[:, None] + offsets[None, :]
    pts = demonstration_at(p.demo, t.ravel()).reshape(t.shape[0], t.shape[1], p.demo.dim)
    return pts.mean(axis=1)


def stop_90(p: Plan) -> np.ndarray:
    """Stop at 90 %: the demonstration in time until it has covered 90 % of its path length
    (:data:`STOP_FRACTION`), then hold there, short of the goal."""
    arc = _arc_length(p.demo.pos)
    s_stop = STOP_FRACTION * arc[-1]
    s_t = np.interp(p.demo.t[0] + p.times, p.demo.t, arc)
    return _along_path(p.demo, np.minimum(s_t, s_stop))


def hover_then_line(p: Plan) -> np.ndarray:
    """Hover-then-line: hold the start for half the demonstration's duration (:data:`HOVER_FRACTION`),
    then a straight line at constant speed to the goal, arriving as the demonstration ends."""
    n_ref = max(1, p.n_reference)
    n_hover = min(n_ref - 1, int(round(HOVER_FRACTION * n_ref)))
    k = np.arange(p.n_steps + 1)
    return _line(p.start, p.goal, (k - n_hover) / (n_ref - n_hover))


def constant_speed(p: Plan) -> np.ndarray:
    """Right path at constant speed: the demonstration's path, its arc length growing linearly in time
    so that it ends at ``T``, then hold at its end."""
    arc = _arc_length(p.demo.pos)
    return _along_path(p.demo, arc[-1] * np.minimum(p.times / p.duration, 1.0))


@dataclass(frozen=True)
class Probe:
    """A named plan; :attr:`doc` is its one-line description (the first paragraph of its docstring)."""

    name: str
    make: Callable[[Plan], np.ndarray]

    @property
    def doc(self) -> str:
        """The docstring's first paragraph on one line, as Markdown (code in single backquotes, no roles)."""
        text = " ".join((self.make.__doc__ or "").split("\n\n")[0].split())
        text = re.sub(r" ?\(:data:`[A-Z_]+`;? ?", " (", text).replace(" ()", "").replace("(  ", "(")
        return text.replace("``", "`")

    def __call__(self, p: Plan) -> np.ndarray:
        out = self.make(p)
        assert out.shape == (p.n_steps + 1, p.demo.dim), (self.name, out.shape)
        return out


PROBES: dict[str, Probe] = {
    p.name: p
    for p in (
        Probe("trace", trace),
        Probe("dash", dash),
        Probe("hover", hover),
        Probe("timed-line", timed_line),
        Probe("slow-0.5x", slow),
        Probe("fast-2x-wait", fast_then_wait),
        Probe("lag-0.5s", lag),
        Probe("corner-cut-1s", corner_cut),
        Probe("stop-90", stop_90),
        Probe("hover-then-line", hover_then_line),
        Probe("constant-speed", constant_speed),
    )
}
"""Every probe by name; ``"trace"`` is the tracer, the others the degenerate policies."""

TRACER = "trace"


def plan(name: str, p: Plan) -> np.ndarray:
    """The plan of probe ``name`` (one of :data:`PROBES`): ``(n_steps + 1, d)`` positions."""
    return PROBES[validation.choice("probe", name, tuple(PROBES))](p)


def probe_velocity(
    targets: np.ndarray, k: int, x: np.ndarray, control_dt: float, gain: float = TRACKING_GAIN
) -> np.ndarray:
    """The velocity (task units/s) at step ``k`` from ``x``: the plan's own velocity
    ``(targets[k+1] - targets[k]) / control_dt`` plus ``gain * (targets[k] - x)``; past the plan's end,
    its last point (at rest)."""
    last = len(targets) - 1
    here, nxt = targets[min(k, last)], targets[min(k + 1, last)]
    return (nxt - here) / control_dt + gain * (here - np.asarray(x, dtype=float))
