"""The learners a teacher teaches, each through its own update path.

A :class:`Learner` holds the current agent (:meth:`Learner.policy`: anything with stable-baselines3's
``predict``, run by the bench's one episode loop) and takes the teacher's segments
(:meth:`Learner.update`, a list of :class:`~rds_gym.data.Demonstration`, e.g. from
:func:`rds_gym.teach.correction.correction_from_path`). An update is **all or nothing**: it builds the
updated agent aside and swaps it in only when every step succeeded, so a failed update (an exception)
leaves the learner, its agent and its data exactly as they were. Each update returns an
:class:`UpdateRecord` (its wall clock, the points offered and kept, the dataset size after it, the
environment samples it spent).

The update paths (:data:`LEARNERS`):

``add_demonstration`` (every incremental DS method of the registry: ``Linear+RDS``, ``SEDS+RDS``,
``Linear+LMDS``, ``SEDS+LMDS``, ``GP+CLFDM``, ``GP+CLFDM+RDS``)
    :meth:`~rds_gym.agents.ds_agent.DSAgent.add_demonstration` with the *raw* segments: the learner's
    ``partial_fit`` and its ``c̄`` rule (a point enters the GP only where the current prediction misses
    it by more than ``c̄``; the hyper-parameters stay those fitted on the training demonstrations).
    Not :meth:`~rds_gym.agents.ds_agent.DSAgent.with_demonstration`: that preprocesses a demonstration
    like Table I's LASA data (sub-sampled to 100 points, the last 10 dropped, the goal region kept
    free of data). A teacher's segment is short (tens of control steps at 40 Hz, already as dense as
    the sub-sampled training data) and ends where the teacher brought the arm back onto its intent:
    dropping its last 10 points would drop a 30-point segment's last third, the very part that joins
    the intent, and a segment that does not reach the goal has no goal region to keep free.
``refit`` (``SEDS``, ``DMP``: not incremental)
    fitted anew on the training demonstrations (Table I's preprocessing, as the bench fits them) plus
    every segment taught so far (raw, for the reason above), timed.
``hg-dagger`` (``bc``, both environments: the bench's behaviour cloning from demonstrations,
    :mod:`rds_gym.agents.bc_demos`)
    HG-DAgger (Kelly et al. 2019): the pairs (observation the arm saw, the teacher's action) of every
    take-over are aggregated with the agent's own training pairs and the policy is fitted again on the
    union (warm-started from the current policy, :data:`BC_REFIT_EPOCHS` epochs, the agent's frozen
    observation statistics). The pairs come with the segments (``pairs``, the simulated teacher's);
    a segment without them (a drawn stroke) is turned into pairs as
    :func:`rds_gym.agents.bc_demos.refit_with_demonstration` turns a handed-over demonstration: along
    the segment, the observation of an arm on it that refers to the segment itself, labelled with the
    tracking teacher's action there.

``demo-replay`` (``sac-demo``, both environments: the bench's SAC with demonstrations,
    :class:`~rds_gym.agents.sac.SACDemoVariant`; :class:`RLLearner`)
    An RL agent that learns from both: the teacher's steps of a teaching episode (its
    :class:`~rds_gym.teach.teacher.Transitions`) go into its demonstration buffer, its own steps into
    its online replay, as sac-demo's fit fills them, then it learns :attr:`RLLearner.update_timesteps`
    more environment steps of SAC in its training environment. It learns from transitions, not from
    segments: a segment alone (a drawn stroke) has no observations, actions or rewards and is refused.

Only ``demo-replay`` steps an environment in an update: every other path's
:attr:`UpdateRecord.env_samples` is 0. A learner's own fit may step one too (sac-demo's demonstration
rollouts and SAC learning): ``fit_env_samples``, 0 for the others.
"""

from __future__ import annotations

import copy
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.data import Demonstration

__all__ = [
    "BC_REFIT_EPOCHS",
    "INCREMENTAL_DS",
    "LEARNERS",
    "REFIT_DS",
    "RL_FIT_TIMESTEPS",
    "RL_LEARNERS",
    "STROKE_LEARNERS",
    "RL_UPDATE_TIMESTEPS",
    "BCLearner",
    "DSLearner",
    "Learner",
    "RLLearner",
    "UpdateRecord",
    "make_learner",
    "dataset_size",
]

INCREMENTAL_DS: tuple[str, ...] = (
    "Linear+RDS", "SEDS+RDS", "Linear+LMDS", "SEDS+LMDS", "GP+CLFDM", "GP+CLFDM+RDS",
    "Linear+RDS-switch", "SEDS+RDS-switch",
)  # fmt: skip
"""The registry's incremental DS methods (``Method.incremental``): the paper's tables', and the two
``-switch`` variants of RDS (:mod:`rds_gym.generators.stall_switch`: the clock runs out early once the
motion stands still away from the goal, the paper's Discussion's remedy for a spurious attractor,
which a correction can create where the learned ``u`` cancels ``f``). ``Linear+RDS-gated`` is left
out: it changes ``u`` only near the goal, where the teacher's stalls are not. LMDS is defined in 2-D
and 3-D only, so it is not a JointReshape (7-D) learner."""

REFIT_DS: tuple[str, ...] = ("SEDS", "DMP")
"""The registry's DS methods without ``partial_fit``: refitted on training + taught demonstrations."""

RL_LEARNERS: tuple[str, ...] = ("sac-demo",)
"""The learners that learn from a teaching episode's transitions (:class:`RLLearner`)."""

LEARNERS: tuple[str, ...] = (*INCREMENTAL_DS, *REFIT_DS, "bc", *RL_LEARNERS)
"""Every learner :func:`make_learner` builds, by name."""

STROKE_LEARNERS: tuple[str, ...] = (*INCREMENTAL_DS, *REFIT_DS, "bc")
"""The learners a drawn stroke can teach (the web page's): a stroke is a path, with no environment
transitions, which is what the RL learner learns from."""

RL_FIT_TIMESTEPS = 50_000
"""SAC learning steps of sac-demo's fit (after its demonstration rollouts): the SAC search's budget per
run on the tuning shapes (:data:`rds_gym.agents.search.TRIAL_STEPS`), the budget at which the bench's
SAC settings were chosen."""

RL_UPDATE_TIMESTEPS = 5_000
"""SAC learning steps of one update (a tenth of the fit: with K = 4 teaching episodes a session adds
40 % to the fit's steps)."""

BC_REFIT_EPOCHS = 30
"""Epochs of one HG-DAgger refit (the first fit takes the config's 200 from random weights; a refit
starts from the current policy, which already fits all but the new pairs; 30 epochs over the union
keep one refit within a few seconds on one core, so a teaching session of ten episodes stays short)."""


@dataclass(frozen=True)
class UpdateRecord:
    """What one update cost and changed.

    Attributes
    ----------
    seconds : wall clock of the update (fits, copies; the learner's own work).
    points_offered : points of the segments handed over (``demo-replay``: the episode's transitions).
    points_kept : points that entered the learner's data (RDS: those missed by more than ``c̄``; a
        refit or HG-DAgger keeps them all; ``demo-replay``: the transitions added to its buffers).
    dataset_size : size of the learner's data after the update (GP training points of an incremental
        DS; demonstration points fitted on for a refit; pairs for BC; transitions in the demonstration
        and online buffers for ``demo-replay``).
    env_samples : environment steps the update took (``demo-replay``'s SAC learning; 0 for the others).
    means : the update path (``"add_demonstration"``, ``"refit"``, ``"hg-dagger"``, ``"demo-replay"``;
        ``"none"`` for an update without segments (``demo-replay``: without transitions), which changes
        nothing).
    """

    seconds: float
    points_offered: int
    points_kept: int
    dataset_size: int
    env_samples: int
    means: str


class Learner:
    """The base of every learner: a name, the current agent, an all-or-nothing update."""

    name: str = ""
    means: str = ""

    def __init__(self, env_id: str, shape: str | None, seed: int, spec: Any) -> None:
        self.env_id = env_id
        self.shape = shape
        self.seed = seed
        self.spec = spec
        self.n_updates = 0

    def policy(self) -> Any:
        """The current agent (SB3-style ``predict``)."""
        raise NotImplementedError

    def dataset_size(self) -> int:
        """The size of the learner's data now (see :attr:`UpdateRecord.dataset_size`)."""
        raise NotImplementedError

    def env_kwargs(self) -> dict[str, Any]:
        """``gymnasium.make`` arguments of an environment its policy acts in (the bench's, with the
        agent's observation arguments)."""
        from rds_gym.bench.evaluate import env_kwargs

        return env_kwargs(self.policy(), self.shape)

    def close(self) -> None:
        """Release what the learner keeps open (an RL learner's training environment); a no-op here."""

    def update(
        self,
        segments: Sequence[Demonstration],
        pairs: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
        transitions: Any = None,
    ) -> UpdateRecord:
        """Learn from ``segments`` (all or nothing; ``pairs``: per segment, the observations the arm
        saw and the teacher's actions, used by HG-DAgger and ignored by the DS learners;
        ``transitions``: the episode's :class:`~rds_gym.teach.teacher.Transitions`, used by
        :class:`RLLearner` and ignored here)."""
        segs = _checked_segments(segments, int(self.spec.dim))
        if pairs is not None and len(pairs) != len(segs):
            raise ValueError(f"pairs must be given per segment: {len(pairs)} for {len(segs)} segments")
        offered = sum(s.n_samples for s in segs)
        if not segs:
            return UpdateRecord(0.0, 0, 0, self.dataset_size(), 0, "none")
        t0 = time.perf_counter()
        kept, samples = self._update(segs, None if pairs is None else list(pairs))
        seconds = time.perf_counter() - t0
        self.n_updates += 1
        return UpdateRecord(seconds, offered, kept, self.dataset_size(), samples, self.means)

    def _update(
        self, segments: list[Demonstration], pairs: list[tuple[np.ndarray, np.ndarray]] | None
    ) -> tuple[int, int]:
        """Update (swap in only on success); returns (points kept, environment samples)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r}, {self.env_id}, shape={self.shape!r}, seed={self.seed})"


def _checked_segments(segments: Any, dim: int) -> list[Demonstration]:
    if isinstance(segments, Demonstration) or not isinstance(segments, Sequence):
        raise TypeError(f"segments must be a list of Demonstration, got {type(segments).__name__}")
    out = []
    for i, s in enumerate(segments):
        if not isinstance(s, Demonstration):
            raise TypeError(f"segment {i} is a {type(s).__name__}, not a Demonstration")
        if s.dim != dim:
            raise ValueError(f"segment {i} has dim {s.dim}, the task has {dim}")
        if s.n_samples < 2:
            raise ValueError(f"segment {i} has {s.n_samples} point(s): a correction needs at least 2")
        out.append(s)
    return out


def dataset_size(learner: Any) -> int:
    """Training points of an incremental DS learner's GP (RDS, LMDS: its ``n_train``; GP+CLF-DM: its
    GP's; GP+CLF-DM+RDS: its RDS's)."""
    from rds_gym.ds.clfdm import CLFDM
    from rds_gym.generators.clfdm_rds import CLFDMRDS

    if isinstance(learner, CLFDMRDS):
        return int(learner.rds_.n_train) if learner.rds_ is not None else 0
    if isinstance(learner, CLFDM):
        return int(learner.gpds_.n_train)
    n = getattr(learner, "n_train", None)
    if n is None:
        raise TypeError(f"{type(learner).__name__} has no GP training set to count")
    return int(n)


class DSLearner(Learner):
    """A registered DS method: incremental (``add_demonstration``) or refitted (``refit``), fitted as the
    bench fits its row (:func:`rds_gym.agents.ds_settings.fit_bench_agent`: ``configs/ds.yml``'s
    settings chosen on the tuning shapes, where it has them), so a teaching session starts from the
    model the bench scores."""

    def __init__(
        self, method: str, env_id: str, shape: str | None, seed: int, spec: Any, **overrides: Any
    ) -> None:
        from rds_gym.agents.ds_settings import fit_bench_agent
        from rds_gym.catalogue import get_method

        super().__init__(env_id, shape, seed, spec)
        entry = get_method(method)
        self.name = method
        self.means = "add_demonstration" if entry.incremental else "refit"
        params = dict(overrides)
        if "random_state" in entry.defaults and "random_state" not in params:
            params["random_state"] = int(seed)
        t0 = time.perf_counter()
        self.agent = fit_bench_agent(spec, method, **params)  # the bench row's settings (configs/ds.yml)
        self.fit_seconds = time.perf_counter() - t0
        self.taught: list[Demonstration] = []
        """Every segment taught so far (a refit fits on them with the training demonstrations)."""

    def policy(self) -> Any:
        return self.agent

    def dataset_size(self) -> int:
        if self.means == "add_demonstration":
            return dataset_size(self.agent.learner)
        assert self.agent.train_demos_ is not None
        return int(sum(d.n_samples for d in self.agent.train_demos_))

    def _update(
        self, segments: list[Demonstration], pairs: list[tuple[np.ndarray, np.ndarray]] | None
    ) -> tuple[int, int]:
        from rds_gym.agents.ds_agent import _refit

        if self.means == "add_demonstration":
            before = dataset_size(self.agent.learner)
            updated = copy.copy(self.agent)  # add_demonstration swaps in a deep copy only on success
            for seg in segments:  # on this copy: self.agent keeps its learner if any of them fails
                updated.add_demonstration(seg)
            kept = dataset_size(updated.learner) - before
        else:
            assert self.agent.train_demos_ is not None
            n_train = len(self.agent.train_demos_) - len(self.taught)
            base = list(self.agent.train_demos_[:n_train])
            updated = _refit(self.agent, [*base, *self.taught, *segments])
            kept = sum(s.n_samples for s in segments)
        self.agent = updated
        self.taught = [*self.taught, *segments]
        return kept, 0


class BCLearner(Learner):
    """Behaviour cloning from the demonstrations (the bench's ``bc``), taught by HG-DAgger."""

    name = "bc"
    means = "hg-dagger"

    def __init__(
        self,
        env_id: str,
        shape: str | None,
        seed: int,
        spec: Any,
        agent_dir: str | Path | None = None,
        refit_epochs: int = BC_REFIT_EPOCHS,
        config: dict[str, Any] | None = None,
    ) -> None:
        from rds_gym.agents.bc_demos import demonstration_pairs
        from rds_gym.agents.learned import LearnedAgent
        from rds_gym.agents.training import train
        from rds_gym.agents.variant import get_variant

        super().__init__(env_id, shape, seed, spec)
        self.refit_epochs = validation.positive_int("refit_epochs", refit_epochs)
        t0 = time.perf_counter()
        if agent_dir is not None and (Path(agent_dir) / "agent.json").is_file():
            agent = LearnedAgent.load(Path(agent_dir))
            agent.check_compatible(env_id, shape)
        else:
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(agent_dir) if agent_dir is not None else Path(tmp) / "bc"
                train("bc", env_id, shape, 1, int(seed), out, config=config, eval_starts="none")
                agent = LearnedAgent.load(out)
        self.fit_seconds = time.perf_counter() - t0
        self.agent = agent
        self.section = get_variant("bc").plan(agent.meta["config"]).sections["bc"]
        obs, acts = demonstration_pairs(env_id, dict(agent.meta["env_kwargs"]), self.section, agent.seed)
        self.obs = obs
        self.acts = acts
        self.spec, self._space = self._observed_task()

    def _observed_task(self) -> tuple[Any, Any]:
        """The spec and observation space of the environment the agent was cloned in (its observation
        arguments: the reference points it observes)."""
        from rds_gym.envs import task_spec

        spec = task_spec(self.env_id, **dict(self.agent.meta["env_kwargs"]))  # no simulation needed
        return spec, spec.observation_space()

    def policy(self) -> Any:
        return self.agent

    def dataset_size(self) -> int:
        return int(len(self.obs))

    def segment_pairs(self, segment: Demonstration) -> tuple[np.ndarray, np.ndarray]:
        """Pairs along ``segment`` when the teacher gave none (a drawn stroke): as
        :func:`~rds_gym.agents.bc_demos.refit_with_demonstration` builds a handed-over
        demonstration's, the observation refers to the segment itself."""
        from rds_gym.agents.bc import teacher_action
        from rds_gym.agents.bc_demos import _observation

        spec, dt = self.spec, float(self.spec.control_dt)
        gain = float(self.section["tracking_gain"])
        rel = Demonstration(segment.pos, segment.vel, segment.t - segment.t[0])
        n = max(int(np.floor(rel.duration / dt)), 1)
        obs, acts = [], []
        for k in range(n + 1):
            t = min(k * dt, rel.duration)
            x = np.array([np.interp(t, rel.t, rel.pos[:, i]) for i in range(spec.dim)])
            v = np.array([np.interp(t, rel.t, rel.vel[:, i]) for i in range(spec.dim)])
            o = np.clip(_observation(spec, rel, k, x, v), self._space.low, self._space.high)
            obs.append(o.astype(np.float32))
            acts.append(teacher_action(rel, t, x, spec, gain))
        return np.stack(obs), np.stack(acts).astype(np.float32)

    def _update(
        self, segments: list[Demonstration], pairs: list[tuple[np.ndarray, np.ndarray]] | None
    ) -> tuple[int, int]:
        from rds_gym.agents.bc import behaviour_clone

        new_obs, new_acts = [], []
        width = int(self.obs.shape[1])
        for i, seg in enumerate(segments):
            if pairs is None:
                o, a = self.segment_pairs(seg)
            else:
                o = validation.finite_array(f"pairs[{i}] observations", pairs[i][0], ndim=2)
                a = validation.finite_array(f"pairs[{i}] actions", pairs[i][1], ndim=2)
                if o.shape[1] != width or a.shape != (o.shape[0], int(self.spec.dim)):
                    raise ValueError(
                        f"pairs[{i}]: observations must be (n, {width}) and actions (n, {self.spec.dim}), "
                        f"got {o.shape} and {a.shape}"
                    )
            new_obs.append(np.asarray(o, dtype=np.float32))
            new_acts.append(np.clip(np.asarray(a, dtype=np.float32), -1.0, 1.0))
        obs = np.concatenate([self.obs, *new_obs])
        acts = np.concatenate([self.acts, *new_acts])
        agent = self.agent
        assert agent.normalizer is not None  # bc agents always have their frozen statistics
        model = copy.copy(agent.model)  # the policy is the only part the fit changes: that is copied
        model.policy = copy.deepcopy(agent.model.policy)
        fitted = type(agent)(model, agent.normalizer, copy.deepcopy(agent.meta), agent.residual)
        loss = behaviour_clone(
            model, np.asarray(agent.normalizer.normalize_obs(obs)), acts, self.refit_epochs,
            int(self.section["batch_size"]), float(self.section["learning_rate"]),
            int(self.seed) + 1 + self.n_updates,
        )  # fmt: skip
        dist = getattr(model.policy, "action_dist", None)
        if dist is not None:  # the last batch's distribution holds graph tensors: no later deepcopy could
            dist.distribution = None
        fitted.meta["hg_dagger"] = {"pairs": len(obs), "final_mse": loss, "updates": self.n_updates + 1}
        self.agent, self.obs, self.acts = fitted, obs, acts
        return int(sum(len(o) for o in new_obs)), 0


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

    def update(
        self,
        segments: Sequence[Demonstration],
        pairs: Sequence[tuple[np.ndarray, np.ndarray]] | None = None,
        transitions: Any = None,
    ) -> UpdateRecord:
        """Learn from the episode's ``transitions`` (class docstring). The ``segments`` (checked as every
        learner checks them) and ``pairs`` are the teacher's steps again, which the transitions carry:
        they are not learned from twice."""
        from rds_gym.teach.teacher import Transitions

        segs = _checked_segments(segments, int(self.spec.dim))
        if transitions is None:
            if segs:
                raise ValueError(
                    "the sac-demo learner learns from a teaching episode's transitions (transitions=: "
                    "observations, executed actions, rewards); segments alone (a drawn stroke) have none"
                )
            return UpdateRecord(0.0, 0, 0, self.dataset_size(), 0, "none")
        if not isinstance(transitions, Transitions):
            raise TypeError(f"transitions must be a Transitions, got {type(transitions).__name__}")
        n_obs = int(np.prod(self.model.observation_space.shape))
        if transitions.obs.shape[1] != n_obs or transitions.actions.shape[1] != int(self.spec.dim):
            raise ValueError(
                f"transitions must have observations of {n_obs} and actions of {self.spec.dim} entries "
                f"(this learner's environment), got {transitions.obs.shape[1]} and "
                f"{transitions.actions.shape[1]}"
            )
        if len(transitions) == 0:
            return UpdateRecord(0.0, 0, 0, self.dataset_size(), 0, "none")
        t0 = time.perf_counter()
        kept, samples = self._learn(transitions)
        seconds = time.perf_counter() - t0
        self.n_updates += 1
        return UpdateRecord(seconds, len(transitions), kept, self.dataset_size(), samples, self.means)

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


def make_learner(name: str, env_id: str, shape: str | None, seed: int = 0, **opts: Any) -> Learner:
    """The learner ``name`` (one of :data:`LEARNERS`) fitted on ``env_id``'s training demonstrations
    (``shape`` for LasaDraw, ``None`` for JointReshape), ``seed`` its fit's seed.

    ``opts``: a DS method's settings (e.g. ``c_bar=5.0``); for ``bc``, ``agent_dir`` (where the cloned
    agent is cached: loaded if it is there, trained and saved there otherwise), ``refit_epochs`` and
    ``config`` (overrides of ``configs/bc.yml``'s entry, e.g. ``{"bc": {"epochs": 2}}`` in tests); for
    ``sac-demo`` (:class:`RLLearner`), ``fit_timesteps``, ``update_timesteps``, ``max_updates`` and
    ``config`` (overrides of ``configs/sac_demo.yml``'s entry).
    """

    import rds_gym  # noqa: F401  (registers the environments)
    from rds_gym.envs import ENV_IDS, task_spec

    validation.choice("learner", name, LEARNERS)
    validation.choice("env_id", env_id, ENV_IDS)
    seed = validation.non_negative_int("seed", seed)
    kwargs: dict[str, Any] = {} if shape is None else {"shape": shape}
    spec = task_spec(env_id, **kwargs)
    if name == "bc":
        return BCLearner(env_id, shape, seed, spec, **opts)
    if name in RL_LEARNERS:
        return RLLearner(env_id, shape, seed, spec, **opts)
    if name in ("Linear+LMDS", "SEDS+LMDS") and int(spec.dim) > 3:
        raise ValueError(f"{name} is defined in 2-D and 3-D only; {env_id} is {spec.dim}-D")
    return DSLearner(name, env_id, shape, seed, spec, **opts)
