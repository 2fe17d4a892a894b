"""Behaviour cloning for the learned baselines: the teacher, its demonstration data, the fit.

- :func:`teacher_action`: track a demonstration in time, then the base DS ``xdot = -3 (x - goal)``;
- :func:`demonstration_pairs`: observation / teacher-action pairs from driving the environment along
  the training demonstrations (DART-style noise, Laskey et al. 2017);
- :func:`behaviour_clone`: fit an SB3 actor-critic policy's Gaussian mean to those actions (MSE).

Used by the ``bc-ppo`` variant (:mod:`rds_gym.agents.bc_ppo`); a new demonstration-driven agent (BC
alone, SAC with demonstrations) reuses them.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.running_mean_std import RunningMeanStd

from rds_gym.agents.episodes import train_demos

__all__ = [
    "BC_DEFAULTS",
    "FrozenRunningMeanStd",
    "actor_parameters",
    "behaviour_clone",
    "demonstration_pairs",
    "teacher_action",
]

BC_DEFAULTS: dict[str, Any] = {
    "rollouts_per_demo": 8,
    "action_noise": 0.2,
    "tracking_gain": 5.0,
    "epochs": 200,
    "batch_size": 256,
    "learning_rate": 1e-3,
    "value_warmup_steps": 20_000,
    "freeze_obs_normalization": True,
}
"""Behaviour-cloning settings (the ``bc`` section of ``bc_ppo.yml``), see :func:`demonstration_pairs`."""


def teacher_action(
    demo: Any, t: float, x: np.ndarray, spec: Any, tracking_gain: float, base_gain: float = 3.0
) -> np.ndarray:
    """The teacher BC imitates: track the demonstration in time, then the base DS to the goal.

    While ``t`` is inside the demonstration, ``v = xdot_d(t) + K (x_d(t + dt) - x)`` (feed-forward of
    the demonstrated velocity plus a proportional correction towards where the demonstration is one
    control step later); outside it, ``v = f(x) = -base_gain (x - goal)``, the base DS the DS agents
    also get. Returned in action units, ``clip(v / max_speed, -1, 1)``. ``spec`` is the env's
    :class:`~rds_gym.envs.spec.TaskSpec`.
    """
    if demo.t[0] <= t <= demo.t[-1]:
        dims = range(demo.dim)
        xd = np.array([np.interp(t + spec.control_dt, demo.t, demo.pos[:, i]) for i in dims])
        vd = np.array([np.interp(t, demo.t, demo.vel[:, i]) for i in dims])
        v = vd + tracking_gain * (xd - x)
    else:
        v = -base_gain * (x - spec.goal)
    return np.clip(v / spec.max_speed, -1.0, 1.0)


def demonstration_pairs(
    env_id: str,
    env_kwargs: dict[str, Any],
    rollouts_per_demo: int,
    action_noise: float,
    tracking_gain: float,
    seed: int,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Observation / teacher-action pairs from driving the environment along the training demonstrations.

    For each training demonstration (:func:`rds_gym.agents.episodes.train_demos`),
    ``rollouts_per_demo`` episodes start from its first point (with the env's ``start_noise``); the
    first is driven by :func:`teacher_action` alone, the others execute the teacher's action plus
    Gaussian noise (``action_noise``, action units) while recording the noise-free teacher action
    (DART, Laskey et al. 2017), so the data also show how to recover from small deviations. Returns
    ``(observations, actions, env_steps)``.
    """
    from rds_gym.envs import task_spec

    env = gym.make(env_id, **env_kwargs)
    try:
        spec = task_spec(env)
        rng = np.random.default_rng(seed)
        observations, actions, steps = [], [], 0
        for demo_index in train_demos(spec):
            demo = spec.demonstrations[demo_index]
            for r in range(rollouts_per_demo):
                obs, _ = env.reset(seed=int(rng.integers(2**31)), options={"demo": demo_index})
                k = 0
                while True:
                    x = spec.position(np.asarray(obs))
                    a = teacher_action(demo, k * spec.control_dt, x, spec, tracking_gain)
                    observations.append(np.asarray(obs, dtype=np.float32))
                    actions.append(a.astype(np.float32))
                    executed = a if r == 0 else a + action_noise * rng.standard_normal(a.shape)
                    obs, _, terminated, truncated, _ = env.step(np.clip(executed, -1.0, 1.0))
                    k, steps = k + 1, steps + 1
                    if terminated or truncated:
                        break
    finally:
        env.close()
    return np.stack(observations), np.stack(actions), steps


def behaviour_clone(
    model: Any, observations: np.ndarray, actions: np.ndarray, epochs: int, batch_size: int,
    learning_rate: float, seed: int,
) -> float:  # fmt: skip
    """Fit the policy's Gaussian mean to ``actions`` (mean squared error); returns the final loss.

    ``observations`` must already be normalised the way the policy sees them. Only the actor (its
    MLP and action head, and a shared feature extractor) is trained; the log standard deviation keeps
    its initial value.
    """
    policy = model.policy
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    if policy.share_features_extractor:
        params += list(policy.features_extractor.parameters())
    optimizer = torch.optim.Adam(params, lr=learning_rate)
    obs_t = torch.as_tensor(observations, dtype=torch.float32)
    act_t = torch.as_tensor(actions, dtype=torch.float32)
    gen = torch.Generator().manual_seed(seed)
    n, loss_value = len(obs_t), float("nan")
    policy.set_training_mode(True)
    for _ in range(epochs):
        order = torch.randperm(n, generator=gen)
        total = 0.0
        for i in range(0, n, batch_size):
            idx = order[i : i + batch_size]
            dist = policy.get_distribution(obs_t[idx]).distribution
            assert isinstance(dist, torch.distributions.Normal)  # MlpPolicy on a Box: diagonal Gaussian
            loss = torch.mean((dist.mean - act_t[idx]) ** 2)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            total += float(loss.detach()) * len(idx)
        loss_value = total / n
    policy.set_training_mode(False)
    return loss_value


class FrozenRunningMeanStd(RunningMeanStd):
    """Running statistics that no longer update: bc-ppo keeps the observation scaling BC was fitted in.

    Otherwise PPO's rollouts (longer episodes, so larger phases; exploration) shift ``VecNormalize``'s
    statistics and with them what the cloned network's inputs mean.
    """

    def update(self, arr: np.ndarray) -> None:
        return None


def actor_parameters(model: Any) -> list[torch.nn.Parameter]:
    """The actor's parameters of an SB3 actor-critic policy (MLP, action head, log std)."""
    policy = model.policy
    params = list(policy.mlp_extractor.policy_net.parameters()) + list(policy.action_net.parameters())
    return [*params, policy.log_std]
