"""PPO's training throughput on ``rds_gym/LasaDraw-v0``, as a ratio to the bare vector environment.

For each setting (``n_envs``, vector-env class, rollout length, batch size, epochs) the script builds
the training vector env as :func:`rds_gym.agents.ppo.train` does for ``configs/ppo.yml`` (``make_vec_env``
with ``Monitor`` and the config's training wrappers, then ``VecNormalize``) and measures, in rounds, in
this one process:

1. the vector env stepped with random actions (``action_space.sample()`` for every env), steps/s;
2. ``PPO.learn`` on that same vector env (rollouts *and* gradient updates), env steps/s.

The verdict is the median over rounds of (2) / (1); the budget is :data:`RATIO_TARGET`. Torch uses one
thread (as in training). ``SubprocVecEnv`` is measured only with ``--subproc`` since it needs a second
core, which on this machine belongs to everyone else.

Usage: ``python benchmarks/bench_ppo.py [--shape Sshape] [--steps 8192] [--rounds 3] [--subproc]
[--settings default|sweep]``. Prints a table; exits with status 1 if the default setting misses the
target.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv, VecNormalize

import rds_gym  # noqa: F401
from rds_gym.agents import ppo
from rds_gym.agents.ppo import load_config

ENV_ID = "rds_gym/LasaDraw-v0"
RATIO_TARGET = 0.5
"""PPO's training steps/s must be at least this fraction of the random-action vector env's."""


@dataclass(frozen=True)
class Setting:
    n_envs: int
    n_steps: int
    batch_size: int
    n_epochs: int
    vec: str = "dummy"

    def label(self) -> str:
        return (
            f"{self.vec} n_envs={self.n_envs} n_steps={self.n_steps} batch={self.batch_size} "
            f"epochs={self.n_epochs}"
        )


def default_setting() -> Setting:
    """The setting of ``configs/ppo.yml`` (what training really uses)."""
    cfg = load_config("ppo", ENV_ID)
    return Setting(int(cfg["n_envs"]), int(cfg["n_steps"]), int(cfg["batch_size"]), int(cfg["n_epochs"]))


def make_venv(setting: Setting, shape: str, seed: int) -> VecEnv:
    """The training vector env of ``configs/ppo.yml`` (its env kwargs, wrappers and normalisation)."""
    plan = ppo._resolve("ppo", load_config("ppo", ENV_ID))
    cls = SubprocVecEnv if setting.vec == "subproc" else DummyVecEnv
    venv = make_vec_env(
        ENV_ID,
        n_envs=setting.n_envs,
        seed=seed,
        env_kwargs={**plan.env_kwargs, "shape": shape},
        wrapper_class=ppo._wrap(plan.wrappers),
        vec_env_cls=cls,
    )
    return VecNormalize(venv, **(plan.normalize or {"norm_obs": False, "norm_reward": False}))


def random_steps_per_s(venv: VecEnv, steps: int, rng: np.random.Generator) -> float:
    """Env steps per second of the vector env under uniformly random actions."""
    n = venv.num_envs
    space = venv.action_space
    assert isinstance(space, gym.spaces.Box)
    low, high = space.low, space.high
    venv.reset()
    t0 = time.perf_counter()
    for _ in range(max(1, steps // n)):
        venv.step(rng.uniform(low, high, size=(n, *low.shape)).astype(np.float32))
    return (steps // n) * n / (time.perf_counter() - t0)


def ppo_steps_per_s(model: PPO, steps: int) -> float:
    """Env steps per second of ``model.learn`` (rollouts plus updates)."""
    rollout = model.n_steps * model.n_envs
    steps = max(rollout, steps // rollout * rollout)
    t0 = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    return steps / (time.perf_counter() - t0)


def measure(setting: Setting, shape: str, steps: int, rounds: int) -> tuple[float, float, float]:
    """``(random steps/s, PPO steps/s, median ratio)`` over ``rounds`` interleaved rounds."""
    venv = make_venv(setting, shape, seed=0)
    try:
        model = PPO(
            "MlpPolicy", venv, n_steps=setting.n_steps, batch_size=setting.batch_size,
            n_epochs=setting.n_epochs, gamma=float(load_config("ppo", ENV_ID)["gamma"]), seed=0, device="cpu",
            verbose=0,
        )  # fmt: skip
        model.learn(setting.n_steps * setting.n_envs)  # warm-up: first forward passes, allocations
        rng = np.random.default_rng(0)
        rand, learn, ratios = [], [], []
        for _ in range(rounds):
            r = random_steps_per_s(venv, steps, rng)
            p = ppo_steps_per_s(model, steps)
            rand.append(r)
            learn.append(p)
            ratios.append(p / r)
    finally:
        venv.close()
    return statistics.median(rand), statistics.median(learn), statistics.median(ratios)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shape", default="Sshape")
    parser.add_argument("--steps", type=int, default=8192, help="env steps per measurement")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--settings", choices=("default", "sweep"), default="default")
    parser.add_argument("--subproc", action="store_true", help="also measure SubprocVecEnv (uses 2 cores)")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    default = default_setting()
    settings = [default]
    if args.settings == "sweep":
        settings += [
            Setting(1, 1024, 256, 5),
            Setting(2, 512, 256, 5),
            Setting(8, 128, 256, 5),
            Setting(4, 256, 64, 5),
            Setting(4, 256, 256, 10),
            Setting(4, 512, 512, 5),
        ]
        if args.subproc:
            settings.append(
                Setting(default.n_envs, default.n_steps, default.batch_size, default.n_epochs, "subproc")
            )
    print(
        f"PPO training vs random-action stepping, {ENV_ID} shape={args.shape}, "
        f"{args.steps} steps x {args.rounds}"
    )
    print(f"| setting | random steps/s | PPO steps/s | ratio (target >= {RATIO_TARGET}) |")
    print("|---|---|---|---|")
    ok = True
    for s in settings:
        r, p, ratio = measure(s, args.shape, args.steps, args.rounds)
        mark = "" if s != default else " (config)"
        print(f"| {s.label()}{mark} | {r:.0f} | {p:.0f} | {ratio:.2f} |")
        if s == default and ratio < RATIO_TARGET:
            ok = False
    print("PASS" if ok else f"FAIL: the configured setting is below {RATIO_TARGET}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
