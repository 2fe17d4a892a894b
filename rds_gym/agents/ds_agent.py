"""One agent for every registered method: a fitted motion generator acting as a policy.

The agent reads the positions out of the observations (the env's task spec says where they are),
asks the generator for velocities at each environment's own state (RDS: its clock time; DMP: its
phase), divides them by the env's ``max_speed`` and clips to ``[-1, 1]`` (the env would clip
anyway; clipping here keeps actions inside the action space), then advances each state by the
env's control period. It follows stable-baselines3's ``predict`` contract, so
``stable_baselines3.common.evaluation.evaluate_policy`` runs it on vectorised environments.
"""

from __future__ import annotations

import contextvars
import copy
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.agents.episodes import TRAIN_DEMOS, train_demos
from rds_gym.catalogue import get_method, make_learner
from rds_gym.data import Demonstration
from rds_gym.envs import registered_env_id
from rds_gym.generators.base import MotionGenerator, as_generator
from rds_gym.learner import IncrementalLearner, as_demos

__all__ = ["DSAgent", "TRAIN_DEMOS", "N_SAMPLES", "N_DROP", "training_demonstrations"]

N_SAMPLES = 100
N_DROP = 10
"""Table I's preprocessing: 100 samples per demonstration, the last 10 removed (locality at the goal)."""


def training_demonstrations(spec: Any, indices: tuple[int, ...] | None = None) -> list[Demonstration]:
    """The demonstrations agents learn from: ``indices`` of the spec's (default
    :func:`~rds_gym.agents.episodes.train_demos`), sub-sampled as in Table I.

    Joint-space demonstrations (few samples) are used as they are.
    """
    demos = spec.demonstrations
    if indices is None:
        indices = train_demos(spec)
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
    generator : the fitted :class:`~rds_gym.generators.base.MotionGenerator` (or DS); also the learner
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
        self.train_demos_: list[Demonstration] | None = None
        """The (preprocessed) demonstrations it was fitted on, when :meth:`from_spec` fitted it: a method
        that is not incremental refits on them plus a new one (:meth:`with_demonstration`)."""
        self.overrides_: dict[str, Any] = {}
        self.demonstration_means: str | None = (
            "add_demonstration" if isinstance(generator, IncrementalLearner) else None
        )
        """How :meth:`with_demonstration` takes a new demonstration: ``"add_demonstration"`` (the
        learner's incremental ``partial_fit``), ``"refit"`` (fitted again on its training
        demonstrations plus the new one), ``"none"`` (a reference system that is never changed), or
        ``None`` (it cannot: neither incremental nor fitted here)."""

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

        ``demos`` defaults to :data:`~rds_gym.agents.episodes.TRAIN_DEMOS` (those the env has:
        JointReshape has one).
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
        train = training_demonstrations(spec, None if demos is None else tuple(demos))
        t0 = time.perf_counter()
        learner = make_learner(method, spec.dim, spec.goal, demos=train, **overrides)
        learner.fit(train)
        agent = cls(learner, spec, method)
        agent.fit_seconds_ = time.perf_counter() - t0
        agent.train_demos_ = train
        agent.overrides_ = dict(overrides)
        if agent.demonstration_means is None:
            agent.demonstration_means = "refit"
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
        layout = self.spec.observation_layout
        n_obs = layout.size
        if obs2.ndim != 2 or obs2.shape[1] != n_obs:
            raise ValueError(
                f"observation must have shape ({n_obs},) or (N, {n_obs}) for {self.spec.env_id}, "
                f"got {obs.shape}"
            )
        if episode_start is not None:
            flags = np.asarray(episode_start)
            if flags.dtype.kind not in "bi" or flags.size != obs2.shape[0]:
                raise TypeError(
                    f"episode_start must be None or {obs2.shape[0]} booleans (one per observation row), "
                    f"got {episode_start!r}"
                )
        x = obs2[:, layout.position].astype(float)
        actions, new_state = self.act(x, state, episode_start)
        return (actions[0] if single else actions), new_state

    def act(
        self, x: np.ndarray, state: np.ndarray | None = None, episode_start: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """Actions ``(N, dim)`` at positions ``x`` ``(N, dim)`` and the advanced generator state: what
        :meth:`predict` does once it has read the positions out of the observations (residual agents
        built on this agent call it with their own observations, :mod:`rds_gym.agents.rds_residual`)."""
        x = np.asarray(x, dtype=float)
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
        return actions, self.generator.advance(st, self.spec.control_dt, x)

    # -- incremental correction -------------------------------------------------------------------
    def add_demonstration(self, demo: Demonstration) -> DSAgent:
        """Correct the skill with a new demonstration (the learner's ``partial_fit``: RDS keeps a point
        only where the current prediction misses it by more than ``c_bar``)."""
        if not isinstance(self.learner, IncrementalLearner):  # as its Method.incremental says (registry)
            raise TypeError(f"method {self.method!r} is not incremental: it has no partial_fit")
        demos = as_demos(demo)
        for d in demos:  # all checked before any is learned
            if d.dim != self.spec.dim:
                raise ValueError(f"demonstration dim {d.dim} != the env's task dim {self.spec.dim}")
        learner = copy.deepcopy(self.learner)  # all or nothing: the agent changes only if every fit succeeds
        for d in demos:
            learner.partial_fit(d)
        self.learner = learner
        self.generator = as_generator(learner)
        return self

    def with_demonstration(self, demo: Demonstration) -> DSAgent:
        """A copy of this agent that has been handed ``demo`` (the raw demonstration; preprocessed as its
        training ones, Table I's 100 samples without the last 10); this agent is left unchanged.

        By :attr:`demonstration_means`: an incremental method's copy learns it through
        :meth:`add_demonstration` (RDS: the paper's incremental path, keeping a point only where the
        current prediction misses it by more than ``c_bar``); any other method fitted by
        :meth:`from_spec` is fitted again on its training demonstrations plus ``demo``; a reference
        system (``"none"``) is returned as it is. ``TypeError`` if the agent has no means.
        """
        if not isinstance(demo, Demonstration):
            raise TypeError(f"with_demonstration takes a Demonstration, got {type(demo).__name__}")
        if demo.dim != self.spec.dim:
            raise ValueError(f"demonstration dim {demo.dim} != the env's task dim {self.spec.dim}")
        if demo.n_samples > N_SAMPLES:
            demo = demo.subsample(N_SAMPLES).drop_last(N_DROP)
        means = self.demonstration_means
        if means == "none":
            return self
        if means == "add_demonstration":
            agent = copy.copy(self)  # add_demonstration replaces learner and generator, never mutates them
            return agent.add_demonstration(demo)
        if means == "refit" and self.train_demos_ is not None and self.method is not None:
            return _refit(self, [*self.train_demos_, demo])
        raise TypeError(
            f"{self!r} cannot take a new demonstration: {self.method!r} is not incremental and the agent "
            "was not fitted by DSAgent.from_spec (its training demonstrations are unknown)"
        )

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
        return cls(learner, _spec_from_header(config.get("spec")), config.get("method"))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the agent (its generator and the env it is for) in the one model format."""
        return persistence.save(self, path, metadata={"env_id": self.spec.env_id, "shape": self.spec.shape})

    @classmethod
    def load(cls, path: str | os.PathLike, env: Any = None) -> DSAgent:
        """Read an agent; with ``env``, check it was built for that env (id, shape, settings) and act in
        its spec, else in the registered environment's (``ValueError`` if the file records other settings).

        A path that is not a regular file (a FIFO, a directory) is refused before it is opened.
        """
        from rds_gym.agents.files import check_regular_file

        check_regular_file(path, "DS agent file")
        spec = None
        if env is not None:
            from rds_gym.envs import task_spec

            spec = task_spec(env)
        token = _LOAD_SPEC.set(spec)
        try:
            agent: DSAgent = persistence.load(path, cls)
        finally:
            _LOAD_SPEC.reset(token)
        return agent

    def __repr__(self) -> str:
        return f"DSAgent(method={self.method!r}, env={self.spec.env_id}, shape={self.spec.shape!r})"


def _refit(agent: DSAgent, demos: list[Demonstration]) -> DSAgent:
    """``agent``'s method fitted anew on ``demos`` (its settings and spec), as :meth:`DSAgent.from_spec`."""
    assert agent.method is not None
    t0 = time.perf_counter()
    learner = make_learner(agent.method, agent.spec.dim, agent.spec.goal, demos=demos, **agent.overrides_)
    learner.fit(demos)
    out = DSAgent(learner, agent.spec, agent.method)
    out.fit_seconds_ = time.perf_counter() - t0
    out.train_demos_ = list(demos)
    out.overrides_ = dict(agent.overrides_)
    out.demonstration_means = "refit"
    return out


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


_LOAD_SPEC: contextvars.ContextVar[Any] = contextvars.ContextVar("rds_gym_ds_agent_load_spec", default=None)
"""The spec :meth:`DSAgent.load` was given (its ``env``'s), seen by :meth:`DSAgent.from_state`."""


def _spec_from_header(header: Any) -> Any:
    """The :class:`~rds_gym.envs.spec.TaskSpec` a saved agent acts in: that of the environment
    :meth:`DSAgent.load` was given, else the registered environment's (made once, then closed),
    checked against what the file recorded (dim, control period, speed scale, goal, layout)."""
    if not isinstance(header, dict):
        raise ValueError(f"malformed DS agent file: its spec must be a mapping, got {header!r}")
    try:
        env_id, shape = header["env_id"], header["shape"]
        dim = validation.positive_int("dim", header["dim"])
        saved = {
            "control_dt": validation.positive("control_dt", header["control_dt"]),
            "max_speed": validation.positive("max_speed", header["max_speed"]),
        }
        a, b = header["position_slice"]
        goal = validation.vector("goal", header["goal"], dim)
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"malformed DS agent file: spec {exc}") from None
    registered_env_id(env_id, "the DS agent file's spec")
    spec = _LOAD_SPEC.get()
    if spec is None:
        kwargs: dict[str, Any] = (
            {} if shape is None else {"shape": validation.choice("shape", shape, _shapes())}
        )
        from rds_gym.envs import task_spec

        spec = task_spec(env_id, **kwargs)
    if spec.env_id != env_id or (shape is not None and spec.shape != shape):
        raise ValueError(
            f"this agent was built for {env_id} shape {shape!r}, not {spec.env_id} shape {spec.shape!r}"
        )
    mismatch = [k for k, v in saved.items() if not np.isclose(getattr(spec, k), v, rtol=1e-12, atol=0)]
    if int(spec.dim) != dim or (spec.position_slice.start, spec.position_slice.stop) != (int(a), int(b)):
        mismatch.append("observation layout")
    if not np.allclose(spec.goal, goal, rtol=0, atol=1e-9):
        mismatch.append("goal")
    if mismatch:
        raise ValueError(
            f"this agent was built for an {env_id} with other settings ({', '.join(mismatch)} differ from "
            "the registered environment's): load it with DSAgent.load(path, env=<that environment>)"
        )
    return spec


def _shapes() -> tuple[str, ...]:
    from rds_gym.data import lasa

    return tuple(lasa.NAMES)
