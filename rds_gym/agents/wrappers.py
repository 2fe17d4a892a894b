"""Gymnasium wrappers for the learned baselines: the residual-RL action map and training-only shaping.

- :class:`ResidualDSAction` (``residual-ppo``): the policy outputs a correction ``a_res`` in ``[-1, 1]``
  that is added to the base dynamical system's velocity, in action units, before the environment's clip::

      a_env = clip(f(x) / max_speed + scale * a_res, -1, 1),     f(x) = -gain (x - goal)

  ``f`` is :class:`rds_gym.ds.LinearDS` in the task's units (mm for ``LasaDraw-v0``, rad for
  ``JointReshape-v0``), the same base system the RDS agent reshapes. With ``a_res = 0`` the wrapped
  environment *is* the base DS in closed loop, so training starts from a policy that already reaches
  the goal. ``scale`` bounds how far the correction can move the command (``scale = 1``: a full
  ``max_speed`` per axis). With ``clip_base=True`` the DS's command is clipped to ``[-1, 1]`` first
  (what the environment would execute for the bare DS): far from the goal ``f(x) / max_speed`` is
  up to 1.8 per axis, and unclipped it would swallow a correction of ``scale`` < 0.8 entirely.
- :class:`RDSResidualAction` (``rds-residual-ppo`` / ``rds-residual-sac``): residual RL on the fitted
  Linear+RDS model itself, the DS agent of the bench's Linear+RDS row (:class:`RDSResidualMap`)::

      a_env = clip(b(x, s) + authority * clip(a_res, -1, 1), -1, 1)

  where ``b(x, s)`` is the action the :class:`~rds_gym.agents.ds_agent.DSAgent` takes when it acts
  alone (its velocity over ``max_speed``, clipped to ``[-1, 1]``, at its own clock state ``s``), so
  with ``a_res = 0`` every rollout is the Linear+RDS agent's, and the correction moves each axis of
  the command by at most ``authority`` (:data:`AUTHORITY`) of the speed limit.
- :class:`PotentialShaping` (training only, never used to evaluate): adds the potential-based term
  ``F = gamma * Phi(s') - Phi(s)`` of Ng, Harada & Russell (ICML 1999) with ``Phi(s) = -weight *
  |x - goal| / distance_scale``, and ``Phi = 0`` at a terminal (goal-reached) state, so the optimal
  policies of the shaped and the plain task coincide.

What a wrapper needs of the task (goal, units, slices of the observation, references) is read from
its :class:`~rds_gym.envs.spec.TaskSpec` (:func:`rds_gym.envs.task_spec`), the one view of it.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rds_gym import validation
from rds_gym.ds import LinearDS
from rds_gym.envs import task_spec
from rds_gym.envs.tasks.scoring import aligned_reference


class ResidualMap:
    """``a_env = clip(f(x) / max_speed + scale * clip(a_res, -1, 1), -1, 1)``, ``f = LinearDS(gain, goal)``.

    Shared by the training wrapper and the trained agent, so both compose actions identically.
    Works on one observation ``(n_obs,)`` or a batch ``(N, n_obs)``.
    """

    def __init__(
        self,
        gain: float,
        scale: float,
        goal: np.ndarray,
        max_speed: float,
        position_slice: slice,
        clip_base: bool = False,
    ) -> None:
        if not isinstance(clip_base, bool):
            raise TypeError(f"clip_base must be a bool, got {clip_base!r}")
        self.clip_base = clip_base
        self.gain = validation.positive("gain", gain)
        self.scale = validation.positive("scale", scale)
        self.max_speed = validation.positive("max_speed", max_speed)
        self.goal = validation.finite_array("goal", goal, ndim=1)
        self.position_slice = position_slice
        self.ds = LinearDS(self.gain, goal=self.goal)

    def base_action(self, obs: np.ndarray) -> np.ndarray:
        """The base DS's velocity in action units, ``f(x) / max_speed`` (clipped if ``clip_base``)."""
        obs = np.asarray(obs, dtype=float)
        x = obs[..., self.position_slice]
        base = -self.gain * (x - self.goal) / self.max_speed
        return np.clip(base, -1.0, 1.0) if self.clip_base else base

    def __call__(self, obs: np.ndarray, residual: np.ndarray) -> np.ndarray:
        r = np.clip(np.asarray(residual, dtype=float), -1.0, 1.0)
        return np.clip(self.base_action(obs) + self.scale * r, -1.0, 1.0).astype(np.float32)

    def to_config(self) -> dict[str, Any]:
        return {
            "gain": self.gain,
            "scale": self.scale,
            "goal": self.goal.tolist(),
            "max_speed": self.max_speed,
            "position_slice": [self.position_slice.start, self.position_slice.stop],
            "clip_base": self.clip_base,
        }

    @classmethod
    def from_config(cls, cfg: dict[str, Any]) -> ResidualMap:
        start, stop = cfg["position_slice"]
        return cls(
            cfg["gain"], cfg["scale"], np.asarray(cfg["goal"]), cfg["max_speed"], slice(start, stop),
            bool(cfg.get("clip_base", False)),
        )  # fmt: skip


AUTHORITY = 0.25
"""The correction's authority over the RDS agent's command: a quarter of the speed limit per axis.

Chosen from principle, never against a score. The residual is a correction of a skill that already
reaches the goal along the demonstrations, not a second controller: the LASA demonstrations move at
about a third of the speed limit (the median speed of demonstrations 0-2 is 0.31-0.35 ``max_speed`` on
Sshape), so a quarter of the limit per axis is enough to bend the command well off the reshaped DS's
path or to speed it up or slow it down by most of a demonstration's pace, but a correction can never
reverse or stop an axis of the command that moves faster than a quarter of the limit: where the
reshaped DS moves with purpose, its direction of travel is kept. (Near the goal, where the DS's
command goes to zero, the correction alone can move the arm at up to this speed; the environment's
reward charges that.)"""


class RDSResidualMap:
    """``a_env = clip(b(x, s) + authority * clip(a_res, -1, 1), -1, 1)``; ``b`` is a fitted DS agent.

    ``base`` is a :class:`~rds_gym.agents.ds_agent.DSAgent` (the bench's Linear+RDS row fits it with
    :func:`fit_rds_base`), ``b(x, s)`` its action at the positions of the observations and its own
    generator state ``s`` (RDS: the clock), exactly as when it acts alone (:meth:`DSAgent.act`). The
    map holds no per-episode state: :meth:`compose` takes ``s`` and returns the advanced one, as
    stable-baselines3's ``predict`` passes a recurrent state, so one map serves the training
    environments and the saved agent alike. Works on one observation ``(n_obs,)`` or a batch
    ``(N, n_obs)``.
    """

    stateful = True
    """Its :meth:`compose` carries the base's state (the plain :class:`ResidualMap` has none)."""
    FILE = "residual_base.npz"
    """Where a saved learned agent keeps the fitted base (a DS agent file, rds-gym's safe format)."""
    KIND = "rds"

    def __init__(self, base: Any, authority: float = AUTHORITY) -> None:
        from rds_gym.agents.ds_agent import DSAgent

        if not isinstance(base, DSAgent):
            raise TypeError(f"base must be a fitted DSAgent, got {type(base).__name__}")
        self.base = base
        self.authority = validation.in_range("authority", authority, 0.0, 1.0)
        if self.authority == 0.0:
            raise ValueError("authority must be in (0, 1], got 0 (no correction at all)")

    @property
    def method(self) -> str | None:
        return self.base.method

    def base_action(
        self, obs: np.ndarray, state: np.ndarray | None = None, episode_start: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """The DS agent's actions ``(N, dim)`` at the observations' positions, and its advanced state."""
        obs2 = np.atleast_2d(np.asarray(obs, dtype=float))
        return self.base.act(obs2[:, self.base.spec.position_slice], state, episode_start)

    def compose(
        self,
        obs: np.ndarray,
        residual: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The environment actions (the shape of ``residual``) and the base's advanced state."""
        base, new_state = self.base_action(obs, state, episode_start)
        r = np.clip(np.asarray(residual, dtype=float), -1.0, 1.0)
        if r.size != base.size:
            raise ValueError(f"residual must have {base.size} entries (one per axis and row), got {r.shape}")
        action = np.clip(base + self.authority * r.reshape(base.shape), -1.0, 1.0).astype(np.float32)
        return action.reshape(r.shape), new_state

    def to_config(self) -> dict[str, Any]:
        return {"kind": self.KIND, "method": self.method, "authority": self.authority}

    def files(self) -> dict[str, bytes]:
        """The files a saved agent holds for this map: the fitted base as a DS agent file."""
        import tempfile
        from pathlib import Path

        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / self.FILE
            self.base.save(path)
            return {self.FILE: path.read_bytes()}

    @classmethod
    def load(cls, cfg: dict[str, Any], directory: Any) -> RDSResidualMap:
        """The map saved in ``directory`` (its :data:`FILE`, read by
        :meth:`~rds_gym.agents.ds_agent.DSAgent.load`: no pickle, nothing imported)."""
        from pathlib import Path

        from rds_gym.agents.ds_agent import DSAgent

        if cfg.get("kind") != cls.KIND:
            raise ValueError(f"not an RDS residual map: kind {cfg.get('kind')!r}")
        base = DSAgent.load(Path(directory) / cls.FILE)
        if base.method != cfg.get("method"):
            raise ValueError(f"the saved base is {base.method!r}, the agent records {cfg.get('method')!r}")
        return cls(base, cfg["authority"])


def fit_rds_base(spec: Any, method: str = "Linear+RDS") -> Any:
    """The DS agent of the bench's ``method`` row (:func:`rds_gym.agents.ds_settings.fit_bench_agent`:
    the training demonstrations 0-2, the settings the bench fits every DS job with)."""
    from rds_gym.agents.ds_settings import fit_bench_agent

    return fit_bench_agent(spec, method)


class RDSResidualAction(gym.Wrapper):
    """Residual RL on a fitted DS agent (default Linear+RDS): the action is a correction of its command.

    Parameters
    ----------
    env : an rds_gym environment (or a wrapper of one).
    method : the registered method of the base (default ``"Linear+RDS"``).
    authority : the correction's weight in action units (default :data:`AUTHORITY`).
    base : an already fitted :class:`~rds_gym.agents.ds_agent.DSAgent` for this environment (training
        fits one for all its environments); ``None`` fits it here (:func:`fit_rds_base`).

    The base keeps its own clock state through the episode, reset at each ``reset``; the action space
    is ``Box(-1, 1, (dim,))``; the observation is unchanged.
    """

    def __init__(
        self, env: gym.Env, method: str = "Linear+RDS", authority: float = AUTHORITY, base: Any = None
    ) -> None:
        super().__init__(env)
        spec = task_spec(env)
        if base is None:
            base = fit_rds_base(spec, method)
        elif base.method != method:
            raise ValueError(f"base is a {base.method!r} agent, the wrapper was asked for {method!r}")
        base.check_compatible(spec.env_id, spec.shape)
        self.residual = RDSResidualMap(base, authority)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(spec.dim,), dtype=np.float32)
        self._last_obs: np.ndarray | None = None
        self._state: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = np.asarray(obs)
        self._state = None  # the base starts its clock at the first step's position, as when alone
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        a = validation.finite_array("action", action)
        start = np.array([self._state is None])
        command, self._state = self.residual.compose(self._last_obs, a, self._state, start)
        obs, reward, terminated, truncated, info = self.env.step(command)
        self._last_obs = np.asarray(obs)
        return obs, reward, terminated, truncated, info


class ResidualDSAction(gym.Wrapper):
    """Residual RL on the base DS: the agent's action is a correction to ``f(x) / max_speed``.

    Parameters
    ----------
    env : an rds_gym environment (or a wrapper of one).
    gain : gain of the base DS ``f(x) = -gain (x - goal)`` (1/s; default 3, the paper's ``xdot = -3x``).
    scale : weight of the correction in action units (default 0.5: at most half of ``max_speed``
        per axis added to or taken from the DS's command).
    clip_base : clip the DS's command to ``[-1, 1]`` before adding the correction (default False).

    The action space stays ``Box(-1, 1, (dim,))``; the observation is unchanged.
    """

    def __init__(self, env: gym.Env, gain: float = 3.0, scale: float = 0.5, clip_base: bool = False) -> None:
        super().__init__(env)
        spec = task_spec(env)
        self.residual = ResidualMap(gain, scale, spec.goal, spec.max_speed, spec.position_slice, clip_base)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(spec.dim,), dtype=np.float32)
        self._last_obs: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._last_obs = np.asarray(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        if self._last_obs is None:
            raise RuntimeError("call reset() before step()")
        a = validation.finite_array("action", action)
        obs, reward, terminated, truncated, info = self.env.step(self.residual(self._last_obs, a))
        self._last_obs = np.asarray(obs)
        return obs, reward, terminated, truncated, info


def aligned_positions(reference: Any, control_dt: float, n_steps: int) -> np.ndarray:
    """``reference`` at ``t[0] + k * control_dt``, ``k = 0..n_steps``: the environments' own
    :func:`rds_gym.envs.tasks.scoring.aligned_reference` (the point step ``k`` is scored against)."""
    return aligned_reference(reference, control_dt, n_steps)


class PotentialShaping(gym.Wrapper):
    """Training-only potential-based shaping: distance to the goal and to the time-aligned reference.

    Adds ``F = gamma * Phi(s') - Phi(s)`` to each reward with

    ``Phi(s) = -(weight * |x - goal| + tracking_weight * |x - r_k|) / distance_scale``

    where ``r_k`` is the episode's reference at the step's time (the point the reward compares the
    path with; the observation's phase tells the policy the time). With ``terminal="zero"``,
    ``Phi(s') = 0`` when ``s'`` terminates the episode (goal reached): then the terms leave the
    optimal policies unchanged (Ng, Harada & Russell, ICML 1999) as long as ``gamma`` is the
    learner's discount, and only move reward earlier. But that refunds, on the last step, all the
    tracking potential lost on the way: an agent reaching the goal far ahead of the reference
    point gets it back at once (about +10 for a dash to the Sshape goal at ``tracking_weight=2``).
    ``terminal="state"`` keeps the terminal state's own potential, so reaching the goal ahead of
    the reference costs ``tracking_weight * |x - r_k| / distance_scale`` (no longer invariant, on
    purpose).
    ``info["env_reward"]`` keeps the plain reward, ``info["shaping"]`` the added term.

    Parameters
    ----------
    env : an rds_gym environment (its step ``info`` carries ``distance_to_goal``).
    gamma : the learner's discount factor, in ``(0, 1]``.
    weight : reward units per ``distance_scale`` of approach to the goal (default 1).
    distance_scale : task units (default 10: 10 mm in LasaDraw).
    tracking_weight : reward units per ``distance_scale`` of approach to the reference (default 0).
    terminal : ``"zero"`` (default) or ``"state"``: the potential of a terminal state (see above).
    """

    def __init__(
        self,
        env: gym.Env,
        gamma: float,
        weight: float = 1.0,
        distance_scale: float = 10.0,
        tracking_weight: float = 0.0,
        terminal: str = "zero",
    ) -> None:
        super().__init__(env)
        self.terminal = validation.choice("terminal", terminal, ("zero", "state"))
        self.gamma = validation.in_range("gamma", gamma, 0.0, 1.0)
        if self.gamma == 0.0:
            raise ValueError("gamma must be in (0, 1], got 0")
        self.weight = validation.non_negative("weight", weight)
        self.distance_scale = validation.positive("distance_scale", distance_scale)
        self.tracking_weight = validation.non_negative("tracking_weight", tracking_weight)
        self._spec = task_spec(env)
        self._phi = 0.0
        self._k = 0
        self._aligned = np.zeros((1, self._spec.dim))

    def potential(self, distance: float, position: np.ndarray | None = None, k: int = 0) -> float:
        """``Phi`` at goal distance ``distance``; with ``tracking_weight > 0`` also ``|position - r_k|``."""
        phi = -self.weight * float(distance)
        if self.tracking_weight > 0 and position is not None:
            r = self._aligned[min(k, len(self._aligned) - 1)]
            phi -= self.tracking_weight * float(np.linalg.norm(np.asarray(position, dtype=float) - r))
        return phi / self.distance_scale

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._k = 0
        if self.tracking_weight > 0:
            f = self._spec
            ref = f.references[int(info.get("demo", 0))]
            self._aligned = aligned_positions(ref, f.control_dt, f.max_steps)
        self._phi = self.potential(info["distance_to_goal"], np.asarray(obs)[self._spec.position_slice], 0)
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._k += 1
        x = np.asarray(obs)[self._spec.position_slice]
        zero = terminated and self.terminal == "zero"
        phi = 0.0 if zero else self.potential(info["distance_to_goal"], x, self._k)
        shaping = self.gamma * phi - self._phi
        self._phi = phi
        info["env_reward"] = float(reward)
        info["shaping"] = shaping
        return obs, float(reward) + shaping, terminated, truncated, info


WRAPPERS: dict[str, type[gym.Wrapper]] = {
    "rds_gym.agents.wrappers.ResidualDSAction": ResidualDSAction,
    "rds_gym.agents.wrappers.RDSResidualAction": RDSResidualAction,
    "rds_gym.agents.wrappers.PotentialShaping": PotentialShaping,
}
"""The wrappers a config's ``env_wrapper`` may name (dotted paths, as rl-baselines3-zoo writes them)."""
