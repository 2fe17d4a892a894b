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
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.data import Demonstration
from rds_gym.teach.learner_base import Learner, UpdateRecord
from rds_gym.teach.rl_learner import RL_FIT_TIMESTEPS, RL_UPDATE_TIMESTEPS, RLLearner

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

BC_REFIT_EPOCHS = 30
"""Epochs of one HG-DAgger refit (the first fit takes the config's 200 from random weights; a refit
starts from the current policy, which already fits all but the new pairs; 30 epochs over the union
keep one refit within a few seconds on one core, so a teaching session of ten episodes stays short)."""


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
        self,
        segments: list[Demonstration],
        pairs: list[tuple[np.ndarray, np.ndarray]] | None,
        transitions: Any = None,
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
        self,
        segments: list[Demonstration],
        pairs: list[tuple[np.ndarray, np.ndarray]] | None,
        transitions: Any = None,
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
