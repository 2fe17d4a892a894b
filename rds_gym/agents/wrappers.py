"""Gymnasium wrappers for the learned baselines: the residual-RL action map and training-only shaping.

- :class:`ResidualDSAction` (``residual-ppo``): the policy outputs a correction ``a_res`` in ``[-1, 1]``
  that is added to the base dynamical system's velocity, in action units, before the environment's clip::

      a_env = clip(f(x) / max_speed + scale * a_res, -1, 1),     f(x) = -gain (x - goal)

  ``f`` is :class:`rds_gym.ds.LinearDS` in the task's units (mm for ``LasaDraw-v0``, rad for
  ``JointReshape-v0``), the same base system the RDS agent reshapes. With ``a_res = 0`` the wrapped
  environment *is* the base DS in closed loop, so training starts from a policy that already reaches
  the goal. ``scale`` bounds how far the correction can move the command (``scale = 1``: a full
  ``max_speed`` per axis).
- :class:`PotentialShaping` (training only, never used to evaluate): adds the potential-based term
  ``F = gamma * Phi(s') - Phi(s)`` of Ng, Harada & Russell (ICML 1999) with ``Phi(s) = -weight *
  |x - goal| / distance_scale``, and ``Phi = 0`` at a terminal (goal-reached) state, so the optimal
  policies of the shaped and the plain task coincide.
- :func:`task_facts`: what an agent needs to know about a task (goal, units, slices of the
  observation), read from ``rds_gym.envs.task_spec`` when that exists, else from the unwrapped env.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from rds_gym import validation
from rds_gym.ds import LinearDS


@dataclass(frozen=True)
class TaskFacts:
    """The task quantities the baselines use (a subset of the envs' task spec).

    Attributes
    ----------
    dim : dimension of the controlled position (2 for LasaDraw, 7 for JointReshape).
    goal : ``(dim,)`` goal position, task units.
    max_speed : task units/s per action unit.
    control_dt : control period (s).
    goal_tolerance : success radius (task units).
    max_steps : episode time limit (steps).
    position_slice, velocity_slice : where position and velocity sit in the observation.
    demonstrations : every demonstration of the task, by index (LasaDraw: all 7 of the shape, which
        ``reset(options={"demo": i})`` starts from and scores against; JointReshape: the one line).
    """

    dim: int
    goal: np.ndarray
    max_speed: float
    control_dt: float
    goal_tolerance: float
    max_steps: int
    position_slice: slice
    velocity_slice: slice
    demonstrations: tuple[Any, ...]


def task_facts(env: gym.Env) -> TaskFacts:
    """The :class:`TaskFacts` of an environment (any wrapper of a registered rds_gym env)."""
    import rds_gym.envs

    task_spec = getattr(rds_gym.envs, "task_spec", None)  # the envs' typed spec, where it exists
    if task_spec is not None:
        spec = task_spec(env)
        return TaskFacts(
            dim=int(spec.dim),
            goal=np.asarray(spec.goal, dtype=float),
            max_speed=float(spec.max_speed),
            control_dt=float(spec.control_dt),
            goal_tolerance=float(spec.goal_tolerance),
            max_steps=int(spec.max_steps),
            position_slice=spec.position_slice,
            velocity_slice=spec.velocity_slice,
            demonstrations=tuple(spec.demonstrations),
        )
    u: Any = env.unwrapped
    for name in ("goal", "max_speed", "control_dt", "demonstrations", "reward_config", "max_steps"):
        if not hasattr(u, name):
            raise TypeError(f"env must be an rds_gym environment (no attribute {name!r}), got {u!r}")
    goal = np.asarray(u.goal, dtype=float)
    task = getattr(u, "task", None)
    demos = getattr(task, "all_demos", None) or u.demonstrations
    dim = goal.size
    return TaskFacts(
        dim=dim,
        goal=goal,
        max_speed=float(u.max_speed),
        control_dt=float(u.control_dt),
        goal_tolerance=float(u.reward_config.goal_tolerance),
        max_steps=int(u.max_steps),
        position_slice=slice(0, dim),
        velocity_slice=slice(dim, 2 * dim),
        demonstrations=tuple(demos),
    )


class ResidualMap:
    """``a_env = clip(f(x) / max_speed + scale * clip(a_res, -1, 1), -1, 1)``, ``f = LinearDS(gain, goal)``.

    Shared by the training wrapper and the trained agent, so both compose actions identically.
    Works on one observation ``(n_obs,)`` or a batch ``(N, n_obs)``.
    """

    def __init__(
        self, gain: float, scale: float, goal: np.ndarray, max_speed: float, position_slice: slice
    ) -> None:
        self.gain = validation.positive("gain", gain)
        self.scale = validation.positive("scale", scale)
        self.max_speed = validation.positive("max_speed", max_speed)
        self.goal = validation.finite_array("goal", goal, ndim=1)
        self.position_slice = position_slice
        self.ds = LinearDS(self.gain, goal=self.goal)

    def base_action(self, obs: np.ndarray) -> np.ndarray:
        """The base DS's velocity in action units, ``f(x) / max_speed`` (not clipped)."""
        obs = np.asarray(obs, dtype=float)
        x = obs[..., self.position_slice]
        return -self.gain * (x - self.goal) / self.max_speed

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
        }

    @classmethod
    def from_config(cls, cfg: dict[str, Any]) -> ResidualMap:
        start, stop = cfg["position_slice"]
        return cls(cfg["gain"], cfg["scale"], np.asarray(cfg["goal"]), cfg["max_speed"], slice(start, stop))


class ResidualDSAction(gym.Wrapper):
    """Residual RL on the base DS: the agent's action is a correction to ``f(x) / max_speed``.

    Parameters
    ----------
    env : an rds_gym environment (or a wrapper of one).
    gain : gain of the base DS ``f(x) = -gain (x - goal)`` (1/s; default 3, the paper's ``xdot = -3x``).
    scale : weight of the correction in action units (default 0.5: at most half of ``max_speed``
        per axis added to or taken from the DS's command).

    The action space stays ``Box(-1, 1, (dim,))``; the observation is unchanged.
    """

    def __init__(self, env: gym.Env, gain: float = 3.0, scale: float = 0.5) -> None:
        super().__init__(env)
        facts = task_facts(env)
        self.residual = ResidualMap(gain, scale, facts.goal, facts.max_speed, facts.position_slice)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(facts.dim,), dtype=np.float32)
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


class PotentialShaping(gym.Wrapper):
    """Training-only potential-based shaping on the distance to the goal.

    Adds ``F = gamma * Phi(s') - Phi(s)`` to each reward with ``Phi(s) = -weight * |x - goal| /
    distance_scale`` (``x`` from the environment's exact position, ``info["distance_to_goal"]``) and
    ``Phi(s') = 0`` when ``s'`` terminates the episode (goal reached). Potential-based terms leave
    the optimal policy unchanged (Ng et al., 1999) as long as ``gamma`` is the learner's discount.
    ``info["env_reward"]`` keeps the plain reward, ``info["shaping"]`` the added term.

    Parameters
    ----------
    env : an rds_gym environment (its step ``info`` carries ``distance_to_goal``).
    gamma : the learner's discount factor, in ``(0, 1]``.
    weight : reward units per ``distance_scale`` of approach (default 1).
    distance_scale : task units (default 10: 10 mm in LasaDraw).
    """

    def __init__(self, env: gym.Env, gamma: float, weight: float = 1.0, distance_scale: float = 10.0) -> None:
        super().__init__(env)
        self.gamma = validation.in_range("gamma", gamma, 0.0, 1.0)
        if self.gamma == 0.0:
            raise ValueError("gamma must be in (0, 1], got 0")
        self.weight = validation.non_negative("weight", weight)
        self.distance_scale = validation.positive("distance_scale", distance_scale)
        self._phi = 0.0

    def potential(self, distance: float) -> float:
        """``Phi = -weight * distance / distance_scale``."""
        return -self.weight * float(distance) / self.distance_scale

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(**kwargs)
        self._phi = self.potential(info["distance_to_goal"])
        return obs, info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        phi = 0.0 if terminated else self.potential(info["distance_to_goal"])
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
