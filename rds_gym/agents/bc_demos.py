"""The ``bc`` learned baseline: behaviour cloning from the demonstrations alone, 0 environment steps.

Unlike bc-ppo's data (:func:`rds_gym.agents.bc.demonstration_pairs` drives the environment with the
teacher, ~4 k steps per shape), the training pairs here are built from the training demonstrations
without building any environment (:func:`demonstration_pairs`; the task spec from the id and the
arguments, :func:`rds_gym.envs.task_spec`, holds the observation layout and its bounds). For each
training demonstration and control time ``t_k = k * control_dt`` up to its end plus ``tail_s``, the
observation is the one the environment would show an arm on the demonstration
(:func:`demo_observation`: position, velocity, phase and, with the env's ``reference_offsets``, the
reference points ahead relative to the position, built by the task's layout from the episode's
guide, ``references[i]`` for a start on training demonstration ``i``), labelled with the teacher's
action there (:func:`rds_gym.agents.bc.teacher_action`). ``noisy_copies`` more copies perturb
position and velocity with Gaussian noise, labelled by the teacher at the perturbed position (DART's
idea without the rollouts).

Noise units. The section's ``position_noise`` and ``velocity_noise`` are given in LasaDraw's units,
mm and mm/s at its top speed ``max_speed`` = 100 mm/s (:data:`NOISE_MAX_SPEED`), where they were
derived and searched: DART's action noise 0.2 is ``velocity_noise`` = 0.2 x 100 = 20 mm/s, and the
deviation it causes under the teacher's tracking gain 5 /s is ``position_noise`` =
``20 sqrt(0.025 / (2 * 5))`` = 1 mm. Both are proportional to the top speed (the noise is in action
units; the deviation is the velocity noise times ``sqrt(control_dt / (2 K))``), so a task applies
them scaled by ``spec.max_speed / NOISE_MAX_SPEED`` (:func:`task_noise`): exactly the given values on
LasaDraw (factor 1.0), and on JointReshape (``max_speed`` 2 rad/s, the same control step) 0.02 times
them, the base's 0.02 rad and 0.4 rad/s (DART's 0.2 of 2 rad/s), the configured search best's
0.035 rad and 0.53 rad/s. (The goal tolerance is no such scale: LasaDraw's 1 mm is LASA's precision,
JointReshape's 0.27 rad what the arm holds under PPO's initial exploration noise; 1.77 tolerances
there would be 0.48 rad per joint, more than half the demonstrated 0.92 rad line.) ``tracking_gain``
(/s) and ``tail_s`` (s) have the same meaning in every task.

The policy is SB3 PPO's ``MlpPolicy`` (so the agent saves, loads and evaluates like every learned
agent), its Gaussian mean fitted by :func:`rds_gym.agents.bc.behaviour_clone` on observations
normalised by statistics of the BC data, frozen. No PPO step is taken: the budget passed to
``train`` is unused and the agent records ``env_steps = 0``. Config ``configs/bc.yml`` (zoo format;
its ``bc`` section in the file's top-level ``rds_gym_bc`` table, which the zoo never reads). Both
environments: LasaDraw's references are its demonstrations; JointReshape's (the whole motions from
the seven starts) are the training demonstrations sampled more finely, so the pairs follow the
100-point demonstrations and observe the reference the environment observes.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from rds_gym import validation
from rds_gym.agents.bc import FrozenRunningMeanStd, behaviour_clone, teacher_action
from rds_gym.agents.config import Plan
from rds_gym.agents.episodes import train_demos
from rds_gym.agents.variant import TrainContext, Variant, get_variant
from rds_gym.data import Demonstration
from rds_gym.envs import task_spec
from rds_gym.envs.tasks.lasa_draw import DEFAULT_MAX_SPEED as LASA_MAX_SPEED
from rds_gym.envs.tasks.scoring import aligned_reference

__all__ = [
    "BC_DEMO_DEFAULTS",
    "NOISE_MAX_SPEED",
    "BCVariant",
    "demo_observation",
    "demonstration_pairs",
    "refit_with_demonstration",
    "task_noise",
]

BC_DEMO_DEFAULTS: dict[str, Any] = {
    "noisy_copies": 8,
    "position_noise": 1.0,
    "velocity_noise": 20.0,
    "tracking_gain": 5.0,
    "tail_s": 1.0,
    "epochs": 200,
    "batch_size": 256,
    "learning_rate": 1e-3,
}
"""The ``bc`` section's defaults: the base the search started from (``configs/bc.yml`` holds its best trial,
:data:`rds_gym.agents.search.ADOPTED`), filling what a config does not give."""


NOISE_MAX_SPEED = LASA_MAX_SPEED
"""The top speed (task units/s) the section's ``position_noise`` and ``velocity_noise`` are given at:
LasaDraw's default ``max_speed``, 100 mm/s (module notes, *Noise units*)."""


def task_noise(spec: Any, section: dict[str, Any]) -> tuple[float, float]:
    """The position and velocity noise (standard deviations, the task's units and units/s) of the
    section's ``position_noise`` and ``velocity_noise``: scaled by ``spec.max_speed / NOISE_MAX_SPEED``
    (module notes, *Noise units*; exactly the given values on LasaDraw at its default top speed).
    ``ValueError`` naming the key if one is negative or not finite."""
    scale = float(spec.max_speed) / NOISE_MAX_SPEED
    position = validation.non_negative("position_noise", section["position_noise"])
    velocity = validation.non_negative("velocity_noise", section["velocity_noise"])
    return position * scale, velocity * scale


def demo_observation(spec: Any, index: int, k: int, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The observation at step ``k`` of an episode on reference ``index``, at ``x`` with velocity ``v``.

    As the environment builds it (``[x, v, k dt / duration, r_{k+o} - x ...]``), unclipped.
    """
    return _observation(spec, spec.references[index], k, x, v)


def _observation(spec: Any, ref: Any, k: int, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """:func:`demo_observation` with the reference ``ref`` (a :class:`~rds_gym.data.Demonstration`),
    built by the task's own layout (``spec.observation_layout``)."""
    layout = spec.observation_layout
    offsets = layout.reference_offsets
    ahead = aligned_reference(ref, spec.control_dt, k + max(offsets)) if offsets else np.zeros((1, spec.dim))
    phase = k * spec.control_dt / ref.duration
    return np.array(layout.values(np.asarray(x, float), np.asarray(v, float), phase, ahead, k))


def demonstration_pairs(
    env_id: str,
    env_kwargs: dict[str, Any],
    section: dict[str, Any],
    seed: int,
    extra: Demonstration | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Observation / teacher-action pairs built from the training demonstrations (no env step).

    ``extra``, a demonstration handed over later (:func:`refit_with_demonstration`), adds its pairs
    after those of the training demonstrations (which stay the very same pairs), its observations
    referring to itself: the reference an agent observes when it is scored against it.
    """
    spec = task_spec(env_id, **env_kwargs)  # no simulation: the spec holds the layout and its bounds
    space = spec.observation_space()
    position_noise, velocity_noise = task_noise(spec, section)
    rng = np.random.default_rng(seed)
    obs_list: list[np.ndarray] = []
    act_list: list[np.ndarray] = []
    demos = [(spec.demonstrations[i], spec.references[i]) for i in train_demos(spec)]
    if extra is not None:
        if extra.dim != spec.dim:
            raise ValueError(f"demonstration dim {extra.dim} != the env's task dim {spec.dim}")
        demos.append((extra, extra))
    for demo, ref in demos:
        n = int(np.ceil((demo.duration + float(section["tail_s"])) / spec.control_dt))
        track = aligned_reference(demo, spec.control_dt, n)
        for copy_index in range(1 + int(section["noisy_copies"])):
            for k in range(n + 1):
                t = k * spec.control_dt
                x = track[k].copy()
                if t <= demo.duration:
                    td = float(demo.t[0]) + t
                    v = np.array([np.interp(td, demo.t, demo.vel[:, i]) for i in range(spec.dim)])
                else:
                    v = np.zeros(spec.dim)  # at rest at the demonstration's end
                if copy_index > 0:
                    x = x + position_noise * rng.standard_normal(spec.dim)
                    v = v + velocity_noise * rng.standard_normal(spec.dim)
                o = np.clip(_observation(spec, ref, k, x, v), space.low, space.high)
                obs_list.append(o.astype(np.float32))
                act_list.append(
                    teacher_action(demo, float(demo.t[0]) + t, x, spec, float(section["tracking_gain"]))
                )
    return np.stack(obs_list), np.stack(act_list).astype(np.float32)


class BCVariant(Variant):
    """Behaviour cloning from demonstrations only (config ``configs/bc.yml``); no environment step."""

    name = "bc"
    algo_name = "PPO"
    config_file = "bc.yml"
    sections = {"bc": BC_DEMO_DEFAULTS}
    steps_environment = False

    def check(self, plan: Plan) -> None:
        super().check(plan)
        bc = plan.sections["bc"]
        validation.non_negative_int("noisy_copies", bc["noisy_copies"])
        for key in ("position_noise", "velocity_noise", "tail_s"):
            validation.non_negative(key, bc[key])
        for key in ("tracking_gain", "learning_rate"):
            validation.positive(key, bc[key])
        for key in ("epochs", "batch_size"):
            validation.positive_int(key, bc[key])
        if plan.normalize is None or not plan.normalize.get("norm_obs", True):
            raise ValueError("bc needs normalize (observations): the cloned network sees normalised inputs")

    def before_model(self, ctx: TrainContext) -> int:
        ctx.data["bc"] = demonstration_pairs(ctx.env_id, ctx.env_kwargs, ctx.plan.sections["bc"], ctx.seed)
        return 0

    def after_model(self, ctx: TrainContext) -> None:
        bc = ctx.plan.sections["bc"]
        obs, acts = ctx.data.pop("bc")
        rms = FrozenRunningMeanStd(shape=obs.shape[1:])
        rms.mean = obs.mean(axis=0).astype(np.float64)
        rms.var = obs.var(axis=0).astype(np.float64)
        rms.count = float(len(obs))
        ctx.normalizer.obs_rms = rms
        loss = behaviour_clone(
            ctx.model, np.asarray(ctx.normalizer.normalize_obs(obs)), acts, int(bc["epochs"]),
            int(bc["batch_size"]), float(bc["learning_rate"]), ctx.seed,
        )  # fmt: skip
        ctx.meta["bc"] = {**bc, "pairs": len(obs), "demo_steps": 0, "final_mse": loss}

    def learn(self, ctx: TrainContext, steps: int, callback: Any, progress_bar: bool, resume: bool) -> None:
        """No learning from the environment: the cloned policy is the agent."""


def refit_with_demonstration(agent: Any, demo: Demonstration) -> Any:
    """A copy of the ``bc`` :class:`~rds_gym.agents.learned.LearnedAgent` ``agent`` refitted on its data
    plus ``demo``; ``agent`` is left unchanged. 0 environment steps.

    Its data are rebuilt from its recorded configuration and seed (:func:`demonstration_pairs`: the same
    pairs it was cloned from) and ``demo``'s pairs added; the copy's policy, warm-started from the
    agent's, is fitted on them by :func:`rds_gym.agents.bc.behaviour_clone` with its own settings
    (epochs, batch size, learning rate), its observations scaled by the agent's frozen statistics (the
    inputs keep their meaning).
    """
    import copy

    if agent.variant != "bc":
        raise TypeError(f"refit_with_demonstration refits a bc agent, not {agent.variant}")
    if agent.normalizer is None:
        raise ValueError("a bc agent has observation statistics (bc needs normalize); this one has none")
    bc = get_variant("bc").plan(agent.meta["config"]).sections["bc"]
    obs, acts = demonstration_pairs(agent.env_id, dict(agent.meta["env_kwargs"]), bc, agent.seed, extra=demo)
    model = copy.copy(agent.model)  # the policy is the only part the fit changes: that is copied
    model.policy = copy.deepcopy(agent.model.policy)
    fitted = type(agent)(model, agent.normalizer, copy.deepcopy(agent.meta), agent.residual)
    loss = behaviour_clone(
        model, np.asarray(agent.normalizer.normalize_obs(obs)), acts, int(bc["epochs"]),
        int(bc["batch_size"]), float(bc["learning_rate"]), agent.seed,
    )  # fmt: skip
    fitted.meta["bc_refit"] = {"pairs": len(obs), "final_mse": loss}
    return fitted
