"""Off-policy learned baselines: SAC and TQC from scratch, SAC with demonstrations, residual SAC.

Four :class:`~rds_gym.agents.variant.Variant` strategies, trained by
:func:`rds_gym.agents.training.train` and saved / loaded (without unpickling) as
:class:`~rds_gym.agents.learned.LearnedAgent` like the PPO variants; configs in rl-baselines3-zoo's
format with ``default:`` entries:

- ``"sac"`` (:class:`SACVariant`, ``configs/sac.yml``): stable-baselines3's SAC (Haarnoja et al. 2018).
- ``"tqc"`` (:class:`TQCVariant`, ``configs/tqc.yml``): sb3-contrib's TQC (Kuznetsov et al. 2020;
  ``pip install 'rds-gym[baselines]'``).
- ``"sac-demo"`` (:class:`SACDemoVariant`, ``configs/sac_demo.yml``): SAC whose every minibatch is
  ``demo.demo_fraction`` (0.5) demonstration transitions and the rest online ones, the symmetric
  sampling of RLPD (Ball et al. 2023). The demonstration transitions come from driving the training
  environment with the behaviour-cloning teacher (:func:`rds_gym.agents.bc.teacher_action`) along the
  training demonstrations, with DART action noise on all but the first rollout; those environment
  steps count in the budget.
- ``"residual-sac"`` (:class:`ResidualSACVariant`, ``configs/residual_sac.yml``): SAC through
  :class:`~rds_gym.agents.wrappers.ResidualDSAction` with the base DS ``-3 (x - goal)`` clipped first and
  a correction of scale 1, which can stop or reverse any command.

Observations are normalised by ``VecNormalize`` (observations only, ``normalize:
"dict(norm_obs=True, norm_reward=False)"``): SB3's off-policy algorithms store raw observations and
normalise them when sampling, demonstrations included. The configs' throughput sizing for a 2-core
machine is measured by ``benchmarks/bench_learners.py``.
"""

from __future__ import annotations

from typing import Any, cast

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.type_aliases import ReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize

from rds_gym import validation
from rds_gym.agents.bc import teacher_action
from rds_gym.agents.config import Plan, apply_wrappers
from rds_gym.agents.episodes import train_demos
from rds_gym.agents.variant import TrainContext, Variant
from rds_gym.envs import task_spec

__all__ = [
    "DEMO_DEFAULTS",
    "DemoReplayBuffer",
    "ResidualSACVariant",
    "SACDemoVariant",
    "SACVariant",
    "TQCVariant",
    "demonstration_transitions",
]

DEMO_DEFAULTS: dict[str, Any] = {
    "rollouts_per_demo": 8,
    "action_noise": 0.2,
    "tracking_gain": 5.0,
    "demo_fraction": 0.5,
}
"""The ``demo`` section (``sac_demo.yml``'s top-level ``rds_gym_demo`` table): teacher rollouts and the
share of each batch they fill."""


class SACVariant(Variant):
    """SAC from scratch (config ``configs/sac.yml``)."""

    name = "sac"
    algo_name = "SAC"
    config_file = "sac.yml"

    def check(self, plan: Plan) -> None:
        super().check(plan)
        for key in ("buffer_size", "batch_size", "gradient_steps"):
            if key in plan.algo_kwargs:
                validation.positive_int(key, plan.algo_kwargs[key])
        if "learning_starts" in plan.algo_kwargs:
            validation.non_negative_int("learning_starts", plan.algo_kwargs["learning_starts"])
        if "replay_buffer_class" in plan.algo_kwargs:
            raise ValueError("replay_buffer_class is the variant's (sac-demo sets its own), not the config's")

    def rebuilt_entries(self, plan: Plan) -> dict[str, Any]:
        """What SB3 pickles for an off-policy model, rebuilt from the config on a safe load."""
        # (target_entropy is saved as a float, never pickled: see TQCVariant.make_model.)
        return {"replay_buffer_class": None, "train_freq": plan.algo_kwargs.get("train_freq", 1)}


class TQCVariant(SACVariant):
    """TQC from scratch (config ``configs/tqc.yml``; needs sb3-contrib)."""

    name = "tqc"
    algo_name = "TQC"
    config_file = "tqc.yml"

    @property
    def algo(self) -> type:
        try:
            from sb3_contrib import TQC  # type: ignore[import-not-found]
        except ImportError:
            raise ValueError("the tqc variant needs sb3-contrib: pip install 'rds-gym[baselines]'") from None
        return cast(type, TQC)

    def make_model(self, ctx: TrainContext, tensorboard_log: str | None) -> Any:
        model = super().make_model(ctx, tensorboard_log)
        # TQC keeps its automatic target entropy as a numpy scalar, which SB3 pickles; a float is JSON.
        if not isinstance(model.target_entropy, str):
            model.target_entropy = float(model.target_entropy)
        return model


class ResidualSACVariant(SACVariant):
    """Residual SAC on the clipped base DS (config ``configs/residual_sac.yml``)."""

    name = "residual-sac"
    config_file = "residual_sac.yml"
    residual = True

    def check(self, plan: Plan) -> None:
        super().check(plan)
        from rds_gym.agents.wrappers import ResidualDSAction

        for cls, kw in plan.wrappers:
            if cls is ResidualDSAction and (
                float(kw.get("scale", 0.5)) < 1.0 or not kw.get("clip_base", False)
            ):
                raise ValueError(
                    "residual-sac's ResidualDSAction needs scale >= 1 and clip_base: true, so that the "
                    "correction can reverse any (clipped) base command"
                )


# -- demonstrations in the replay buffer -----------------------------------------------------------
class DemoReplayBuffer(ReplayBuffer):
    """A replay buffer whose samples mix online transitions with a fixed set of demonstration ones.

    Each ``sample(n)`` takes ``round(demo_fraction * n)`` transitions uniformly from the demonstration
    buffer (filled by :meth:`add_demo`) and the rest from the online data, as RLPD does with 0.5; both
    are normalised by the same ``VecNormalize``. Without demonstrations it is SB3's ``ReplayBuffer``.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: gym.Space,
        action_space: gym.Space,
        device: torch.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        demo_fraction: float = 0.5,
        demo_capacity: int = 100_000,
    ) -> None:
        super().__init__(
            buffer_size, observation_space, action_space, device, n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
        )  # fmt: skip
        self.demo_fraction = validation.in_range("demo_fraction", demo_fraction, 0.0, 1.0)
        self.demo = ReplayBuffer(
            validation.positive_int("demo_capacity", demo_capacity), observation_space, action_space,
            device, n_envs=1, handle_timeout_termination=False,
        )  # fmt: skip

    def add_demo(
        self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray, reward: float, terminated: bool
    ) -> None:
        """Store one demonstration transition (``terminated``: a true terminal state, no bootstrap)."""
        self.demo.add(
            np.asarray(obs)[None], np.asarray(next_obs)[None], np.asarray(action)[None],
            np.array([reward], dtype=np.float32), np.array([terminated]), [{}],
        )  # fmt: skip

    def sample(self, batch_size: int, env: VecNormalize | None = None) -> ReplayBufferSamples:
        n_demo = int(round(self.demo_fraction * batch_size)) if self.demo.size() > 0 else 0
        if n_demo == 0:
            return super().sample(batch_size, env)
        demo = self.demo.sample(n_demo, env)
        if n_demo == batch_size:
            return demo
        online = super().sample(batch_size - n_demo, env)
        fields = [
            None if a is None or b is None else torch.cat([a, b]) for a, b in zip(online, demo, strict=True)
        ]
        return ReplayBufferSamples(*cast(Any, fields))


def demonstration_transitions(
    env: gym.Env,
    demos: tuple[int, ...],
    rollouts_per_demo: int,
    action_noise: float,
    tracking_gain: float,
    seed: int,
) -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]], int]:
    """``(obs, action, next_obs, reward, terminated)`` of the teacher driving the training ``env``.

    ``env`` is one training environment (its reward wrappers included); observations are raw. The
    first rollout per demonstration executes the teacher's action, the others add Gaussian noise
    (DART) and record the *executed* action (a replay buffer holds what happened). Returns the
    transitions and the environment steps they cost.
    """
    spec = task_spec(env)
    rng = np.random.default_rng(seed)
    out: list[tuple[np.ndarray, np.ndarray, np.ndarray, float, bool]] = []
    steps = 0
    for demo_index in demos:
        demo = spec.demonstrations[demo_index]
        for r in range(rollouts_per_demo):
            obs, _ = env.reset(seed=int(rng.integers(2**31)), options={"demo": demo_index})
            k = 0
            while True:
                x = spec.position(obs)
                a = teacher_action(demo, k * spec.control_dt, x, spec, tracking_gain)
                if r > 0:
                    a = a + action_noise * rng.standard_normal(a.shape)
                a = np.clip(a, -1.0, 1.0).astype(np.float32)
                nxt, reward, terminated, truncated, _ = env.step(a)
                out.append((np.asarray(obs), a, np.asarray(nxt), float(reward), bool(terminated)))
                obs, k, steps = nxt, k + 1, steps + 1
                if terminated or truncated:
                    break
    return out, steps


class SACDemoVariant(SACVariant):
    """SAC with the teacher's demonstration transitions in half of every batch (``configs/sac_demo.yml``)."""

    name = "sac-demo"
    config_file = "sac_demo.yml"
    sections = {"demo": DEMO_DEFAULTS}

    def check(self, plan: Plan) -> None:
        super().check(plan)
        demo = plan.sections["demo"]
        validation.positive_int("rollouts_per_demo", demo["rollouts_per_demo"])
        validation.non_negative("action_noise", demo["action_noise"])
        validation.positive("tracking_gain", demo["tracking_gain"])
        validation.in_range("demo_fraction", demo["demo_fraction"], 0.0, 1.0)
        if int(plan.algo_kwargs.get("n_steps", 1)) != 1:
            raise ValueError("sac-demo samples its own batches: n_steps (n-step returns) must be 1")

    def before_model(self, ctx: TrainContext) -> int:
        demo = ctx.plan.sections["demo"]
        env = apply_wrappers(ctx.plan.wrappers)(gym.make(ctx.env_id, **ctx.env_kwargs))
        try:
            transitions, steps = demonstration_transitions(
                env, train_demos(task_spec(env)), int(demo["rollouts_per_demo"]), float(demo["action_noise"]),
                float(demo["tracking_gain"]), ctx.seed,
            )  # fmt: skip
        finally:
            env.close()
        ctx.data["demo"] = (transitions, steps)
        return steps

    def model_kwargs(self, ctx: TrainContext) -> dict[str, Any]:
        return {
            **ctx.plan.algo_kwargs,
            "replay_buffer_class": DemoReplayBuffer,
            "replay_buffer_kwargs": {"demo_fraction": float(ctx.plan.sections["demo"]["demo_fraction"])},
        }

    def after_model(self, ctx: TrainContext) -> None:
        transitions, steps = ctx.data.pop("demo")
        buffer = cast(DemoReplayBuffer, ctx.model.replay_buffer)
        for obs, action, nxt, reward, terminated in transitions:
            buffer.add_demo(obs, nxt, action, reward, terminated)
        if ctx.normalizer is not None and ctx.normalizer.norm_obs:
            # Start the running observation statistics from the demonstrations the first batches use.
            obs = np.stack([t[0] for t in transitions]).astype(np.float64)
            ctx.normalizer.obs_rms.mean = obs.mean(axis=0)
            ctx.normalizer.obs_rms.var = obs.var(axis=0)
            ctx.normalizer.obs_rms.count = float(len(obs))
        ctx.meta["demo"] = {**ctx.plan.sections["demo"], "transitions": len(transitions), "demo_steps": steps}

    def rebuilt_entries(self, plan: Plan) -> dict[str, Any]:
        # Our own class, not the file's; its (empty) demonstration buffer is not saved, as SB3 saves none.
        return {**super().rebuilt_entries(plan), "replay_buffer_class": DemoReplayBuffer}
