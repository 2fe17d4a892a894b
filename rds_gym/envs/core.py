"""The environment core: a simulated arm doing a task, one control step at a time.

:class:`ArmTaskEnv` composes a :class:`~rds_gym.envs.sim.Sim` (one PyBullet client), an
:class:`~rds_gym.envs.robot.Arm`, a :class:`~rds_gym.envs.controllers.VelocityController` (actions to
set-points, perturbations) and a :class:`~rds_gym.envs.tasks.base.ReferenceTask` (start, reference,
observation, reward, termination). Its :meth:`~ArmTaskEnv.step` is the same for every task and arm: the
controller acts, the simulation steps, the controller reads the arm, the task scores.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.error import ResetNeeded

from rds_gym import validation
from rds_gym.data.demonstration import Demonstration
from rds_gym.envs import registered_id
from rds_gym.envs.controllers import parse_perturbation
from rds_gym.envs.frame import TaskFrame
from rds_gym.envs.render import PathView
from rds_gym.envs.robot import Arm, ArmModel, arm_model, joint_limits
from rds_gym.envs.sim import Sim
from rds_gym.envs.spec import TaskSpec, action_box
from rds_gym.envs.tasks.base import ReferenceTask
from rds_gym.envs.tasks.scoring import RewardConfig

CONTROL_DT = 0.025
"""Default control period (s): the LASA sampling period (~2.5 ms) times 10."""
N_SUBSTEPS = 6
"""Default physics steps per control step: 0.025 s at PyBullet's 240 Hz."""
MAX_SUBSTEPS = 1000
"""Largest ``n_substeps``: a control step of 1000 physics steps already takes about a second."""
MAX_EPISODE_STEPS = 1_000_000
"""Largest ``max_steps``: the episode's reference and path arrays are allocated at reset."""


class ArmTaskEnv(gym.Env):
    """A Gymnasium environment: ``task`` performed by the arm ``robot`` under velocity control.

    Parameters
    ----------
    task : what to do (its data, reward and the space it is commanded in).
    robot : an :class:`~rds_gym.envs.robot.ArmModel` or its name in :data:`~rds_gym.envs.robot.ROBOTS`.
    max_speed : task units/s per action unit; ``None``: the task's default.
    start_noise : half-width of the uniform start noise per axis (task units).
    perturbation : ``None`` or a push / hold dictionary
        (:func:`~rds_gym.envs.controllers.parse_perturbation`).
    control_dt, n_substeps : seconds per step, physics steps per step.
    max_steps : time limit in steps (the environment truncates itself); ``None``: the task's default.
    render_mode : ``None``, ``"rgb_array"`` or ``"human"``; ``render_size``: ``(width, height)`` of images.
    reference_offsets : ``None`` (default) or step offsets ``(o_1, ..)``: append the aligned reference
        at steps ``k + o_i``, relative to the position, to the observation (for learned agents).
    reference_source : ``"training"`` (default) or ``"scored"``: whether that reference (and the
        phase's duration) is the training demonstration nearest the start or the scored demonstration
        itself (:data:`~rds_gym.envs.tasks.base.REFERENCE_SOURCES`).

    The episode protocol is enforced: :meth:`step` before the first :meth:`reset`, or after a step that
    returned ``terminated`` or ``truncated``, raises ``gymnasium.error.ResetNeeded``; after :meth:`close`,
    :meth:`step`, :meth:`reset` and :meth:`render` raise ``RuntimeError``.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": round(1.0 / CONTROL_DT)}
    TASK: type[ReferenceTask]
    """The task class a registered environment performs (read by :func:`rds_gym.envs.perturbations`)."""
    _without_simulation = False
    """Set on an instance before ``__init__`` by :meth:`static_task_spec`: stop before the simulation."""

    def __init__(
        self,
        task: ReferenceTask,
        robot: str | ArmModel = "panda",
        max_speed: float | None = None,
        start_noise: float = 0.0,
        perturbation: Mapping[str, Any] | None = None,
        control_dt: float = CONTROL_DT,
        n_substeps: int = N_SUBSTEPS,
        max_steps: int | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 480),
        reference_offsets: Sequence[int] | None = None,
        reference_source: str = "training",
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.task = task
        model = arm_model(robot)
        self.max_speed = validation.positive(
            "max_speed", task.DEFAULT_MAX_SPEED if max_speed is None else max_speed
        )
        self.start_noise = validation.non_negative("start_noise", start_noise)
        self.control_dt = validation.positive("control_dt", control_dt)
        n_substeps = _bounded_int("n_substeps", n_substeps, MAX_SUBSTEPS)
        self.max_steps = _bounded_int(
            "max_steps", task.DEFAULT_MAX_STEPS if max_steps is None else max_steps, MAX_EPISODE_STEPS
        )
        self.perturbation = parse_perturbation(perturbation, task.dim)
        task.set_reference_offsets(reference_offsets)
        task.set_reference_source(reference_source)
        self._render_size = _image_size(render_size)
        self.render_mode = render_mode
        if self.control_dt != CONTROL_DT:
            self.metadata = {**self.metadata, "render_fps": 1.0 / self.control_dt}
        base_position = task.base_position(model)
        self._task_spec: TaskSpec | None = None
        if self._without_simulation:  # static_task_spec: the task, and no PyBullet at all
            task.attach(joint_limits(model))
            self._model = model
            return
        self.sim = Sim(
            gui=render_mode == "human", timestep=self.control_dt / n_substeps, n_substeps=n_substeps
        )
        try:
            self.robot = Arm(self.sim, model, base_position=base_position)
            task.attach(self.robot)
            self.controller = task.make_controller(
                self.robot, self.max_speed, self.control_dt, self.perturbation
            )
        except BaseException:
            self.sim.close()
            raise
        self.action_space = action_box(task.dim)
        self.observation_space = task.observation_space(self.max_speed, self.max_steps * self.control_dt)
        self._view = PathView(
            self.sim,
            self.controller.to_world,
            lambda: task.camera(*self._render_size),
            task.goal if task.render_goal else None,
            self.controller.max_render_points,
        )
        if render_mode is not None:
            task.build_scene(self.sim)
        self._k = self._episodes = 0
        self._needs_reset = True  # before the first reset, after an episode's end, once closed
        self._closed = False
        self._last_wall = 0.0

    # -- the Gymnasium API -------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode; ``options={"demo": i}`` picks the reference index ``i`` (see TaskSpec) and
        ``options={"start": p}`` starts at the position ``p`` (task units, inside the position bounds;
        the start noise is still added) instead of ``starts[i]``; the episode is scored against
        ``references[i]`` either way. A bad option raises ``ValueError`` / ``TypeError`` naming it."""
        self._check_open()
        self._needs_reset = True  # until this reset has succeeded: a failed one leaves no episode
        opts = validation.options_mapping("options", options, self.task.reset_options)
        task = self.task
        start = task.check_start(opts.get("start"))
        super().reset(seed=seed)
        index = task.choose(opts, self.np_random)
        x, xdot = self.controller.reset(task.start_state(index, self.start_noise, self.np_random, start))
        task.begin(index, x, self.control_dt, self.max_steps)
        self._k = 0
        self._episodes += 1
        self._needs_reset = False
        self._view.reset()
        if self.sim.gui:
            self._view.gui_reference(task.reference.pos)
            self._last_wall = time.perf_counter()
        info = {"distance_to_goal": task.distance_to_goal(x), "demo": index, "is_success": False}
        return task.observe(x, xdot, 0.0, 0), info

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """One control step (see the environment's docstring for spaces, reward and episode end)."""
        if self._needs_reset:
            self._refuse("step")
        self.controller.act(self._clip(action), self._k * self.control_dt)
        self.sim.step()
        x, xdot = self.controller.state()
        self._k += 1
        reward, terminated, truncated, info = self.task.step(x, self._k >= self.max_steps)
        self._needs_reset = terminated or truncated
        if self.sim.gui:
            self._show_step()
        obs = self.task.observe(x, xdot, self._k * self.control_dt, self._k)
        return obs, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``(H, W, 3)`` uint8 image with the reference and executed paths drawn on."""
        self._check_open()
        if self.render_mode != "rgb_array":
            return None
        return self._view.image(self.task.reference.pos, self.task.score.path[: self._k + 1])

    def close(self) -> None:
        """Release the physics server(s); safe to call more than once."""
        self._closed = self._needs_reset = True
        for part in (getattr(self, "controller", None), getattr(self, "sim", None)):
            if part is not None:
                part.close()

    # -- what agents read --------------------------------------------------------------------------
    @classmethod
    def static_task_spec(cls, env_id: str, **kwargs: Any) -> TaskSpec:
        """The :class:`~rds_gym.envs.spec.TaskSpec` of ``cls(**kwargs)`` registered as ``env_id``, without
        importing PyBullet: every argument is checked as the environment checks it (the same
        ``TypeError`` / ``ValueError``), the task is built, the arm's joint limits are read from its
        URDF (:func:`~rds_gym.envs.robot.joint_limits`), and no simulation is started."""
        env = cls.__new__(cls)
        env._without_simulation = True
        env.__init__(**kwargs)  # type: ignore[misc]
        return TaskSpec.of_task(
            env_id, env.task, env._model.name, env.control_dt, env.max_speed, env.max_steps,
            env.start_noise,
        )  # fmt: skip

    @property
    def task_spec(self) -> TaskSpec:
        """The task, for agents: goal, demonstrations, timing, scales, observation layout (TaskSpec)."""
        if self._task_spec is None:  # built once: nothing in it changes during the env's life
            env_id = self.spec.id if self.spec is not None else registered_id(type(self))
            self._task_spec = TaskSpec.of_task(
                env_id, self.task, self.robot.model.name, self.control_dt, self.max_speed, self.max_steps,
                self.start_noise,
            )  # fmt: skip
        return self._task_spec

    @property
    def demonstrations(self) -> list[Demonstration]:
        """Shortcut: ``task_spec.train_demonstrations`` (task units)."""
        return list(self.task_spec.train_demonstrations)

    @property
    def goal(self) -> np.ndarray:
        """Shortcut: ``task_spec.goal`` (read-only)."""
        return self.task_spec.goal

    @property
    def frame(self) -> TaskFrame | None:
        """Shortcut: ``task_spec.frame`` (LasaDraw's task plane; ``None`` in joint space)."""
        return self.task.frame

    @property
    def reward_config(self) -> RewardConfig:
        """Shortcut: ``task_spec.reward``."""
        return self.task.reward

    @property
    def reference(self) -> Demonstration:
        """The reference the current episode is scored against (``task_spec.references[demo_index]``)."""
        return self.task.reference

    @property
    def demo_index(self) -> int:
        """The current episode's reference index (``info["demo"]`` of the last reset)."""
        return self.task.index

    @property
    def elapsed_steps(self) -> int:
        """Control steps since the last reset."""
        return self._k

    # -- helpers -----------------------------------------------------------------------------------
    def _clip(self, action: Any) -> list[float]:
        """The action as floats clipped into ``[-1, 1]``; wrong size or non-finite values raise."""
        d = self.task.dim
        if isinstance(action, np.ndarray) and action.shape == (d,) and action.dtype.kind == "f":
            values = action.tolist()  # the common case: exact floats without a copy through float64
        else:
            a = np.array(action, dtype=np.float64)
            if a.shape != (d,):
                if a.size != d:
                    raise ValueError(f"action must have shape ({d},), got {a.shape}")
                a = a.reshape(d)
            values = a.tolist()  # plain floats: cheaper than numpy calls on d <= 7 numbers
        # a NaN or inf makes the sum non-finite; a finite sum may overflow, so then look at each value
        if not math.isfinite(sum(values)) and not all(map(math.isfinite, values)):
            raise ValueError(f"action must be finite, got {action!r}")
        if -1.0 <= min(values) and max(values) <= 1.0:  # already in the box (the common case)
            return values
        return [min(max(v, -1.0), 1.0) for v in values]

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError("environment is closed: make a new one")

    def _refuse(self, call: str) -> None:
        self._check_open()
        if self._episodes == 0:
            raise ResetNeeded(f"cannot call {call}() before reset()")
        raise ResetNeeded(f"the episode has ended (terminated or truncated): call reset() before {call}()")

    def _show_step(self) -> None:
        path = self.task.score.path
        self._view.gui_step(path[self._k - 1], path[self._k])
        wait = self.control_dt - (time.perf_counter() - self._last_wall)
        if wait > 0:
            time.sleep(wait)
        self._last_wall = time.perf_counter()


def _bounded_int(name: str, value: Any, maximum: int) -> int:
    """A positive integer at most ``maximum``; ``ValueError`` naming ``name`` and the bound otherwise."""
    v = validation.positive_int(name, value)
    if v > maximum:
        raise ValueError(f"{name} must be an integer in [1, {maximum}], got {value!r}")
    return v


def _image_size(size: Any) -> tuple[int, int]:
    """``(width, height)`` as positive integers."""
    if isinstance(size, (str, bytes)) or not (isinstance(size, Sequence) and len(size) == 2):
        raise TypeError(f"render_size must be (width, height), got {size!r}")
    return validation.positive_int("render_size", size[0]), validation.positive_int("render_size", size[1])
