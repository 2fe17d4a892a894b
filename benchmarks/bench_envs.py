"""Speed of the environments' ``step``, as ratios measured in one process.

Two budgets, per environment id:

1. ``env.step`` (through ``gymnasium.make``'s wrappers) costs at most 1.2x the bare physics it runs:
   the ``n_substeps`` (6) ``pybullet.stepSimulation`` calls on the environment's own client, timed
   inside that same ``env.step`` (same scene, same state of motion, same solver settings);
2. the environment runs at least 2x the steps per second of panda-gym's ``PandaReach-v3``.

The measurements are interleaved in rounds (bare physics, each environment, PandaReach), so that a
machine whose load changes affects all of them alike; the verdict uses the median over the rounds.
An extra, informational row divides ``env.step`` by 6 bare steps right after a reset, with the arm at
rest: Bullet's constraint solver stops iterating early when nothing moves, so those are cheaper than
the same 6 steps with the arm following a path, and that ratio overstates the environment's overhead.

Only ``step`` calls are timed (resets are not). Our environments are driven by :class:`FollowPolicy`
(reference velocity plus noise), PandaReach by random actions. Prints a table and exits with status 1
if a budget fails.

Usage: ``python benchmarks/bench_envs.py [--quick] [--rounds N] [--steps N]``
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import pybullet

import rds_gym
from rds_gym.envs import task_spec
from rds_gym.envs.tasks import aligned_reference

STEP_BUDGET = 1.2
"""Largest allowed ratio of ``env.step`` to the bare physics sub-steps (issue 11's target).

Where the rest goes (per-step medians while following a demonstration, Dec 2026, 2-core machine): the
six sub-steps cost about 300 us; the rest of LasaDraw's step about 60-65 us, of which PyBullet's own
calls are about 35 (IK ~28 with the arm moving, ``getLinkState`` ~5, ``setJointMotorControlArray`` ~3);
the rest of JointReshape's about 45 us (PyBullet's calls ~6). Timed alone, in a loop without physics,
the Python side is cheaper (LasaDraw 41 us in all, JointReshape 25 us): after the physics the caches are
cold. LasaDraw's ratio cannot go much below 1.12 while it makes those PyBullet calls."""
PANDA_GYM_FACTOR = 2.0
"""Smallest allowed ratio of our steps per second to PandaReach-v3's."""


class FollowPolicy:
    """Actions a demonstration-driven agent sends: the reference velocity plus exploration noise.

    Recomputed at every reset from the episode's reference in the task spec, so the arm stays on the
    task (a workload that pins the arm at the edge of its reach, joint limits active, costs the physics
    more).
    """

    def __init__(self, env: gym.Env, noise: float = 0.1, seed: int = 0) -> None:
        self.env, self.noise = env, noise
        self.rng = np.random.default_rng(seed)
        self.actions = np.zeros((0, env.action_space.shape[0]), np.float32)

    def reset(self, seed: int | None = None) -> None:
        _, info = self.env.reset(seed=seed)
        spec = task_spec(self.env)
        ref = aligned_reference(spec.references[info["demo"]], spec.control_dt, spec.max_steps)
        a = np.diff(ref, axis=0) / spec.control_dt / spec.max_speed
        a += self.rng.normal(0.0, self.noise, a.shape)
        self.actions = np.clip(a, -1.0, 1.0).astype(np.float32)


def time_steps(env: gym.Env, n: int, policy: FollowPolicy | None = None, seed: int = 0) -> float:
    """Seconds per ``env.step`` over ``n`` steps, resets excluded; random actions without a policy."""
    if policy is not None:
        policy.reset(seed)
        actions = policy.actions
    else:
        env.reset(seed=seed)
        env.action_space.seed(seed)
        actions = np.array([env.action_space.sample() for _ in range(n)])
    total, k = 0.0, 0
    clock = time.perf_counter
    step = env.step
    for _ in range(n):
        t0 = clock()
        _, _, terminated, truncated, _ = step(actions[k])
        total += clock() - t0
        k += 1
        if terminated or truncated or k == len(actions):
            if policy is not None:
                policy.reset()
                actions = policy.actions
            else:
                env.reset()
            k = 0
    return total / n


def time_bare_physics(client: int, n_substeps: int, n: int) -> float:
    """Seconds per ``n_substeps`` bare ``stepSimulation`` calls on ``client``."""
    step = pybullet.stepSimulation
    t0 = time.perf_counter()
    for _ in range(n):
        for _ in range(n_substeps):
            step(physicsClientId=client)
    return (time.perf_counter() - t0) / n


@contextlib.contextmanager
def quiet_stdout():
    """Silence file descriptor 1 too: PyBullet prints its argv from C when panda-gym connects."""
    sys.stdout.flush()
    saved = os.dup(1)
    with open(os.devnull, "w") as devnull:
        os.dup2(devnull.fileno(), 1)
        try:
            yield
        finally:
            sys.stdout.flush()
            os.dup2(saved, 1)
            os.close(saved)


def make_panda_reach() -> tuple[gym.Env | None, str]:
    try:
        with quiet_stdout():
            import panda_gym  # noqa: F401  (registers PandaReach-v3)

            env = gym.make("PandaReach-v3")
            env.reset(seed=0)
        return env, ""
    except Exception as exc:  # a broken optional dependency must not hide our own numbers
        return None, f"panda-gym unavailable with gymnasium {gym.__version__}: {type(exc).__name__}: {exc}"


class PhysicsClock:
    """Wraps an environment's ``sim.step`` to add up the time spent in the physics during ``env.step``."""

    def __init__(self, env: gym.Env) -> None:
        self.sim = env.unwrapped.sim
        self.inner = self.sim.step
        self.total = 0.0

    def __call__(self) -> None:
        t0 = time.perf_counter()
        self.inner()
        self.total += time.perf_counter() - t0

    def __enter__(self) -> PhysicsClock:
        self.total = 0.0
        self.sim.step = self
        return self

    def __exit__(self, *exc: object) -> None:
        self.sim.step = self.inner


Row = tuple[str, str, float, str, str]


def measure(rounds: int, steps: int) -> tuple[list[Row], list[str]]:
    envs = {env_id: gym.make(env_id) for env_id in rds_gym.envs.ENV_IDS}
    panda, panda_note = make_panda_reach()
    notes = [panda_note] if panda_note else []
    times: dict[str, list[float]] = {}

    def record(key: str, value: float) -> None:
        times.setdefault(key, []).append(value)

    jobs: list[Callable[[], None]] = []
    for env_id, env in envs.items():
        u = env.unwrapped
        policy = FollowPolicy(env)

        def bare(env=env, u=u, env_id=env_id) -> None:
            env.reset(seed=0)
            record(f"{env_id} bare", time_bare_physics(u.sim.client_id, u.sim.n_substeps, steps))

        def stepped(env=env, env_id=env_id, policy=policy) -> None:
            with PhysicsClock(env) as clock:
                record(f"{env_id} step", time_steps(env, steps, policy))
            record(f"{env_id} physics", clock.total / steps)

        jobs += [bare, stepped]
    if panda is not None:
        jobs.append(lambda: record("panda step", time_steps(panda, steps)))

    for job in jobs:  # warm-up: first calls pay for caches and lazy imports
        job()
    times.clear()
    for _ in range(rounds):
        for job in jobs:
            job()

    def median_ratio(a: str, b: str) -> float:
        return statistics.median(x / y for x, y in zip(times[a], times[b], strict=True))

    def us(key: str) -> float:
        return statistics.median(times[key]) * 1e6

    rows: list[Row] = []
    for env_id, env in envs.items():
        n = env.unwrapped.sim.n_substeps
        inner = median_ratio(f"{env_id} step", f"{env_id} physics")
        step_us, phys_us = us(f"{env_id} step"), us(f"{env_id} physics")
        what = f"env.step / the {n} stepSimulation calls it ran ({step_us:.0f} / {phys_us:.0f} us)"
        rows.append((env_id, what, inner, f"<= {STEP_BUDGET}", "PASS" if inner <= STEP_BUDGET else "FAIL"))
        ratio = median_ratio(f"{env_id} step", f"{env_id} bare")
        bare_us = us(env_id + " bare")
        what = f"env.step / {n} stepSimulation at rest after reset ({step_us:.0f} / {bare_us:.0f} us)"
        rows.append((env_id, what, ratio, "info", "-"))
        if panda is None:
            rows.append((env_id, "steps/s vs PandaReach-v3 (not available)", float("nan"), "", "SKIP"))
            continue
        factor = median_ratio("panda step", f"{env_id} step")  # our steps/s over PandaReach's, per round
        what = f"steps/s vs PandaReach-v3 ({1e6 / us(env_id + ' step'):.0f} vs {1e6 / us('panda step'):.0f})"
        rows.append(
            (env_id, what, factor, f">= {PANDA_GYM_FACTOR}", "PASS" if factor >= PANDA_GYM_FACTOR else "FAIL")
        )
    for env in envs.values():
        env.close()
    if panda is not None:
        panda.close()
    return rows, notes


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer rounds and steps (a few seconds)")
    parser.add_argument("--rounds", type=int, default=None, help="interleaved measurement rounds")
    parser.add_argument("--steps", type=int, default=None, help="steps per measurement")
    args = parser.parse_args(argv)
    rounds = args.rounds or (3 if args.quick else 9)
    steps = args.steps or (300 if args.quick else 1000)
    rows, notes = measure(rounds, steps)
    width = max(len(r[0]) + len(r[1]) for r in rows) + 2
    print(f"{'environment: measurement':<{width}} {'ratio':>6} {'budget':>7}  verdict")
    for env_id, what, value, budget, verdict in rows:
        print(f"{env_id + ': ' + what:<{width}} {value:6.2f} {budget:>7}  {verdict}")
    print(f"({rounds} interleaved rounds x {steps} steps, medians; gymnasium {gym.__version__})")
    for note in notes:
        print("NOTE:", note)
    return 1 if any(r[4] == "FAIL" for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
