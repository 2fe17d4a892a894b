"""What an agent needs to know about an environment, in one typed, read-only object.

``env.unwrapped.task_spec`` (or :func:`rds_gym.envs.task_spec`, which accepts a wrapped environment)
returns a :class:`TaskSpec`. Everything in it is in the task's units (LasaDraw: dataset millimetres,
JointReshape: radians) and never changes during the environment's life; arrays are read-only.

Episodes and demonstrations. An episode uses one *reference index* ``i``: it starts at rest at
``starts[i]`` plus uniform noise in ``[-start_noise, start_noise]`` per axis (clipped into
``position_bounds``) and is scored against ``references[i]``. ``reset(options={"demo": i})`` picks
``i`` for that episode; without it a reset uses the environment's ``demo`` argument (LasaDraw) or, if
that is ``None``, draws ``i`` from ``train_indices`` with the reset's seed (JointReshape always uses 0).
``reset(options={"start": p})`` starts at ``p`` (inside ``position_bounds``) in place of ``starts[i]``.
``reset``'s ``info["demo"]`` says which ``i`` was used. In LasaDraw the references are the
demonstrations (``references[i] is demonstrations[i]``, ``starts[i] == demonstrations[i].pos[0]``); in
JointReshape the one reference is the whole motion (DS, demonstrated line, DS) and the one
demonstration is the line the original motion ``xdot = ds_gain (goal - x)`` is to be reshaped by.

Observations and actions. ``obs[position_slice]`` is the position, ``obs[velocity_slice]`` the
velocity (task units/s), ``obs[phase_index]`` the phase, elapsed time over the reference's duration,
and, with the env's ``reference_offsets``, ``obs[reference_slice]`` the reference points ahead,
relative to the position (all clipped to the observation space). An action ``a`` in ``[-1, 1]^dim``
commands the velocity ``a * max_speed``; :meth:`TaskSpec.action` converts a velocity.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces

from rds_gym.data.demonstration import Demonstration
from rds_gym.envs.frame import TaskFrame
from rds_gym.envs.tasks.observation import ObservationLayout
from rds_gym.envs.tasks.scoring import RewardConfig, reference_steps


def action_box(dim: int) -> spaces.Box:
    """The action space of a task of dimension ``dim``: ``Box(-1, 1, (dim,), float32)``, in units of
    ``max_speed``."""
    return spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)


def read_only(a: np.ndarray) -> np.ndarray:
    """A read-only view of ``a`` (the original stays writable for its owner)."""
    v = np.asarray(a).view()
    v.flags.writeable = False
    return v


def read_only_demonstration(d: Demonstration) -> Demonstration:
    """The same demonstration over read-only views of its arrays."""
    return Demonstration(pos=read_only(d.pos), vel=read_only(d.vel), t=read_only(d.t))


@dataclass(frozen=True, eq=False)  # eq=False: arrays have no single truth value; compare fields
class TaskSpec:
    """The task an environment poses, for agents: goal, demonstrations, timing, scales, layout.

    Attributes
    ----------
    env_id : registered id, e.g. ``"rds_gym/LasaDraw-v0"``.
    task : ``"lasa_draw"`` or ``"joint_reshape"``.
    robot : arm name in :data:`rds_gym.envs.robot.ROBOTS` (``"panda"``, ``"kuka_iiwa"``).
    shape : LASA shape name; ``None`` for joint reshaping.
    dim : task-space dimension (2 for LASA, 7 joints for JointReshape).
    units : position unit, ``"mm"`` or ``"rad"``; velocities are ``units``/s.
    goal : ``(dim,)`` goal position.
    demonstrations : every demonstration the environment has (LasaDraw: all 7 of the shape, after
        ``n_points`` sub-sampling; JointReshape: the demonstrated line).
    train_indices : indices a reset draws the reference from (LasaDraw: its ``demos`` argument);
        :attr:`train_demonstrations` are the ones an agent that respects held-out data learns from.
    references : what an episode with reference index ``i`` is scored against.
    starts : ``(len(references), dim)``: where such an episode starts, before the start noise.
    start_noise : half-width of the uniform start noise per axis.
    position_bounds : ``(dim, 2)`` box the position set-point is clamped to (LasaDraw: the workspace,
        JointReshape: the joint limits); the observed position is clipped to it too.
    control_dt : seconds per environment step.
    max_speed : task units/s that action 1.0 means (actions are clipped to ``[-1, 1]``).
    max_steps : the time limit in steps (truncation): the environment truncates itself there; it is
        also the registered ``spec.max_episode_steps`` unless changed.
    reward : weights of the reward: ``-area / area_scale`` per step, ``+success_bonus`` on success
        (the first step at or after the end of the reference within ``goal_tolerance``; it
        terminates), ``-distance_penalty * distance * control_dt`` per step after the reference has
        ended and outside the tolerance (see :meth:`reference_steps`).
    position_slice, velocity_slice : where the position and velocity sit in the observation.
    phase_index : where the phase sits (``2 * dim``, after the velocity). The three come from the
        task's :attr:`observation_layout` (:class:`~rds_gym.envs.tasks.observation.ObservationLayout`),
        which also builds observations and gives their bounds (:meth:`observation_space`).
    reference_offsets : look-ahead steps of the reference points in the observation (the env's
        ``reference_offsets``; empty by default); :attr:`reference_slice` is where they sit.
    reference_source : where the observed reference and the phase's duration come from: the training
        demonstration nearest the start (``"training"``) or the scored one (``"scored"``; see
        :data:`rds_gym.envs.tasks.base.REFERENCE_SOURCES`).
    frame : LasaDraw's task plane in the world (dataset units to metres); ``None`` in joint space.
    ds_gain : the gain of the original motion ``xdot = ds_gain (goal - x)`` a task prescribes
        (JointReshape: 3, paper Sec. V-C); ``None`` if it prescribes none (LasaDraw).
    """

    env_id: str
    task: str
    robot: str
    shape: str | None
    dim: int
    units: str
    goal: np.ndarray
    demonstrations: tuple[Demonstration, ...]
    train_indices: tuple[int, ...]
    references: tuple[Demonstration, ...]
    starts: np.ndarray
    start_noise: float
    position_bounds: np.ndarray
    control_dt: float
    max_speed: float
    max_steps: int
    reward: RewardConfig
    position_slice: slice
    velocity_slice: slice
    phase_index: int
    frame: TaskFrame | None
    ds_gain: float | None
    reference_offsets: tuple[int, ...] = ()
    reference_source: str = "training"

    @property
    def observation_layout(self) -> ObservationLayout:
        """Where each part of an observation sits and how it is built (the task's own layout)."""
        return ObservationLayout(self.dim, self.reference_offsets)

    def observation_space(self) -> spaces.Box:
        """The environment's observation space, from the spec alone (equal to ``env.observation_space``)."""
        phase_max = self.horizon / min(r.duration for r in self.references)
        return self.observation_layout.space(np.asarray(self.position_bounds), self.max_speed, phase_max)

    def action_space(self) -> spaces.Box:
        """The environment's action space (:func:`action_box`, equal to ``env.action_space``)."""
        return action_box(self.dim)

    @property
    def reference_slice(self) -> slice:
        """Where ``r_{k+o} - x`` for every offset ``o`` sits (``len(reference_offsets) * dim`` entries,
        offset-major); an empty slice without reference offsets."""
        return self.observation_layout.reference

    def reference_points(self, obs: np.ndarray) -> np.ndarray:
        """The observed reference points relative to the position, ``(..., len(reference_offsets), dim)``."""
        r = np.array(obs[..., self.reference_slice], dtype=float)
        return r.reshape(*r.shape[:-1], len(self.reference_offsets), self.dim)

    @property
    def goal_tolerance(self) -> float:
        """The success radius around the goal (task units): within it once the reference has ended, the
        episode terminates with success."""
        return self.reward.goal_tolerance

    @property
    def train_demonstrations(self) -> tuple[Demonstration, ...]:
        """``demonstrations[i]`` for ``i`` in :attr:`train_indices` (JointReshape: its one line)."""
        return tuple(self.demonstrations[i] for i in self.train_indices)

    def reference_steps(self, index: int) -> int:
        """Control steps until ``references[index]`` has ended (``ceil(duration / control_dt)``):
        an episode scored against it can succeed (terminate) from that step on."""
        return reference_steps(self.references[index], self.control_dt)

    @property
    def horizon(self) -> float:
        """The time limit in seconds: ``max_steps * control_dt``."""
        return self.max_steps * self.control_dt

    def position(self, obs: np.ndarray) -> np.ndarray:
        """The position part of an observation (float64 copy)."""
        return np.array(obs[..., self.position_slice], dtype=float)

    def velocity(self, obs: np.ndarray) -> np.ndarray:
        """The velocity part of an observation (float64 copy)."""
        return np.array(obs[..., self.velocity_slice], dtype=float)

    def phase(self, obs: np.ndarray) -> np.ndarray | float:
        """The phase of an observation: elapsed time over the reference's duration."""
        return obs[..., self.phase_index].astype(float)

    @classmethod
    def of_task(
        cls,
        env_id: str,
        task: Any,
        robot: str,
        control_dt: float,
        max_speed: float,
        max_steps: int,
        start_noise: float,
    ) -> TaskSpec:
        """The spec of an environment doing ``task`` (a :class:`~rds_gym.envs.tasks.base.ReferenceTask`,
        arm loaded) with these settings; arrays are read-only copies or views."""
        layout = task.layout
        return cls(
            env_id=env_id,
            task=task.name,
            robot=robot,
            shape=task.shape,
            dim=layout.dim,
            units=task.units,
            goal=read_only(task.goal.copy()),
            demonstrations=tuple(map(read_only_demonstration, task.demonstrations)),
            train_indices=tuple(task.train_indices),
            references=tuple(map(read_only_demonstration, task.references)),
            starts=read_only(task.starts.copy()),
            start_noise=float(start_noise),
            position_bounds=read_only(np.array(task.bounds, dtype=float)),
            control_dt=float(control_dt),
            max_speed=float(max_speed),
            max_steps=int(max_steps),
            reward=task.reward,
            position_slice=layout.position,
            velocity_slice=layout.velocity,
            phase_index=layout.phase,
            frame=task.frame,
            ds_gain=task.ds_gain,
            reference_offsets=layout.reference_offsets,
            reference_source=task.reference_source,
        )

    def action(self, velocity: np.ndarray) -> np.ndarray:
        """The action commanding ``velocity`` (task units/s): ``velocity / max_speed`` clipped, float32."""
        return np.clip(np.asarray(velocity, dtype=float) / self.max_speed, -1.0, 1.0).astype(np.float32)
