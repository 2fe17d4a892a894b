"""The Gymnasium environments: a simulated arm (sim + robot) doing a task, scored against a reference.

``rds_gym/LasaDraw-v0`` (:class:`LasaDrawEnv`) draws a LASA shape with the end effector;
``rds_gym/JointReshape-v0`` (:class:`JointReshapeEnv`) moves the 7 joints along the paper's
joint-space reference. Both reward the negative area swept between the executed and the reference
path, step by step, plus a goal bonus or a distance penalty.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rds_gym.data.demonstration import Demonstration
from rds_gym.data.synthetic import TWENTY_DEG
from rds_gym.envs import JOINT_MAX_STEPS, LASA_MAX_STEPS
from rds_gym.envs import render as rendering
from rds_gym.envs.robot import Arm, arm_model
from rds_gym.envs.sim import Sim
from rds_gym.envs.tasks import ReferenceScore, RewardConfig
from rds_gym.envs.tasks.joint_reshape import DEFAULT_MAX_SPEED as JOINT_MAX_SPEED
from rds_gym.envs.tasks.joint_reshape import JointReshapeTask, default_start_goal
from rds_gym.envs.tasks.lasa_draw import DEFAULT_MAX_SPEED as LASA_MAX_SPEED
from rds_gym.envs.tasks.lasa_draw import LasaDrawTask, TaskFrame

CONTROL_DT = 0.025
"""Default control period (s): the LASA sampling period (~2.5 ms) times 10."""
N_SUBSTEPS = 6
"""Default physics steps per control step: 0.025 s at PyBullet's 240 Hz."""
VELOCITY_BOUND = 3.0
"""Observed velocities are clipped to ``VELOCITY_BOUND * max_speed`` per axis."""

ARM_BASES: dict[str, tuple[float, float, float]] = {"panda": (0.0, 0.0, 0.0), "kuka_iiwa": (0.05, 0.0, 0.35)}
"""World base position per arm in LasaDraw. The iiwa's flange has no tool, so it sits on a 0.35 m
pedestal above the drawing plane's base, 5 cm forward; from there it reaches every LASA demonstration."""


@dataclass(frozen=True)
class Perturbation:
    """A disturbance during ``[start, start + duration)`` seconds of an episode.

    ``kind="push"`` adds ``velocity`` (task units/s) to the commanded velocity, displacing the
    set-point; ``kind="hold"`` holds the arm where it is when the interval starts, ignoring the actions.
    """

    kind: str
    start: float
    duration: float
    velocity: np.ndarray | None = None

    def active(self, t: float) -> bool:
        eps = 1e-9
        return self.start - eps <= t < self.start + self.duration - eps


def parse_perturbation(spec: Mapping[str, Any] | None, dim: int) -> Perturbation | None:
    """Validate a perturbation dictionary (see :class:`Perturbation`); ``None`` means no perturbation."""
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise ValueError(f"perturbation must be a dict or None, got {type(spec).__name__}")
    kind = spec.get("kind")
    allowed = {"push": {"kind", "start", "duration", "velocity"}, "hold": {"kind", "start", "duration"}}
    if kind not in allowed:
        raise ValueError(f"perturbation kind must be 'push' or 'hold', got {kind!r}")
    unknown = set(spec) - allowed[kind]
    if unknown:
        raise ValueError(
            f"unknown {kind} perturbation keys {sorted(unknown)}; allowed: {sorted(allowed[kind])}"
        )
    try:
        start, duration = float(spec["start"]), float(spec["duration"])
    except KeyError as exc:
        raise ValueError(f"perturbation needs {exc.args[0]!r}") from None
    except (TypeError, ValueError):
        raise ValueError("perturbation start and duration must be numbers (seconds)") from None
    if not (np.isfinite(start) and start >= 0):
        raise ValueError(f"perturbation start must be >= 0 s, got {start}")
    if not (np.isfinite(duration) and duration > 0):
        raise ValueError(f"perturbation duration must be > 0 s, got {duration}")
    velocity = None
    if kind == "push":
        if "velocity" not in spec:
            raise ValueError("push perturbation needs 'velocity'")
        try:
            velocity = np.asarray(spec["velocity"], dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f"push velocity must be {dim} numbers") from None
        if velocity.shape != (dim,) or not np.all(np.isfinite(velocity)):
            raise ValueError(f"push velocity must be {dim} finite numbers, got {spec['velocity']!r}")
    return Perturbation(kind, start, duration, velocity)


def _positive(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return v


def _non_negative(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number >= 0, got {value!r}") from None
    if not (np.isfinite(v) and v >= 0):
        raise ValueError(f"{name} must be a number >= 0, got {value!r}")
    return v


def _positive_int(name: str, value: Any) -> int:
    if isinstance(value, bool) or int(value) != value or value < 1:
        raise ValueError(f"{name} must be a positive integer, got {value!r}")
    return int(value)


class _ArmEnv(gym.Env):
    """What both environments share: the simulation, the arm, actions, perturbations, scoring, rendering."""

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": round(1.0 / CONTROL_DT)}

    def __init__(
        self,
        dim: int,
        robot: str,
        max_speed: float,
        start_noise: float,
        perturbation: Mapping[str, Any] | None,
        control_dt: float,
        n_substeps: int,
        max_steps: int,
        reward: RewardConfig,
        goal: np.ndarray,
        render_mode: str | None,
        render_size: tuple[int, int],
        base_position: Sequence[float],
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, got {render_mode!r}"
            )
        self.max_speed = _positive("max_speed", max_speed)
        self.start_noise = _non_negative("start_noise", start_noise)
        self.control_dt = _positive("control_dt", control_dt)
        n_substeps = _positive_int("n_substeps", n_substeps)
        self.max_steps = _positive_int("max_steps", max_steps)
        self.perturbation = parse_perturbation(perturbation, dim)
        width, height = (_positive_int("render_size", v) for v in render_size)
        self.render_mode = render_mode
        self._render_size = (width, height)
        self._dim = dim
        self._act_shape = (dim,)
        model = arm_model(robot)
        if self.control_dt != CONTROL_DT:
            self.metadata = {**self.metadata, "render_fps": 1.0 / self.control_dt}
        self.goal = np.asarray(goal, dtype=float)
        self._score = ReferenceScore(self.goal, reward)
        self.reward_config = reward
        self.action_space = spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)
        push = (
            0.0
            if self.perturbation is None or self.perturbation.velocity is None
            else self.perturbation.velocity
        )
        # Anti-windup: the set-point never runs more than four full-speed steps ahead of the arm.
        self._lead = 4.0 * (self.max_speed + np.abs(push)) * self.control_dt
        timestep = self.control_dt / n_substeps
        self.sim = Sim(gui=render_mode == "human", timestep=timestep, n_substeps=n_substeps)
        try:
            self.robot = Arm(self.sim, model, base_position=base_position)
        except Exception:
            self.sim.close()
            raise
        self._k = 0
        self._holding = False
        self._hold_q = np.zeros(self.robot.dof)
        self._setpoint = np.zeros(dim)
        self._last_wall = 0.0
        self._debug_items: list[int] = []

    # -- helpers shared by the two tasks -----------------------------------------------------------
    def _check_action(self, action: Any) -> np.ndarray:
        """The action as float64, clipped into ``[-1, 1]``; wrong size or non-finite values raise."""
        a = np.array(action, dtype=np.float64)
        if a.shape != self._act_shape:
            if a.size != self._dim:
                raise ValueError(f"action must have shape ({self._dim},), got {a.shape}")
            a = a.reshape(self._dim)
        if not np.isfinite(a).all():
            raise ValueError(f"action must be finite, got {action!r}")
        return np.minimum(np.maximum(a, -1.0, out=a), 1.0, out=a)

    def _command_velocity(self, a: np.ndarray, t: float) -> np.ndarray:
        v = a * self.max_speed
        p = self.perturbation
        if p is not None and p.velocity is not None and p.active(t):
            v = v + p.velocity
        return v

    def _hold_active(self, t: float) -> bool:
        p = self.perturbation
        return p is not None and p.kind == "hold" and p.active(t)

    def _end_info(self, info: dict[str, Any]) -> None:
        info["sea"] = self._score.sea()
        info["path"] = self._score.executed_path()
        info["reference"] = self._score.aligned()

    def _finish_step(self, position: np.ndarray) -> tuple[float, bool, bool, dict[str, Any]]:
        self._k += 1
        area, dist, reached = self._score.record(position)
        truncated = (not reached) and self._k >= self.max_steps
        reward = self._score.step_reward(area, dist, reached, truncated)
        info: dict[str, Any] = {"area": area, "distance_to_goal": dist, "is_success": reached}
        if reached or truncated:
            self._end_info(info)
        return reward, reached, truncated, info

    def _phase(self) -> float:
        return self._k * self.control_dt / self._ref_duration

    def _sleep_to_real_time(self) -> None:
        now = time.perf_counter()
        wait = self.control_dt - (now - self._last_wall)
        if wait > 0:
            time.sleep(wait)
        self._last_wall = time.perf_counter()

    @property
    def elapsed_steps(self) -> int:
        """Control steps since the last reset."""
        return self._k

    @property
    def reference(self) -> Demonstration:
        """The demonstration the current episode is scored against."""
        return self._reference

    def close(self) -> None:
        """Release the physics server; safe to call more than once."""
        sim = getattr(self, "sim", None)
        if sim is not None:
            sim.close()
        fk = getattr(self, "_fk_sim", None)
        if fk is not None:
            fk.close()


class LasaDrawEnv(_ArmEnv):
    """Draw a LASA handwriting shape with the arm's end effector.

    ## Description
    A Franka Panda (or a KUKA iiwa) holds its gripper pointing straight down over a horizontal plane in
    front of it (the task frame, :class:`~rds_gym.envs.tasks.lasa_draw.TaskFrame`: z = 0.25 m, the
    shape's goal 0.46 m in front of the base). A LASA shape (Khansari-Zadeh & Billard's handwriting
    data, as used by Saveriano & Lee, IROS 2018) is to be traced from the start of one of its
    demonstrations to the goal, the dataset origin. Everything the agent sees is in the dataset's
    units, millimetres and mm/s; one dataset mm is
    :data:`~rds_gym.envs.tasks.lasa_draw.METRES_PER_UNIT` = 5 mm in the world (the only scale).

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: the end-effector velocity in the plane, per axis, in units of
    ``max_speed`` (default 100 mm/s, 1.4 x the fastest LASA demonstration's 71.3 mm/s). Actions outside
    ``[-1, 1]`` are clipped to it (same effect as the clipped action); NaN or inf raise ``ValueError``.
    The velocity is integrated into a position set-point (clamped to the workspace box ``[-60, 60]``
    mm per axis and kept within two full-speed steps of the arm), which inverse kinematics with a
    fixed orientation turns into joint targets for the arm's position-controlled joints.

    ## Observation Space
    ``Box((5,), float32)``: ``[x, y, vx, vy, phase]``.

    | index | observation | unit | bounds |
    |-------|-------------|------|--------|
    | 0, 1 | end-effector position in the task frame | mm | [-60, 60] (the workspace box) |
    | 2, 3 | end-effector velocity in the task frame | mm/s | ±3 max_speed |
    | 4 | phase: elapsed time / reference duration | - | [0, max_steps·dt / shortest of the 7 demos] |

    Values are clipped to the bounds (``info`` and the recorded path are not).

    ## Rewards
    With ``p_k`` the end-effector position after step ``k`` and ``r_k`` the reference demonstration
    at time ``k·dt`` (linear interpolation; its last point once it has ended), each step gives

    ``-A(p_k, p_k+1, r_k+1, r_k) / area_scale``  (``area_scale`` = 100 mm² by default)

    where ``A`` is the tetragon area of :func:`rds_gym.metrics.segment_areas`, so an episode's area
    terms sum to ``-swept_error_area(path, aligned_reference, resample=None) / area_scale``. Reaching
    the goal tolerance adds ``success_bonus`` (10); being truncated subtracts
    ``distance_penalty * distance_to_goal`` (0.1 per mm). ``info["area"]`` is the step's area (mm²).

    ## Starting State
    The end effector at the first point of a demonstration (``demo``, or one drawn with the reset seed
    from the training demonstrations), plus uniform noise in ``[-start_noise, start_noise]`` mm per
    axis, at rest. The joints are set exactly (IK solved from a fixed rest configuration, then
    ``resetJointState`` with zero velocities), so a seeded reset is reproducible bit for bit.
    ``reset(options={"demo": i})`` picks demonstration ``i`` for that episode.

    ## Episode End
    - Termination: the end effector is within ``goal_tolerance`` (1 mm) of the goal;
      ``info["is_success"]`` is then ``True``.
    - Truncation: ``max_steps`` control steps (default 700 = 17.5 s, twice the longest demonstration);
      registration sets the same ``max_episode_steps``. Pass both when changing it.

    At the end ``info`` also holds ``sea`` (the paper's SEA of the whole path against the reference
    demonstration, path re-sampling, mm²), ``path`` (the executed positions ``(k+1, 2)``) and
    ``reference`` (the aligned reference ``r_0..r_k``). Every step's ``info`` has ``is_success``,
    ``distance_to_goal`` (mm) and ``area``.

    ## Arguments
    - ``shape``: a name from ``rds_gym.data.lasa.NAMES`` (default ``"GShape"``); unknown names raise
      ``ValueError`` listing the valid ones.
    - ``demo``: index 0..6 of the demonstration every episode starts from and is scored against, or
      ``None`` (default) to draw one from the training demonstrations at each reset.
    - ``demos``: indices of the training demonstrations (default all 7), e.g. to hold some out.
    - ``n_points``: sub-sample the demonstrations to this many points (default: all 1000).
    - ``start_noise``: start perturbation in mm (>= 0, default 0).
    - ``max_speed``: mm/s per action unit (> 0, default 100).
    - ``perturbation``: ``None``, ``{"kind": "push", "start": s, "duration": s, "velocity": (vx, vy)}``
      (mm/s added to the commanded velocity during the interval) or
      ``{"kind": "hold", "start": s, "duration": s}`` (the arm is held where it is, actions ignored).
    - ``robot``: ``"panda"`` (default) or ``"kuka_iiwa"``.
    - ``control_dt`` (0.025 s), ``n_substeps`` (6 physics steps per control step).
    - ``max_steps``, ``area_scale``, ``success_bonus``, ``distance_penalty``, ``goal_tolerance``: above.
    - ``render_mode``: ``None``, ``"rgb_array"`` (headless TinyRenderer image with the reference in
      light blue and the executed path in red) or ``"human"`` (PyBullet GUI, real time; without a
      display it logs a warning and runs headless). ``render_size``: ``(width, height)`` of images.

    The attributes ``demonstrations`` (training demonstrations, in task-frame units = dataset units),
    ``goal``, ``control_dt``, ``max_speed`` and ``frame`` are what a demonstration-driven agent learns
    from: a policy producing velocities ``v`` in mm/s acts with ``v / max_speed``.
    """

    def __init__(
        self,
        shape: str = "GShape",
        demo: int | None = None,
        start_noise: float = 0.0,
        max_speed: float = LASA_MAX_SPEED,
        perturbation: Mapping[str, Any] | None = None,
        robot: str = "panda",
        demos: Sequence[int] | None = None,
        n_points: int | None = None,
        control_dt: float = CONTROL_DT,
        n_substeps: int = N_SUBSTEPS,
        max_steps: int = LASA_MAX_STEPS,
        area_scale: float = 100.0,
        success_bonus: float = 10.0,
        distance_penalty: float = 0.1,
        goal_tolerance: float = 1.0,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 480),
    ) -> None:
        self.task = LasaDrawTask(shape, demos=demos, n_points=n_points)
        self._demo = None if demo is None else self.task.choose(int(demo), np.random.default_rng(0))
        self.frame = TaskFrame()
        model = arm_model(robot)
        super().__init__(
            dim=2,
            robot=model.name,
            max_speed=max_speed,
            start_noise=start_noise,
            perturbation=perturbation,
            control_dt=control_dt,
            n_substeps=n_substeps,
            max_steps=max_steps,
            reward=RewardConfig(area_scale, success_bonus, distance_penalty, goal_tolerance),
            goal=self.task.goal,
            render_mode=render_mode,
            render_size=render_size,
            base_position=ARM_BASES[model.name],
        )
        self.shape = shape
        self.workspace = self.task.workspace.copy()
        self.demonstrations: list[Demonstration] = self.task.demonstrations
        ws = self.workspace
        vb = VELOCITY_BOUND * self.max_speed
        phase_max = self.max_steps * self.control_dt / min(d.duration for d in self.task.all_demos)
        self.observation_space = spaces.Box(
            low=np.array([ws[0, 0], ws[1, 0], -vb, -vb, 0.0], dtype=np.float32),
            high=np.array([ws[0, 1], ws[1, 1], vb, vb, phase_max], dtype=np.float32),
            dtype=np.float32,
        )
        self._obs_low = self.observation_space.low.astype(np.float64)
        self._obs_high = self.observation_space.high.astype(np.float64)
        self._lo, self._hi = tuple(ws[:, 0].tolist()), tuple(ws[:, 1].tolist())
        self._lead = tuple(np.broadcast_to(self._lead, (2,)).tolist())
        self._axes_rows = (tuple(map(float, self.frame.x_axis)), tuple(map(float, self.frame.y_axis)))
        self._origin_xyz = tuple(map(float, self.frame.origin))
        self._inv_scale = 1.0 / self.frame.scale
        self.demo_index = self.task.train_indices[0] if self._demo is None else self._demo
        self._reference = self.task.all_demos[self.demo_index]
        self._ref_duration = self._reference.duration
        self._p = np.zeros(2)
        self._v = (0.0, 0.0)
        self._camera: rendering.Camera | None = None
        if render_mode is not None:
            half = 0.5 * (ws[:, 1] - ws[:, 0]) * self.frame.scale
            centre = self.frame.to_world(ws.mean(axis=1))
            self.sim.add_visual_box(
                (half[1], half[0], 0.001), centre - np.array([0, 0, 0.004]), (0.96, 0.96, 0.93, 1.0)
            )

    # -- task-frame conversion of the arm's state --------------------------------------------------
    def _read_state(self) -> None:
        # Plain float arithmetic: for 3-vectors it is several times cheaper than numpy calls.
        (pos, vel), k = self.robot.ee_state(), self._inv_scale
        (x0, x1, x2), (y0, y1, y2) = self._axes_rows
        dx, dy, dz = pos[0] - self._origin_xyz[0], pos[1] - self._origin_xyz[1], pos[2] - self._origin_xyz[2]
        self._p = np.array(((x0 * dx + x1 * dy + x2 * dz) * k, (y0 * dx + y1 * dy + y2 * dz) * k))
        vx, vy, vz = vel
        self._v = ((x0 * vx + x1 * vy + x2 * vz) * k, (y0 * vx + y1 * vy + y2 * vz) * k)

    def _obs(self) -> np.ndarray:
        p, v = self._p, self._v
        o = np.array((p[0], p[1], v[0], v[1], self._k * self.control_dt / self._ref_duration))
        np.minimum(np.maximum(o, self._obs_low, out=o), self._obs_high, out=o)
        return o.astype(np.float32)

    def _world(self, x: float, y: float) -> tuple[float, float, float]:
        """World point (m) of the task point ``(x, y)``."""
        (x0, x1, x2), (y0, y1, y2) = self._axes_rows
        o, s = self._origin_xyz, self.frame.scale
        return (o[0] + s * (x * x0 + y * y0), o[1] + s * (x * x1 + y * y1), o[2] + s * (x * x2 + y * y2))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        options = options or {}
        demo = options.get("demo", self._demo)
        self.demo_index = self.task.choose(demo, self.np_random)
        self._reference = self.task.all_demos[self.demo_index]
        self._ref_duration = self._reference.duration
        start = self.task.start(self._reference, self.start_noise, self.np_random)
        q = self.robot.solve_ik(self.frame.to_world(start))
        self.robot.reset(q)
        self._read_state()
        self._setpoint = tuple(self._p.tolist())
        self._k = 0
        self._holding = False
        self._score.begin(self._p, self._reference, self.control_dt, self.max_steps)
        if self.sim.gui:
            self._draw_reference_gui()
            self._last_wall = time.perf_counter()
        d = self._p - self.goal
        return self._obs(), {
            "distance_to_goal": float(np.sqrt(d @ d)),
            "demo": self.demo_index,
            "is_success": False,
        }

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a0, a1 = self._check_action(action).tolist()
        t = self._k * self.control_dt
        if self._hold_active(t):
            if not self._holding:
                self._holding = True
                self._hold_q = self.robot.joint_state()[0]
                self.robot.command(self._hold_q)
        else:
            p0, p1 = self._p.tolist()
            if self._holding:
                self._holding = False
                self._setpoint = (p0, p1)
            ms, dt = self.max_speed, self.control_dt
            v0, v1 = a0 * ms, a1 * ms
            pert = self.perturbation
            if pert is not None and pert.velocity is not None and pert.active(t):
                v0, v1 = v0 + pert.velocity[0], v1 + pert.velocity[1]
            (lo0, lo1), (hi0, hi1), (l0, l1) = self._lo, self._hi, self._lead
            # Integrate, clamp to the workspace box, then keep within the anti-windup lead of the arm.
            s0 = min(max(min(max(self._setpoint[0] + v0 * dt, lo0), hi0), p0 - l0), p0 + l0)
            s1 = min(max(min(max(self._setpoint[1] + v1 * dt, lo1), hi1), p1 - l1), p1 + l1)
            self._setpoint = (s0, s1)
            self.robot.command(self.robot.ik(self._world(s0, s1)))
        self.sim.step()
        self._read_state()
        reward, terminated, truncated, info = self._finish_step(self._p)
        if self.sim.gui:
            self._draw_step_gui()
            self._sleep_to_real_time()
        return self._obs(), reward, terminated, truncated, info

    # -- rendering ---------------------------------------------------------------------------------
    def _draw_reference_gui(self) -> None:
        for item in self._debug_items:
            self.sim.removeUserDebugItem(item)
        self._debug_items = []
        pts = self.frame.to_world(self._reference.pos[:: max(1, len(self._reference.pos) // 100)])
        for a, b in zip(pts[:-1], pts[1:], strict=True):
            self._debug_items.append(
                self.sim.addUserDebugLine(a, b, np.array(rendering.REFERENCE_RGB) / 255, 2)
            )

    def _draw_step_gui(self) -> None:
        path = self._score.path
        a, b = self.frame.to_world(path[self._k - 1]), self.frame.to_world(path[self._k])
        self._debug_items.append(self.sim.addUserDebugLine(a, b, np.array(rendering.PATH_RGB) / 255, 3))

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``(H, W, 3)`` uint8 top view with the reference and executed paths drawn."""
        if self.render_mode != "rgb_array":
            return None
        if self._camera is None:
            w, h = self._render_size
            target = self.frame.to_world(self.workspace.mean(axis=1))
            up = np.asarray(self.frame.y_axis)
            self._camera = rendering.Camera.look_at(
                target + 1.25 * self.frame.normal, target, up, w, h, fov=30
            )
        cam = self._camera
        img = self.sim.camera_image(cam.width, cam.height, cam.view, cam.projection)
        ref_px, ref_ok = cam.project(self.frame.to_world(self._reference.pos))
        rendering.draw_polyline(img, ref_px, rendering.REFERENCE_RGB, 3, ref_ok)
        path_px, path_ok = cam.project(self.frame.to_world(self._score.path[: self._k + 1]))
        rendering.draw_polyline(img, path_px, rendering.PATH_RGB, 2, path_ok)
        goal_px, _ = cam.project(self.frame.to_world(self.goal))
        rendering.draw_marker(img, goal_px[0], rendering.GOAL_RGB, 4)
        return img


class JointReshapeEnv(_ArmEnv):
    """Move the arm's 7 joints from a start to a goal along the paper's reshaped joint-space reference.

    ## Description
    The high-dimensional experiment of Saveriano & Lee (IROS 2018, Sec. V-C) on a simulated 7-DoF arm.
    The original motion is ``qdot = gain (q_goal - q)`` (gain 3). The demonstration is a straight line
    in joint space from the DS state at 0.25 s to that state + 20 deg per joint, over [0.25, 1.25] s
    (``rds_gym.data.synthetic.offset_line_demonstration``). The reference the arm is scored against is
    the whole point-to-point motion: the DS until 0.25 s, the demonstrated line until 1.25 s, then the
    DS from the line's end to the goal for 2.5 s (3.75 s in total; see
    :mod:`rds_gym.envs.tasks.joint_reshape`). Angles are radians.

    ## Action Space
    ``Box(-1, 1, (7,), float32)``: joint velocities in units of ``max_speed`` (default 2 rad/s, above
    the reference's peak 1.83 rad/s and below the Panda's smallest limit 2.175 rad/s). Out-of-range
    actions are clipped; NaN or inf raise ``ValueError``. The velocities are integrated into joint
    position set-points (clipped to the joint limits, kept within two full-speed steps of the arm) that
    the position-controlled joints track.

    ## Observation Space
    ``Box((15,), float32)``: joint positions (rad, bounds: the joint limits), joint velocities (rad/s,
    ±3 max_speed) and the phase, elapsed time / reference duration, in ``[0, max_steps·dt / 3.75 s]``.
    Values are clipped to the bounds.

    ## Rewards
    As in :class:`LasaDrawEnv`, in joint space: ``-A(q_k, q_k+1, r_k+1, r_k) / area_scale`` per step
    (the 7-D tetragon area of :func:`rds_gym.metrics.segment_areas`; ``area_scale`` = 0.01 rad²),
    ``+success_bonus`` (10) on reaching the goal, ``-distance_penalty * |q - q_goal|`` (10 per rad) on
    truncation.

    ## Starting State
    ``start`` plus uniform noise in ``[-start_noise, start_noise]`` rad per joint, at rest, set exactly.

    ## Episode End
    - Termination: ``|q - q_goal| <= goal_tolerance`` (0.01 rad, Euclidean over the 7 joints).
    - Truncation: ``max_steps`` (default 300 = 7.5 s, twice the reference), also the registered
      ``max_episode_steps``.

    ``info`` as in :class:`LasaDrawEnv`; ``sea`` is against the whole reference (rad²).

    ## Arguments
    ``robot`` (``"panda"`` or ``"kuka_iiwa"``), ``start`` / ``goal`` (rad; default per arm,
    :data:`~rds_gym.envs.tasks.joint_reshape.DEFAULT_START_GOAL_DEG`), ``gain`` (3), ``offset``
    (rad, 20 deg), ``t_window`` ((0.25, 1.25) s), ``tail`` (2.5 s), ``start_noise`` (rad),
    ``max_speed`` (rad/s), ``perturbation`` (as in :class:`LasaDrawEnv`, push velocity in rad/s per
    joint), ``control_dt``, ``n_substeps``, ``max_steps``, ``area_scale``, ``success_bonus``,
    ``distance_penalty``, ``goal_tolerance``, ``render_mode``, ``render_size``.

    ``demonstrations`` (the demonstrated line, radians), ``goal``, ``control_dt``, ``max_speed``,
    ``reference`` and ``gain`` are exposed for demonstration-driven agents.
    """

    def __init__(
        self,
        robot: str = "panda",
        start: Sequence[float] | None = None,
        goal: Sequence[float] | None = None,
        gain: float = 3.0,
        offset: float | Sequence[float] = TWENTY_DEG,
        t_window: tuple[float, float] = (0.25, 1.25),
        tail: float = 2.5,
        start_noise: float = 0.0,
        max_speed: float = JOINT_MAX_SPEED,
        perturbation: Mapping[str, Any] | None = None,
        control_dt: float = CONTROL_DT,
        n_substeps: int = N_SUBSTEPS,
        max_steps: int = JOINT_MAX_STEPS,
        area_scale: float = 0.01,
        success_bonus: float = 10.0,
        distance_penalty: float = 10.0,
        goal_tolerance: float = 0.01,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 480),
    ) -> None:
        model = arm_model(robot)
        default_start, default_goal = default_start_goal(model.name)
        start_q = default_start if start is None else np.asarray(start, dtype=float)
        goal_q = default_goal if goal is None else np.asarray(goal, dtype=float)
        super().__init__(
            dim=len(model.arm_joints),
            robot=model.name,
            max_speed=max_speed,
            start_noise=start_noise,
            perturbation=perturbation,
            control_dt=control_dt,
            n_substeps=n_substeps,
            max_steps=max_steps,
            reward=RewardConfig(area_scale, success_bonus, distance_penalty, goal_tolerance),
            goal=np.zeros(len(model.arm_joints)),
            render_mode=render_mode,
            render_size=render_size,
            base_position=(0.0, 0.0, 0.0),
        )
        try:
            self.task = JointReshapeTask(
                start_q, goal_q, self.robot.lower, self.robot.upper, gain=gain, t_window=t_window,
                offset=offset, tail=tail,
            )  # fmt: skip
        except Exception:
            self.close()
            raise
        self.goal = self.task.goal
        self._score = ReferenceScore(self.goal, self.reward_config)
        self.gain = self.task.gain
        self.start = self.task.start
        self.demonstrations: list[Demonstration] = self.task.demonstrations
        self._reference = self.task.reference
        self._ref_duration = self.task.duration
        n = self.robot.dof
        vb = VELOCITY_BOUND * self.max_speed
        phase_max = self.max_steps * self.control_dt / self._ref_duration
        self.observation_space = spaces.Box(
            low=np.concatenate([self.robot.lower, np.full(n, -vb), [0.0]]).astype(np.float32),
            high=np.concatenate([self.robot.upper, np.full(n, vb), [phase_max]]).astype(np.float32),
            dtype=np.float32,
        )
        self._obs_low = self.observation_space.low.astype(np.float64)
        self._obs_high = self.observation_space.high.astype(np.float64)
        self._q = self.start.copy()
        self._qd = np.zeros(n)
        self._camera: rendering.Camera | None = None
        self._fk_sim: Sim | None = None
        self._fk_arm: Arm | None = None
        self._fk_cache: dict[str, np.ndarray] = {}

    def _obs(self) -> np.ndarray:
        n = self.robot.dof
        o = np.empty(2 * n + 1)
        o[:n] = self._q
        o[n : 2 * n] = self._qd
        o[-1] = self._phase()
        np.clip(o, self._obs_low, self._obs_high, out=o)
        return o.astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        q0 = self.task.start_state(self.start_noise, self.np_random)
        self.robot.reset(q0)
        self._q, self._qd = self.robot.joint_state()
        self._setpoint = self._q.copy()
        self._k = 0
        self._holding = False
        self._score.begin(self._q, self._reference, self.control_dt, self.max_steps)
        self._fk_cache = {}
        if self.sim.gui:
            self._last_wall = time.perf_counter()
        d = self._q - self.goal
        return self._obs(), {"distance_to_goal": float(np.sqrt(d @ d)), "is_success": False}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        a = self._check_action(action)
        t = self._k * self.control_dt
        if self._hold_active(t):
            if not self._holding:
                self._holding = True
                self._hold_q = self._q.copy()
                self.robot.command(self._hold_q)
        else:
            if self._holding:
                self._holding = False
                self._setpoint = self._q.copy()
            sp = self._setpoint + self._command_velocity(a, t) * self.control_dt
            # Clamp into the joint limits, then within the anti-windup lead of the arm.
            np.minimum(np.maximum(sp, self.robot.lower, out=sp), self.robot.upper, out=sp)
            np.minimum(np.maximum(sp, self._q - self._lead, out=sp), self._q + self._lead, out=sp)
            self._setpoint = sp
            self.robot.command(sp)
        self.sim.step()
        self._q, self._qd = self.robot.joint_state()
        reward, terminated, truncated, info = self._finish_step(self._q)
        if self.sim.gui:
            self._sleep_to_real_time()
        return self._obs(), reward, terminated, truncated, info

    def _ee_points(self, q: np.ndarray) -> np.ndarray:
        """End-effector world positions of configurations, computed in a separate kinematics-only client."""
        if self._fk_arm is None:
            self._fk_sim = Sim(gravity=(0.0, 0.0, 0.0))
            self._fk_arm = Arm(self._fk_sim, self.robot.model)
        return self._fk_arm.forward_kinematics(q)

    def render(self) -> np.ndarray | None:
        """``rgb_array``: an ``(H, W, 3)`` uint8 view of the arm with the end-effector paths of the
        reference (light blue) and of the executed motion (red)."""
        if self.render_mode != "rgb_array":
            return None
        if self._camera is None:
            w, h = self._render_size
            self._camera = rendering.Camera.orbit((0.35, 0.0, 0.3), 1.9, 120.0, -35.0, w, h)
        cam = self._camera
        img = self.sim.camera_image(cam.width, cam.height, cam.view, cam.projection)
        if "reference" not in self._fk_cache:
            ref = self._reference.pos
            self._fk_cache["reference"] = self._ee_points(ref[:: max(1, len(ref) // 150)])
        path = self._score.path[: self._k + 1]
        done = self._fk_cache.get("path", np.zeros((0, 3)))
        if len(done) < len(path):
            done = np.concatenate([done, self._ee_points(path[len(done) :])])
            self._fk_cache["path"] = done
        ref_px, ref_ok = cam.project(self._fk_cache["reference"])
        rendering.draw_polyline(img, ref_px, rendering.REFERENCE_RGB, 3, ref_ok)
        path_px, path_ok = cam.project(done[: len(path)])
        rendering.draw_polyline(img, path_px, rendering.PATH_RGB, 2, path_ok)
        return img
