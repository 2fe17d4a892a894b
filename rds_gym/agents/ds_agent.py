"""One agent for every registered method: a fitted motion generator acting as a policy.

The agent reads the positions out of the observations (the env's task spec says where they are),
asks the generator for velocities at each environment's own state (RDS: its clock time; DMP: its
phase), divides them by the env's ``max_speed`` and clips to ``[-1, 1]`` (the env would clip
anyway; clipping here keeps actions inside the action space), then advances each state by the
env's control period. It follows stable-baselines3's ``predict`` contract, so
``stable_baselines3.common.evaluation.evaluate_policy`` runs it on vectorised environments.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.data import Demonstration
from rds_gym.generators import MotionGenerator, as_generator
from rds_gym.methods import get_method, make_learner
from rds_gym.rds import as_demos

__all__ = ["DSAgent", "TRAIN_DEMOS", "N_SAMPLES", "N_DROP", "training_demonstrations"]

TRAIN_DEMOS = (0, 1, 2)
"""Every agent learns from the first 3 demonstrations of a shape, as in the paper's Table I."""
N_SAMPLES = 100
N_DROP = 10
"""Table I's preprocessing: 100 samples per demonstration, the last 10 removed (locality at the goal)."""


def training_demonstrations(spec: Any, indices: tuple[int, ...] = TRAIN_DEMOS) -> list[Demonstration]:
    """The demonstrations agents learn from: ``indices`` of the spec's, sub-sampled as in Table I.

    Joint-space demonstrations (few samples) are used as they are.
    """
    demos = spec.demonstrations
    for i in indices:
        if not 0 <= i < len(demos):
            raise ValueError(f"demonstration index {i} out of range: the env has {len(demos)}")
    out = []
    for i in indices:
        d = demos[i]
        if d.n_samples > N_SAMPLES:
            d = d.subsample(N_SAMPLES).drop_last(N_DROP)
        out.append(d)
    return out


@persistence.register("DSAgent")
class DSAgent:
    """A policy that executes a fitted motion generator in an environment.

    Parameters
    ----------
    generator : the fitted :class:`~rds_gym.generators.MotionGenerator` (or DS); also the learner
        when :meth:`add_demonstration` is used (it must then have ``partial_fit``).
    spec : the environment's :class:`~rds_gym.envs.spec.TaskSpec` (``rds_gym.envs.task_spec(env)``).
    method : the registry name the generator was built with (for records and saved files).

    Use :meth:`from_env` to build one from an environment and a method name.
    """

    def __init__(self, generator: Any, spec: Any, method: str | None = None) -> None:
        self.generator: MotionGenerator = as_generator(generator)
        self.learner = generator
        self.spec = spec
        self.method = method
        if int(self.generator.dim) != int(spec.dim):
            raise ValueError(f"generator dim {self.generator.dim} != the env's task dim {spec.dim}")
        self.fit_seconds_: float = 0.0

    # -- construction -----------------------------------------------------------------------------
    @classmethod
    def from_env(
        cls,
        env: Any,
        method: str = "Linear+RDS",
        demos: tuple[int, ...] | None = None,
        **overrides: Any,
    ) -> DSAgent:
        """Fit ``method`` (a registry name) on the env's demonstrations ``demos`` (Table I preprocessing).

        ``demos`` defaults to :data:`TRAIN_DEMOS` (those the env has: JointReshape has one).
        ``overrides`` are settings of the method (e.g. ``c_bar=5.0``).
        """
        from rds_gym.envs import task_spec

        spec = task_spec(env)
        return cls.from_spec(spec, method, demos, **overrides)

    @classmethod
    def from_spec(
        cls, spec: Any, method: str = "Linear+RDS", demos: tuple[int, ...] | None = None, **overrides: Any
    ) -> DSAgent:
        """As :meth:`from_env`, from the env's :class:`~rds_gym.envs.spec.TaskSpec`."""
        get_method(method)
        if demos is None:
            demos = TRAIN_DEMOS[: len(spec.demonstrations)]
        train = training_demonstrations(spec, tuple(demos))
        t0 = time.perf_counter()
        learner = make_learner(method, spec.dim, spec.goal, demos=train, **overrides)
        learner.fit(train)
        agent = cls(learner, spec, method)
        agent.fit_seconds_ = time.perf_counter() - t0
        return agent

    # -- the SB3 predict contract -------------------------------------------------------------------
    def predict(
        self,
        observation: np.ndarray,
        state: np.ndarray | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Actions for a batch of observations ``(n_envs, obs_dim)`` (or one ``(obs_dim,)``).

        ``state`` is the generators' per-environment state returned by the previous call (``None``
        at the start); rows with ``episode_start`` true are reset at their current position. The
        policy is deterministic, so ``deterministic`` changes nothing.
        """
        obs = validation.finite_array("observation", observation)
        single = obs.ndim == 1
        obs2 = obs[None, :] if single else obs
        if obs2.ndim != 2 or obs2.shape[1] <= self.spec.position_slice.stop - 1:
            raise ValueError(f"observation must be (n_envs, obs_dim) for {self.spec.env_id}, got {obs.shape}")
        x = obs2[:, self.spec.position_slice].astype(float)
        n = x.shape[0]
        if state is None:
            st = self.generator.initial_state(x)
        else:
            st = np.array(state, dtype=float, copy=True)
            if st.ndim != 2 or st.shape[0] != n:
                raise ValueError(f"state must have one row per environment ({n}), got shape {st.shape}")
            if episode_start is not None:
                starts = np.asarray(episode_start, dtype=bool).reshape(-1)
                if starts.shape[0] != n:
                    raise ValueError(f"episode_start must have {n} entries, got {starts.shape[0]}")
                if starts.any():
                    st[starts] = self.generator.initial_state(x[starts])
        v = self.generator.velocity(x, st)
        actions = np.clip(v / self.spec.max_speed, -1.0, 1.0).astype(np.float32)
        new_state = self.generator.advance(st, self.spec.control_dt, x)
        return (actions[0] if single else actions), new_state

    # -- incremental correction -------------------------------------------------------------------
    def add_demonstration(self, demo: Demonstration) -> DSAgent:
        """Correct the skill with a new demonstration (the learner's ``partial_fit``: RDS keeps a point
        only where the current prediction misses it by more than ``c_bar``)."""
        if not hasattr(self.learner, "partial_fit"):
            raise TypeError(f"method {self.method!r} is not incremental: it has no partial_fit")
        for d in as_demos(demo):
            if d.dim != self.spec.dim:
                raise ValueError(f"demonstration dim {d.dim} != the env's task dim {self.spec.dim}")
            self.learner.partial_fit(d)
        self.generator = as_generator(self.learner)
        return self

    # -- compatibility and persistence --------------------------------------------------------------
    def check_compatible(self, env_id: str, shape: str | None) -> None:
        """Raise ``ValueError`` unless this agent was built for ``env_id`` (and ``shape``)."""
        if env_id != self.spec.env_id or (shape is not None and shape != self.spec.shape):
            raise ValueError(
                f"this agent was built for {self.spec.env_id} shape {self.spec.shape!r}, "
                f"not {env_id} shape {shape!r}"
            )

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        gen_cfg, arrays = persistence.pack(self.learner, "generator")
        return {"generator": gen_cfg, "method": self.method, "spec": _spec_header(self.spec)}, arrays

    @classmethod
    def from_state(cls, config: dict, arrays: dict[str, np.ndarray]) -> DSAgent:
        learner = persistence.unpack(config["generator"], arrays, "generator")
        return cls(learner, _SavedSpec.from_header(config["spec"]), config.get("method"))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the agent (its generator and the env it is for) in the one model format."""
        return persistence.save(self, path, metadata={"env_id": self.spec.env_id, "shape": self.spec.shape})

    @classmethod
    def load(cls, path: str | os.PathLike, env: Any = None) -> DSAgent:
        """Read an agent; with ``env``, also check it was built for that env and shape, and use its spec."""
        agent = persistence.load(path, cls)
        if env is not None:
            from rds_gym.envs import task_spec

            spec = task_spec(env)
            agent.check_compatible(spec.env_id, spec.shape)
            agent.spec = spec
        return agent

    def __repr__(self) -> str:
        return f"DSAgent(method={self.method!r}, env={self.spec.env_id}, shape={self.spec.shape!r})"


def _spec_header(spec: Any) -> dict:
    return {
        "env_id": spec.env_id,
        "shape": spec.shape,
        "dim": int(spec.dim),
        "control_dt": float(spec.control_dt),
        "max_speed": float(spec.max_speed),
        "position_slice": [spec.position_slice.start, spec.position_slice.stop],
        "goal": np.asarray(spec.goal, dtype=float).tolist(),
    }


class _SavedSpec:
    """What a saved agent needs of its env's spec to act (the full spec comes back with ``load(env=)``)."""

    def __init__(self, header: dict) -> None:
        self.env_id = str(header["env_id"])
        self.shape = header["shape"]
        self.dim = validation.positive_int("dim", header["dim"])
        self.control_dt = validation.positive("control_dt", header["control_dt"])
        self.max_speed = validation.positive("max_speed", header["max_speed"])
        a, b = header["position_slice"]
        self.position_slice = slice(int(a), int(b))
        self.goal = validation.vector("goal", header["goal"], self.dim)

    @classmethod
    def from_header(cls, header: dict) -> _SavedSpec:
        return cls(header)
