"""The RL teaching learner: the bench's SAC with demonstrations (``sac-demo``), taught with its
demonstration buffer and its replay (the ``demo-replay`` update path of :mod:`rds_gym.teach.learners`)."""

from __future__ import annotations

import copy
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.data import Demonstration
from rds_gym.teach.learner_base import Learner

__all__ = ["RL_FIT_TIMESTEPS", "RL_UPDATE_TIMESTEPS", "RLLearner"]

RL_FIT_TIMESTEPS = 50_000
"""SAC learning steps of sac-demo's fit (after its demonstration rollouts): the SAC search's budget per
run on the tuning shapes (:data:`rds_gym.agents.search.TRIAL_STEPS`), the budget at which the bench's
SAC settings were chosen."""

RL_UPDATE_TIMESTEPS = 5_000
"""SAC learning steps of one update (a tenth of the fit: with K = 4 teaching episodes a session adds
40 % to the fit's steps)."""


class RLLearner(Learner):
    """The bench's SAC with demonstrations (``sac-demo``), taught with its demonstration buffer and its
    replay (module docstring, ``demo-replay``), on LasaDraw and JointReshape.

    Fit
        As :func:`rds_gym.agents.training.train` trains the bench's sac-demo, without saving and
        loading (the replay buffers must persist): its plan (``configs/sac_demo.yml``'s entry for the
        environment, ``config`` merged on top), the training environment made from the plan's
        ``env_kwargs`` and the shape (LasaDraw: demonstrations 0-2, observing a reference chosen among
        them only, which the skill track allows: checked with
        :func:`rds_gym.bench.protocol.check_information`), the demonstration buffer filled by
        :func:`rds_gym.agents.sac.demonstration_transitions` (their environment steps count), then
        ``fit_timesteps`` (default :data:`RL_FIT_TIMESTEPS`, the SAC search's per-run budget on the
        tuning shapes) steps of SAC learning. :attr:`fit_env_samples` is both, :attr:`fit_seconds` the
        wall clock. torch runs on one thread. The model, its
        :class:`~rds_gym.agents.sac.DemoReplayBuffer`, the ``VecNormalize`` and the training
        environment live in the learner (:meth:`close` closes the environment).
    Buffers
        Sized to what a session holds, not the config's 300 000 (an update copies them; the copy is then
        small): the online buffer ``fit_timesteps + max_updates * (update_timesteps + max_steps)``, the
        demonstration buffer its rollouts' transitions plus ``max_updates * max_steps`` (``max_steps``:
        the task's episode length). Past ``max_updates`` teaching episodes both overwrite their oldest
        transitions (SB3's ring buffers); a ``buffer_size`` in ``config`` sizes the online one instead.
    Update
        The episode's transitions (``transitions=``): those the teacher drove into the demonstration
        buffer (:meth:`~rds_gym.agents.sac.DemoReplayBuffer.add_demo`: ``terminated`` is a terminal
        state, a truncation bootstraps), the learner's own into the online buffer as SB3 stores its
        steps (``done`` = terminated or truncated, ``TimeLimit.truncated`` for a time limit that cut
        it, which SB3 bootstraps); then ``update_timesteps`` (default :data:`RL_UPDATE_TIMESTEPS`) steps
        of SAC learning in the training environment, from a reset of it (``reset_num_timesteps=False``:
        the step count, the entropy coefficient and the optimisers go on), counted in
        :attr:`UpdateRecord.env_samples`. Observations are stored raw, as SB3's off-policy algorithms
        store theirs: the ``VecNormalize`` normalises every sample when a batch is drawn, and its
        running statistics follow the training environment's steps only (the teaching environment's
        are not added to them). An episode the teacher never took over still updates (the learner's
        own steps are data). Segments without transitions (a drawn stroke) raise ``ValueError``: this
        learner cannot learn from a path without its observations, actions and rewards, and an update
        that trained on nothing the teacher gave would be misreported as taught.
    All or nothing
        An update works on a deep copy of the model (with its buffers) and a copy of the normaliser's
        statistics, and swaps the copy in only when it finished: an update that raises leaves the
        weights, both buffers, the statistics and the counters as they were.
    """

    name = "sac-demo"
    means = "demo-replay"

    def __init__(
        self,
        env_id: str,
        shape: str | None,
        seed: int,
        spec: Any,
        fit_timesteps: int = RL_FIT_TIMESTEPS,
        update_timesteps: int = RL_UPDATE_TIMESTEPS,
        max_updates: int = 10,
        config: dict[str, Any] | None = None,
    ) -> None:
        import json

        import torch
        from stable_baselines3.common.env_util import make_vec_env
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

        from rds_gym.agents.episodes import train_demos
        from rds_gym.agents.learned import json_default
        from rds_gym.agents.training import env_kwargs_for
        from rds_gym.agents.variant import TrainContext, get_variant
        from rds_gym.bench.protocol import check_information

        super().__init__(env_id, shape, seed, spec)
        self.fit_timesteps = validation.positive_int("fit_timesteps", fit_timesteps)
        self.update_timesteps = validation.non_negative_int("update_timesteps", update_timesteps)
        self.max_updates = validation.non_negative_int("max_updates", max_updates)
        if config is not None and not isinstance(config, dict):
            raise TypeError(f"config must be a dict or None, got {type(config).__name__}")
        variant = get_variant(self.name)
        merged = {**variant.load_config(env_id), **(config or {})}
        plan = variant.plan(merged)
        if plan.n_envs != 1:
            raise ValueError(f"the sac-demo learner trains in one environment (n_envs: 1), got {plan.n_envs}")
        env_kwargs = {**plan.env_kwargs, **env_kwargs_for(env_id, shape)}
        torch.set_num_threads(1)  # one core per learner: the machine is shared
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as tmp:  # the context's out: nothing is written there
            ctx = TrainContext(env_id, shape, int(seed), env_kwargs, plan, Path(tmp))
            demo_steps = variant.before_model(ctx)
            n_demo = len(ctx.data["demo"][0])
            max_steps = int(spec.max_steps)
            venv: Any = make_vec_env(
                env_id, n_envs=1, seed=int(seed), env_kwargs=env_kwargs,
                wrapper_class=variant.wrapper_class(ctx), vec_env_cls=DummyVecEnv,
            )  # fmt: skip
            try:
                if plan.normalize is not None:
                    venv = VecNormalize(venv, **plan.normalize)
                    ctx.normalizer = venv
                ctx.venv = venv
                kwargs = variant.model_kwargs(ctx)
                if "buffer_size" not in (config or {}):
                    kwargs["buffer_size"] = self.fit_timesteps + self.max_updates * (
                        self.update_timesteps + max_steps
                    )
                kwargs["replay_buffer_kwargs"] = {
                    **kwargs["replay_buffer_kwargs"], "demo_capacity": n_demo + self.max_updates * max_steps,
                }  # fmt: skip
                ctx.model = variant.model_class(
                    variant.policy(ctx), venv, seed=int(seed), verbose=0, device="cpu", **kwargs
                )
                if shape is None and spec.task == "lasa_draw":
                    ctx.shape = str(venv.get_attr("shape", [0])[0])  # the registered default
                ctx.meta = {
                    "env_id": env_id, "shape": ctx.shape, "variant": self.name, "algo": variant.algo_name,
                    "seed": int(seed), "env_kwargs": env_kwargs,
                    "config": json.loads(json.dumps(merged, default=json_default)),
                }  # fmt: skip
                variant.after_model(ctx)  # the demonstration buffer; the statistics start from it
                variant.learn(ctx, self.fit_timesteps, None, False, False)
            except BaseException:
                venv.close()
                raise
        self.fit_seconds = time.perf_counter() - t0
        self.model: Any = ctx.model
        self.venv: Any = venv
        self.normalizer: Any = ctx.normalizer
        self.meta: dict[str, Any] = ctx.meta
        self.fit_env_samples = int(demo_steps) + int(self.model.num_timesteps)
        """Environment steps of the fit: the demonstration rollouts and the SAC learning."""
        self.update_env_samples = 0
        """Environment steps of every update so far."""
        self.meta["env_steps"] = self.fit_env_samples
        self.agent = self._make_agent()
        check_information(self.agent, "skill", train_demos(self.spec))  # InformationError if not

    def _make_agent(self) -> Any:
        from rds_gym.agents.learned import LearnedAgent

        # The normaliser's statistics now (a snapshot: the agent acts as the model was when made).
        return LearnedAgent(self.model, self.normalizer, dict(self.meta), None)

    @property
    def demo_buffer(self) -> Any:
        """The demonstration buffer (an SB3 ``ReplayBuffer``)."""
        return self.model.replay_buffer.demo

    @property
    def online_buffer(self) -> Any:
        """The online replay buffer (the model's :class:`~rds_gym.agents.sac.DemoReplayBuffer` itself)."""
        return self.model.replay_buffer

    def policy(self) -> Any:
        return self.agent

    def dataset_size(self) -> int:
        return int(self.demo_buffer.size() + self.online_buffer.size())

    def close(self) -> None:
        self.venv.close()

    def _offered(self, segments: list[Demonstration], transitions: Any) -> int:
        """The episode's transitions (class docstring), checked. The ``segments`` (checked as every
        learner checks them) and ``pairs`` are the teacher's steps again, which the transitions carry:
        they are not learned from twice."""
        from rds_gym.teach.teacher import Transitions

        if transitions is None:
            if segments:
                raise ValueError(
                    "the sac-demo learner learns from a teaching episode's transitions (transitions=: "
                    "observations, executed actions, rewards); segments alone (a drawn stroke) have none"
                )
            return 0
        if not isinstance(transitions, Transitions):
            raise TypeError(f"transitions must be a Transitions, got {type(transitions).__name__}")
        n_obs = int(np.prod(self.model.observation_space.shape))
        if transitions.obs.shape[1] != n_obs or transitions.actions.shape[1] != int(self.spec.dim):
            raise ValueError(
                f"transitions must have observations of {n_obs} and actions of {self.spec.dim} entries "
                f"(this learner's environment), got {transitions.obs.shape[1]} and "
                f"{transitions.actions.shape[1]}"
            )
        return len(transitions)

    def _update(
        self,
        segments: list[Demonstration],
        pairs: list[tuple[np.ndarray, np.ndarray]] | None,
        transitions: Any = None,
    ) -> tuple[int, int]:
        return self._learn(transitions)

    def _learn(self, tr: Any) -> tuple[int, int]:
        """Add ``tr`` to the buffers of a copy of the model and learn there; swap it in on success."""
        inner = self.venv
        shared = {id(inner): inner}  # the training environment is shared by the copy, never copied
        while hasattr(inner, "venv"):
            inner = inner.venv
            shared[id(inner)] = inner
        stats = None
        if self.normalizer is not None:
            stats = (copy.deepcopy(self.normalizer.obs_rms), copy.deepcopy(self.normalizer.ret_rms))
        model = copy.deepcopy(self.model, memo=shared)
        try:
            buffer = model.replay_buffer
            for k in range(len(tr)):
                if tr.teacher[k]:
                    buffer.add_demo(
                        tr.obs[k], tr.next_obs[k], tr.actions[k], float(tr.rewards[k]), tr.terminated[k]
                    )
                else:
                    timeout = bool(tr.truncated[k] and not tr.terminated[k])
                    buffer.add(
                        tr.obs[k][None], tr.next_obs[k][None], tr.actions[k][None], tr.rewards[k : k + 1],
                        np.array([tr.terminated[k] or tr.truncated[k]]), [{"TimeLimit.truncated": timeout}],
                    )  # fmt: skip
            before = int(model.num_timesteps)
            if self.update_timesteps > 0:
                model._last_obs = None  # learn from a reset of the training environment
                model.learn(self.update_timesteps, reset_num_timesteps=False, tb_log_name=self.name)
            samples = int(model.num_timesteps) - before
        except BaseException:
            if stats is not None:  # the training environment's steps updated the running statistics
                self.normalizer.obs_rms, self.normalizer.ret_rms = stats
            raise
        self.model = model
        self.update_env_samples += samples
        self.meta = {**self.meta, "env_steps": self.fit_env_samples + self.update_env_samples}
        self.agent = self._make_agent()
        return len(tr), samples
