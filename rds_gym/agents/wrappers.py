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
    "rds_gym.agents.wrappers.PotentialShaping": PotentialShaping,
}
"""The wrappers a config's ``env_wrapper`` may name (dotted paths, as rl-baselines3-zoo writes them)."""
