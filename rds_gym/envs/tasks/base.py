"""What a task is: a point-to-point motion scored against a reference, in the task's own units.

:class:`ReferenceTask` holds the data an episode needs and does the per-episode bookkeeping every task
shares (choosing the reference, the start state, the observation ``[x, xdot, phase]``, the reward through
:class:`~rds_gym.envs.tasks.scoring.ReferenceScore`, termination at the goal once the reference has
ended). A concrete task only builds its data (goal, demonstrations, references, starts, bounds) and
says how it is commanded (:meth:`~ReferenceTask.make_controller`) and seen
(:meth:`~ReferenceTask.camera`). It knows nothing about PyBullet beyond those two hooks.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces

from rds_gym import validation
from rds_gym.data.demonstration import Demonstration
from rds_gym.envs.frame import TaskFrame
from rds_gym.envs.tasks.observation import ObservationLayout
from rds_gym.envs.tasks.scoring import ReferenceScore, RewardConfig, aligned_reference

MAX_REFERENCE_OFFSET = 1000
"""Largest look-ahead (steps) of a reference point in the observation."""

REFERENCE_SOURCES: tuple[str, ...] = ("training", "scored")
"""Where the observation's reference (its points ahead and the phase's duration) comes from:

``"training"`` (the default; the benchmark's *skill* track)
    the **guide**: the training demonstration (one of ``train_indices``) whose start is nearest the
    episode's reached start position, time-aligned from the episode's start. An agent never observes
    the demonstration an episode is scored against unless it is one it trained on; at a held-out or
    offset start it sees the training demonstration nearest that start.
``"scored"`` (the *new demonstration* track)
    the very demonstration the episode is scored against, handed to the agent through its observation.
"""


class ReferenceTask:
    """Goal, demonstrations and references of one task, and the bookkeeping of its episodes.

    Parameters
    ----------
    goal : ``(d,)`` goal (task units).
    demonstrations : what an agent learns from (task units).
    references : what an episode is scored against; the reset option ``{"demo": i}`` picks ``i``.
    starts : ``(len(references), d)``: where an episode with reference ``i`` starts (before noise).
    train_indices : the indices a reset draws from (seeded) when no index is fixed.
    default_index : index every episode uses unless a reset option says otherwise; ``None`` draws one.
    reward : the reward weights and the goal tolerance.
    bounds : ``(d, 2)`` box of positions (set-point clamp, observation bounds, start clip); may be
        set later, by :meth:`attach`, for a task whose box is the arm's joint limits.
    """

    name: ClassVar[str]
    """Task name in :class:`~rds_gym.envs.spec.TaskSpec` (``"lasa_draw"``, ``"joint_reshape"``)."""
    units: ClassVar[str]
    """Unit of positions (``"mm"``, ``"rad"``); velocities are this per second."""
    DEFAULT_MAX_STEPS: ClassVar[int]
    """The environment's default time limit (control steps): its one source."""
    DEFAULT_MAX_SPEED: ClassVar[float]
    """Default task units/s that action 1.0 means."""
    reset_options: ClassVar[tuple[str, ...]] = ("demo", "start")
    """Keys ``reset(options=...)`` accepts: ``"demo"`` (the reference index, :meth:`choose`) and
    ``"start"`` (a start position in place of the reference's, :meth:`check_start`)."""
    render_goal: ClassVar[bool] = False
    """Whether pictures mark the goal."""
    PERTURBATIONS: ClassVar[Mapping[str, Mapping[str, Any]]]
    """The task's evaluation perturbations, in its units: ``gymnasium.make`` keyword arguments per
    condition name (``"noise"``, ``"push"``, ``"hold"``); every task declares its own scales."""
    shape: str | None = None
    frame: TaskFrame | None = None
    ds_gain: float | None = None

    def __init__(
        self,
        goal: np.ndarray,
        demonstrations: Sequence[Demonstration],
        references: Sequence[Demonstration],
        starts: np.ndarray,
        train_indices: Sequence[int],
        default_index: int | None,
        reward: RewardConfig,
        bounds: np.ndarray | None = None,
    ) -> None:
        self.goal = np.asarray(goal, dtype=float)
        self.dim = self.goal.size
        self.demonstrations = tuple(demonstrations)
        self.references = tuple(references)
        self.starts = np.asarray(starts, dtype=float)
        self.train_indices = tuple(train_indices)
        self.reward = reward
        self.bounds = None if bounds is None else np.asarray(bounds, dtype=float)
        self.default_index = None if default_index is None else self.check_index(default_index, "demo")
        self.index = self.train_indices[0] if self.default_index is None else self.default_index
        self.reference = self.references[self.index]
        """The reference of the current episode (before the first reset: of the default index)."""
        self._duration = self.reference.duration
        self.score = ReferenceScore(self.goal, reward)
        self._low = self._high = np.zeros(2 * self.dim + 1)
        self._low_list: list[float] = []
        self._high_list: list[float] = []
        self.reference_offsets: tuple[int, ...] = ()
        self.layout = ObservationLayout(self.dim)
        """The observation layout (:class:`~rds_gym.envs.tasks.observation.ObservationLayout`): the one
        place that says where each part of an observation sits and how it is built."""
        self.reference_source = REFERENCE_SOURCES[0]
        self.guide = self.index
        """Index of the demonstration the current episode's observation follows (see
        :data:`REFERENCE_SOURCES`)."""
        self._ahead = np.zeros((1, self.dim))
        """Look-ahead offsets (steps) of the reference points added to the observation (see
        :meth:`observe_reference`); empty: the plain ``[x, xdot, phase]`` observation."""

    # -- hooks for a concrete task -----------------------------------------------------------------
    def base_position(self, model: Any) -> tuple[float, float, float]:
        """World position of the arm's base for this task (``model``: the arm's ArmModel)."""
        return (0.0, 0.0, 0.0)

    def attach(self, arm: Any) -> None:
        """Called once the arm is loaded: a task whose bounds are the arm's joint limits takes them here."""

    def make_controller(self, arm: Any, max_speed: float, control_dt: float, perturbation: Any) -> Any:
        """The :class:`~rds_gym.envs.controllers.VelocityController` driving ``arm`` in this task's space."""
        raise NotImplementedError

    def camera(self, width: int, height: int) -> Any:
        """The :class:`~rds_gym.envs.render.Camera` of ``rgb_array`` pictures."""
        raise NotImplementedError

    def build_scene(self, sim: Any) -> None:
        """Add purely visual bodies to a rendered scene (no effect on the physics)."""

    # -- episodes ----------------------------------------------------------------------------------
    def check_index(self, index: Any, name: str) -> int:
        """``index`` as a valid reference index; ``TypeError`` / ``ValueError`` naming ``name`` otherwise."""
        i = validation.non_negative_int(name, index)
        if i >= len(self.references):
            raise ValueError(f"{name} must be in [0, {len(self.references) - 1}], got {index!r}")
        return i

    def choose(self, options: Mapping[str, Any], rng: np.random.Generator) -> int:
        """The episode's reference index: ``options["demo"]``, else the fixed default, else drawn."""
        index = options.get("demo", self.default_index)
        if index is None:
            return self.train_indices[int(rng.integers(len(self.train_indices)))]
        return self.check_index(index, "options['demo']")

    def check_start(self, start: Any) -> np.ndarray | None:
        """The reset option ``"start"`` as a position: ``None`` stays ``None`` (the reference's own
        start); anything else must be ``dim`` finite numbers inside the bounds (the position box: for
        LasaDraw the workspace, for JointReshape the joint limits), else ``ValueError`` naming it."""
        if start is None:
            return None
        assert self.bounds is not None, "attach() sets the bounds"
        p = validation.vector("options['start']", start, self.dim)
        lo, hi = self.bounds[:, 0], self.bounds[:, 1]
        outside = np.nonzero((p < lo) | (p > hi))[0]
        if outside.size:
            raise ValueError(
                f"options['start'] must lie inside the position bounds (axis i in [low_i, high_i]: "
                f"{self.bounds.tolist()}, {self.units}); axes {outside.tolist()} of "
                f"{validation.short_repr(p.tolist())} do not"
            )
        return p

    def start_state(
        self, index: int, noise: float, rng: np.random.Generator, start: np.ndarray | None = None
    ) -> np.ndarray:
        """``starts[index]`` (or ``start``, a position :meth:`check_start` accepted) plus uniform noise
        in ``[-noise, noise]`` per axis, clipped into the bounds."""
        assert self.bounds is not None, "attach() sets the bounds"
        p = (self.starts[index] if start is None else start).copy()
        if noise > 0:
            p += rng.uniform(-noise, noise, size=p.size)
        return np.clip(p, self.bounds[:, 0], self.bounds[:, 1])

    def begin(self, index: int, x: np.ndarray, control_dt: float, max_steps: int) -> None:
        """Start scoring an episode against ``references[index]`` from the reached position ``x``."""
        self.index = index
        self.reference = self.references[index]
        self.guide = index if self.reference_source == "scored" else self.guide_index(x)
        guide = self.references[self.guide]
        self._duration = guide.duration
        self.score.begin(x, self.reference, control_dt, max_steps)
        if self.reference_offsets:  # the guide as far as the observation looks ahead
            self._ahead = aligned_reference(guide, control_dt, max_steps + max(self.reference_offsets))

    def guide_index(self, x: np.ndarray) -> int:
        """The training demonstration (one of :attr:`train_indices`) whose start is nearest ``x``
        (ties: the first in ``train_indices``); reads nothing of any other demonstration."""
        train = self.train_indices
        d = np.linalg.norm(self.starts[list(train)] - np.asarray(x, dtype=float), axis=1)
        return train[int(np.argmin(d))]

    def step(self, x: np.ndarray, at_limit: bool) -> tuple[float, bool, bool, dict[str, Any]]:
        """Score the position ``x`` reached by one more step: reward, terminated, truncated, info.

        Terminated (success) once the reference has ended and ``x`` is within the goal tolerance;
        truncated at the time limit otherwise.
        """
        score = self.score
        area, dist, within = score.record(x)
        success = within and score.k >= score.n_reference_steps
        truncated = (not success) and at_limit
        info: dict[str, Any] = {"area": area, "distance_to_goal": dist, "is_success": success}
        if success or truncated:
            info["sea"] = score.sea()
            info["path"] = score.executed_path()
            info["reference"] = score.aligned()
        return score.step_reward(area, dist, success), success, truncated, info

    def distance_to_goal(self, x: np.ndarray) -> float:
        d = x - self.goal
        return float(np.sqrt(d @ d))

    # -- observations ------------------------------------------------------------------------------
    def set_reference_offsets(self, offsets: Sequence[int] | None) -> None:
        """Add the aligned reference at steps ``k + o`` (``o`` in ``offsets``), relative to the position,
        to every observation; ``None`` or empty: none. Offsets are distinct integers in
        ``[0, MAX_REFERENCE_OFFSET]``; call before :meth:`observation_space`."""
        if offsets is None:
            self.reference_offsets = ()
            self.layout = ObservationLayout(self.dim)
            return
        if isinstance(offsets, (str, bytes)) or not isinstance(offsets, Sequence):
            raise TypeError(
                "reference_offsets must be a sequence of step offsets or None, got "
                f"{validation.short_repr(offsets)}"
            )
        if len(offsets) > MAX_REFERENCE_OFFSET + 1:
            raise ValueError(
                f"reference_offsets has {len(offsets)} entries; distinct steps in "
                f"[0, {MAX_REFERENCE_OFFSET}] are at most {MAX_REFERENCE_OFFSET + 1}"
            )
        offs = tuple(validation.non_negative_int("reference_offsets", o) for o in offsets)
        if len(set(offs)) != len(offs) or any(o > MAX_REFERENCE_OFFSET for o in offs):
            raise ValueError(
                f"reference_offsets must be distinct steps in [0, {MAX_REFERENCE_OFFSET}], got "
                f"{validation.short_repr(offsets)}"
            )
        self.reference_offsets = offs
        self.layout = ObservationLayout(self.dim, offs)

    def set_reference_source(self, source: str) -> None:
        """Where the observation's reference comes from: one of :data:`REFERENCE_SOURCES`."""
        self.reference_source = validation.choice("reference_source", source, REFERENCE_SOURCES)

    def observation_space(self, max_speed: float, horizon: float) -> spaces.Box:
        """The :attr:`layout`'s space (:meth:`~rds_gym.envs.tasks.observation.ObservationLayout.space`):
        ``[x, xdot, phase]`` (+ the reference points of :attr:`reference_offsets`), the phase (elapsed
        time / reference duration) up to ``horizon`` over the shortest reference.

        Called once by the environment; :meth:`observe` clips to these bounds.
        """
        assert self.bounds is not None, "attach() sets the bounds"
        space = self.layout.space(self.bounds, max_speed, horizon / min(r.duration for r in self.references))
        self._low, self._high = space.low.astype(np.float64), space.high.astype(np.float64)
        self._low_list, self._high_list = self._low.tolist(), self._high.tolist()
        return space

    def observe(self, x: np.ndarray, xdot: Sequence[float], t: float, k: int = 0) -> np.ndarray:
        """The observation at step ``k``, episode time ``t`` (s), clipped to the observation space, float32.

        The phase is ``t`` over the guide's duration. With :attr:`reference_offsets`, entries
        ``layout.reference_point(i)`` hold ``g_{k + offsets[i]} - x``: the aligned guide (held at
        its last point after its end). The guide is the scored reference only under
        ``reference_source="scored"`` (:data:`REFERENCE_SOURCES`).
        """
        values = self.layout.values(x, xdot, t / self._duration, self._ahead, k)
        # clip in plain floats (cheaper than numpy calls for <= 15 numbers), then one float32 array;
        # min(max(v, lo), hi) written as comparisons: the same values, NaN included, without the calls
        return np.array(
            [
                hi if hi < (m := lo if lo > v else v) else m
                for v, lo, hi in zip(values, self._low_list, self._high_list, strict=True)
            ],
            dtype=np.float32,
        )
