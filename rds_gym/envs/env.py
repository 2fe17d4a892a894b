"""The registered environments: the env core (:class:`~rds_gym.envs.core.ArmTaskEnv`) plus one task each.

``rds_gym/LasaDraw-v0`` (:class:`LasaDrawEnv`) draws a LASA shape with the end effector;
``rds_gym/JointReshape-v0`` (:class:`JointReshapeEnv`) moves the 7 joints along the paper's
joint-space reference. Both reward the negative area swept between the executed and the reference
path, step by step, over the whole reference (an episode succeeds only once the reference has ended),
plus a goal bonus on success and, after the reference has ended, a cost per second away from the goal.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rds_gym.data.synthetic import TWENTY_DEG
from rds_gym.envs.core import CONTROL_DT, N_SUBSTEPS, ArmTaskEnv
from rds_gym.envs.robot import arm_model
from rds_gym.envs.tasks.joint_reshape import T_WINDOW as JOINT_T_WINDOW
from rds_gym.envs.tasks.joint_reshape import JointReshapeTask, default_start_goal
from rds_gym.envs.tasks.lasa_draw import LasaDrawTask
from rds_gym.envs.tasks.scoring import RewardConfig

__all__ = ["CONTROL_DT", "N_SUBSTEPS", "JointReshapeEnv", "LasaDrawEnv"]

_LASA, _JOINT = LasaDrawTask.DEFAULT_REWARD, JointReshapeTask.DEFAULT_REWARD


class LasaDrawEnv(ArmTaskEnv):
    """Draw a LASA handwriting shape with the arm's end effector.

    ## Description
    A Franka Panda (or a KUKA iiwa) holds its tool pointing straight down over a horizontal plane in
    front of it (the task frame, :class:`~rds_gym.envs.frame.TaskFrame`: z = 0.25 m, the shape's goal
    0.46 m in front of the base). A LASA shape (Khansari-Zadeh & Billard's handwriting data, as used by
    Saveriano & Lee, IROS 2018) is to be traced from the start of one of its demonstrations to the
    goal, the dataset origin. Everything the agent sees is in the dataset's units, millimetres and mm/s;
    one dataset mm is :data:`~rds_gym.envs.frame.METRES_PER_UNIT` = 5 mm in the world (the only scale).

    ## Action Space
    ``Box(-1, 1, (2,), float32)``: the end-effector velocity in the plane, per axis, in units of
    ``max_speed`` (default 100 mm/s, 1.4 x the fastest LASA demonstration's 71.3 mm/s). Actions outside
    ``[-1, 1]`` are clipped to it (same effect as the clipped action); NaN or inf raise ``ValueError``.
    The velocity is integrated into a position set-point (clamped to the workspace box ``[-60, 60]``
    mm per axis and kept within four full-speed steps of the arm), which inverse kinematics with a
    fixed orientation turns into joint targets for the arm's position-controlled joints.

    ## Observation Space
    ``Box((5,), float32)``: ``[x, y, vx, vy, phase]``.

    | index | observation | unit | bounds |
    |-------|-------------|------|--------|
    | 0, 1 | end-effector position in the task frame | mm | [-60, 60] (the workspace box) |
    | 2, 3 | end-effector velocity in the task frame | mm/s | ±3 max_speed |
    | 4 | phase: elapsed time / guide duration | - | [0, max_steps·dt / shortest of the 7 demos] |

    The **guide** is the demonstration the observation follows. By default
    (``reference_source="training"``) it is the training demonstration (one of ``demos``) whose start is
    nearest the episode's start: an agent never observes a demonstration it did not learn from, so a
    held-out or offset start is scored against a demonstration no agent sees. With
    ``reference_source="scored"`` the guide is the scored demonstration itself (the benchmark's
    *new demonstration* track, where each episode's demonstration is handed to every agent).
    With ``reference_offsets=(o_1, .., o_n)`` (for learned agents: what DS agents are given), ``2n``
    more entries follow: ``g_{k+o_i} - p_k`` for each offset, the time-aligned guide ``o_i`` steps
    ahead (held at its last point after its end) relative to the position, in mm, bounds ±120 (the
    workspace's width). E.g. ``(0, 5, 10, 20)``: now and 0.125 / 0.25 / 0.5 s ahead.

    Values are clipped to the bounds (``info`` and the recorded path are not).

    ## Rewards
    With ``p_k`` the end-effector position after step ``k`` and ``r_k`` the reference demonstration
    at time ``k·dt`` (linear interpolation; its last point once it has ended, at step
    ``K = ceil(duration / dt)``), step ``k`` (from ``p_k-1`` to ``p_k``) gives

    ``-A(p_k-1, p_k, r_k, r_k-1) / area_scale``  (``area_scale`` = 100 mm² by default)
    ``+ success_bonus``  on the successful step (10, see *Episode End*)
    ``- distance_penalty · |p_k - goal| · dt``  if ``k >= K`` and ``|p_k - goal| > goal_tolerance``

    where ``A`` is the tetragon area of :func:`rds_gym.metrics.segment_areas` and
    ``distance_penalty`` = 0.1 per mm and second. The area terms of an episode sum to
    ``-swept_error_area(path, aligned_reference, resample=None) / area_scale``, and since an episode
    cannot end successfully before ``K`` the aligned reference always holds the *whole* demonstration:
    a motion that reaches the goal early waits there and pays, step by step, for the part of the
    reference it skipped (a straight dash to the goal scores below tracing the demonstration). The
    last term charges lingering away from the goal after the reference has ended, per second, the
    same at every step: there is no one-off truncation penalty, so bootstrapping the value through a
    truncation is consistent. ``info["area"]`` is the step's area (mm²).

    ## Starting State
    The end effector at the first point of a demonstration plus uniform noise in
    ``[-start_noise, start_noise]`` mm per axis, at rest. The demonstration is ``reset(options={"demo":
    i})``'s ``i``, else the ``demo`` argument, else one drawn with the reset's seed from ``demos``;
    ``info["demo"]`` says which. The joints are set exactly (IK solved from a fixed rest configuration,
    then ``resetJointState`` with zero velocities), so a seeded reset is reproducible bit for bit.
    ``reset(options={"start": (x, y)})`` starts at that point (mm) instead, plus the start noise,
    still scored against the chosen demonstration (the benchmark's offset starts); it must be two
    finite numbers inside the workspace. ``reset`` accepts no other option: unknown keys, a
    non-integer index or a bad start raise ``ValueError`` / ``TypeError``.

    ## Episode End
    - Termination (success): the first step ``k >= K`` (the reference has ended) at which the end
      effector is within ``goal_tolerance`` (1 mm) of the goal; ``info["is_success"]`` is then
      ``True`` (on every other step ``False``). Passing through the goal earlier does not end the
      episode: success means being at the goal when the demonstration is, or as soon after as possible.
    - Truncation: after ``max_steps`` control steps (default 700 = 17.5 s, twice the longest
      demonstration) without success. The time limit is ``spec.max_episode_steps`` of the
      registration and the environment's own ``max_steps`` alike; change it with
      ``rds_gym.envs.make(id, max_steps=N)`` (see :mod:`rds_gym.envs`). If the reference is longer
      than ``max_steps`` every episode is truncated.

    At the end ``info`` also holds ``sea`` (the paper's SEA of the whole path against the reference
    demonstration, path re-sampling, mm²), ``path`` (the executed positions ``(k+1, 2)``) and
    ``reference`` (the aligned reference ``r_0..r_k``). Every step's ``info`` has ``is_success``,
    ``distance_to_goal`` (mm) and ``area``. Once an episode has ended, ``step`` raises
    ``gymnasium.error.ResetNeeded`` until ``reset`` (so the bonus is paid once);
    after ``close``, ``step``, ``reset`` and ``render`` raise ``RuntimeError``.

    ## Arguments
    - ``shape``: a name from ``rds_gym.data.lasa.NAMES`` (default ``"GShape"``); unknown names raise
      ``ValueError`` listing the valid ones.
    - ``demo``: index 0..6 of the demonstration every episode starts from and is scored against, or
      ``None`` (default) to draw one from the training demonstrations at each reset.
    - ``demos``: indices of the training demonstrations (default all 7), e.g. to hold some out.
    - ``n_points``: sub-sample the demonstrations to this many points (2..1000; default: all 1000).
    - ``start_noise``: start perturbation in mm (>= 0, default 0).
    - ``max_speed``: mm/s per action unit (> 0, default 100).
    - ``perturbation``: ``None``, ``{"kind": "push", "start": s, "duration": s, "velocity": (vx, vy)}``
      (mm/s added to the commanded velocity during the interval) or
      ``{"kind": "hold", "start": s, "duration": s}`` (the arm is held where it is, actions ignored).
    - ``robot``: a name in :data:`rds_gym.envs.robot.ROBOTS`, ``"panda"`` (default) or ``"kuka_iiwa"``.
    - ``control_dt`` (0.025 s), ``n_substeps`` (6 physics steps per control step).
    - ``max_steps``, ``area_scale``, ``success_bonus``, ``distance_penalty``, ``goal_tolerance``: above.
    - ``reference_offsets``: ``None`` (default) or distinct step offsets in ``[0, 1000]`` of the
      reference points added to the observation (above).
    - ``reference_source``: ``"training"`` (default) or ``"scored"``: which demonstration the
      observation's reference points and phase follow (above).
    - ``render_mode``: ``None``, ``"rgb_array"`` (headless TinyRenderer image with the reference in
      light blue, the executed path in red, the goal in green) or ``"human"`` (PyBullet GUI, real time;
      without a display it logs a warning and runs headless). ``render_size``: ``(width, height)``.

    ## For agents
    ``env.unwrapped.task_spec`` (:class:`~rds_gym.envs.spec.TaskSpec`; or
    ``rds_gym.envs.task_spec(env)``) has everything a demonstration-driven agent needs: all 7
    demonstrations and the training indices, goal, frame, ``control_dt``, ``max_speed``, ``max_steps``,
    the observation layout. The attributes ``demonstrations`` (the training ones), ``goal``,
    ``control_dt``, ``max_speed`` and ``frame`` are shortcuts to it; a policy producing velocities ``v``
    in mm/s acts with ``v / max_speed``.
    """

    TASK = LasaDrawTask
    """The task class (its defaults, perturbation scales)."""

    def __init__(
        self,
        shape: str = "GShape",
        demo: int | None = None,
        start_noise: float = 0.0,
        max_speed: float = LasaDrawTask.DEFAULT_MAX_SPEED,
        perturbation: Mapping[str, Any] | None = None,
        robot: str = "panda",
        demos: Sequence[int] | None = None,
        n_points: int | None = None,
        control_dt: float = CONTROL_DT,
        n_substeps: int = N_SUBSTEPS,
        max_steps: int = LasaDrawTask.DEFAULT_MAX_STEPS,
        area_scale: float = _LASA.area_scale,
        success_bonus: float = _LASA.success_bonus,
        distance_penalty: float = _LASA.distance_penalty,
        goal_tolerance: float = _LASA.goal_tolerance,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 480),
        reference_offsets: Sequence[int] | None = None,
        reference_source: str = "training",
    ) -> None:
        reward = RewardConfig(area_scale, success_bonus, distance_penalty, goal_tolerance)
        task = LasaDrawTask(shape, demo=demo, demos=demos, n_points=n_points, reward=reward)
        super().__init__(
            task, robot, max_speed, start_noise, perturbation, control_dt, n_substeps, max_steps,
            render_mode, render_size, reference_offsets, reference_source,
        )  # fmt: skip
        self.shape: str = task.shape
        self.workspace: np.ndarray = task.workspace.copy()
        """Task-frame box ``(2, 2)`` (mm, rows x and y) the set-point is clamped to."""


class JointReshapeEnv(ArmTaskEnv):
    """Move the arm's 7 joints from a start to a goal along the paper's reshaped joint-space reference.

    ## Description
    The high-dimensional experiment of Saveriano & Lee (IROS 2018, Sec. V-C) on a simulated 7-DoF arm.
    The original motion is ``qdot = gain (q_goal - q)`` (gain 3): a straight line in joint space.
    Each of seven demonstrations (from seven starts on a small circle, 0-2 the training ones) is the
    paper's straight line of +20 deg per joint traversed in 1 s from its start, handed over smoothly to
    the original DS, which takes it to the goal (3.5 s in all;
    ``rds_gym.data.synthetic.via_line_demonstration``; the design and its reasons are in
    :mod:`rds_gym.envs.tasks.joint_reshape`). An episode is scored against its start's own motion.
    Angles are radians.

    ## Action Space
    ``Box(-1, 1, (7,), float32)``: joint velocities in units of ``max_speed`` (default 2 rad/s, above
    the references' peak 1.14 rad/s and below the Panda's smallest limit 2.175 rad/s). Out-of-range
    actions are clipped; NaN or inf raise ``ValueError``. The velocities are integrated into joint
    position set-points (clipped to the joint limits, kept within four full-speed steps of the arm)
    that the position-controlled joints track.

    ## Observation Space
    ``Box((15,), float32)``: joint positions (rad, bounds: the joint limits), joint velocities (rad/s,
    ±3 max_speed) and the phase, elapsed time / reference duration, in ``[0, max_steps·dt / 3.5 s]``;
    with ``reference_offsets`` (as in :class:`LasaDrawEnv`) 7 more entries per offset, ``r_{k+o} - q_k``
    (rad, bounds ± the joint range). Values are clipped to the bounds.

    ## Rewards
    As in :class:`LasaDrawEnv`, in joint space, with ``K = 140`` (the 3.5 s references):
    ``-A(q_k-1, q_k, r_k, r_k-1) / area_scale`` per step (the 7-D tetragon area of
    :func:`rds_gym.metrics.segment_areas`; ``area_scale`` = 0.01 rad²), ``+success_bonus`` (10) on the
    successful step, and ``-distance_penalty · |q_k - q_goal| · dt`` (10 per rad and second) on every
    step ``k >= K`` that ends outside the goal tolerance. No one-off truncation penalty.

    ## Starting State
    The start of a demonstration plus uniform noise in ``[-start_noise, start_noise]`` rad per joint, at
    rest, set exactly. The demonstration is ``reset(options={"demo": i})``'s ``i`` (0-6), else one of the
    training ones 0-2 drawn with the reset's seed; ``info["demo"]`` says which. ``reset(options={"start":
    q})`` starts at the configuration ``q`` (7 finite angles inside the joint limits) instead. ``demo``
    and ``start`` are the only options accepted (as in :class:`LasaDrawEnv`, unknown keys or other
    values raise).

    ## Episode End
    - Termination (success): the first step ``k >= K`` (the reference has ended) with
      ``|q - q_goal| <= goal_tolerance`` (0.27 rad, Euclidean over the 7 joints: what the arm holds
      under the exploration noise a learned agent starts with, see
      :data:`rds_gym.envs.tasks.joint_reshape.GOAL_TOLERANCE`).
    - Truncation: after ``max_steps`` (default 300 = 7.5 s, more than twice the reference) without success;
      ``spec.max_episode_steps`` is the same limit (as in :class:`LasaDrawEnv`).

    ``info`` as in :class:`LasaDrawEnv`; ``sea`` is against the whole reference (rad²). Stepping after
    the end raises ``gymnasium.error.ResetNeeded``; a closed environment raises ``RuntimeError``.

    ## Arguments
    ``robot`` (a name in :data:`rds_gym.envs.robot.ROBOTS`: ``"panda"`` or ``"kuka_iiwa"``),
    ``start`` / ``goal`` (rad; default per arm, ``JointReshapeTask.START_GOAL_DEG``),
    ``gain`` (3), ``offset`` (rad, 20 deg), ``t_window`` ((0, 1) s), ``tail`` (2.5 s),
    ``start_noise`` (rad), ``max_speed`` (rad/s), ``perturbation`` (as in :class:`LasaDrawEnv`, push
    velocity in rad/s per joint), ``control_dt``, ``n_substeps``, ``max_steps``, ``area_scale``,
    ``success_bonus``, ``distance_penalty``, ``goal_tolerance``, ``reference_offsets`` (above),
    ``render_mode`` (``"rgb_array"``: the
    arm with the end-effector paths of the reference and of the executed motion), ``render_size``.

    ## For agents
    ``env.unwrapped.task_spec`` (:class:`~rds_gym.envs.spec.TaskSpec`): the seven demonstrations,
    references and starts, the goal, ``ds_gain`` (the original motion's gain), ``control_dt``,
    ``max_speed``, the observation layout. ``demonstrations``, ``goal``, ``control_dt``, ``max_speed``,
    ``reference``, ``gain`` and ``start`` (the centre start, demonstration 6's) are shortcuts.
    """

    TASK = JointReshapeTask
    """The task class (its defaults, perturbation scales)."""

    def __init__(
        self,
        robot: str = "panda",
        start: Sequence[float] | None = None,
        goal: Sequence[float] | None = None,
        gain: float = 3.0,
        offset: float | Sequence[float] = TWENTY_DEG,
        t_window: tuple[float, float] = JOINT_T_WINDOW,
        tail: float = 2.5,
        start_noise: float = 0.0,
        max_speed: float = JointReshapeTask.DEFAULT_MAX_SPEED,
        perturbation: Mapping[str, Any] | None = None,
        control_dt: float = CONTROL_DT,
        n_substeps: int = N_SUBSTEPS,
        max_steps: int = JointReshapeTask.DEFAULT_MAX_STEPS,
        area_scale: float = _JOINT.area_scale,
        success_bonus: float = _JOINT.success_bonus,
        distance_penalty: float = _JOINT.distance_penalty,
        goal_tolerance: float = _JOINT.goal_tolerance,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 480),
        reference_offsets: Sequence[int] | None = None,
        reference_source: str = "training",
    ) -> None:
        model = arm_model(robot)
        default_start, default_goal = default_start_goal(model)
        reward = RewardConfig(area_scale, success_bonus, distance_penalty, goal_tolerance)
        task = JointReshapeTask(
            default_start if start is None else start, default_goal if goal is None else goal,
            gain=gain, t_window=t_window, offset=offset, tail=tail, reward=reward,
        )  # fmt: skip
        super().__init__(
            task, model, max_speed, start_noise, perturbation, control_dt, n_substeps, max_steps,
            render_mode, render_size, reference_offsets, reference_source,
        )  # fmt: skip
        self.gain: float = task.gain
        """The original motion's gain (``task_spec.ds_gain``)."""
        self.start: np.ndarray = task.start.copy()
        """The centre start configuration (rad, ``task_spec.starts[6]``; demonstrations 0-5 start on a circle
        around it)."""
