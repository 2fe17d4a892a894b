"""The bench's grids: which agents run on which shapes and seeds, under which protocol, as jobs.

:class:`Grid` holds a grid (DS agents and learned agents, their shapes, seeds and budgets, the
protocol); :data:`FULL`, :data:`QUICK`, :data:`SKILL`, :data:`QUICK_SKILL`, :data:`NEWDEMO` and
:data:`QUICK_NEWDEMO` are the bench's; :func:`grid_jobs` turns one into its
:class:`~rds_gym.bench.runner.Job` list.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from rds_gym.agents.variant import PPO_VARIANTS
from rds_gym.bench.protocol import (
    FULL_PROTOCOL,
    NEWDEMO_PROTOCOL,
    QUICK_NEWDEMO_PROTOCOL,
    QUICK_PROTOCOL,
    QUICK_SKILL_PROTOCOL,
    SKILL_PROTOCOL,
    SKILL_TEST_SHAPES,
    TEST_SHAPES,
    TUNING_SHAPES,
    Protocol,
)
from rds_gym.bench.runner import Job
from rds_gym.catalogue import TABLE_I

__all__ = [
    "Grid",
    "QUICK",
    "FULL",
    "SKILL",
    "QUICK_SKILL",
    "NEWDEMO",
    "QUICK_NEWDEMO",
    "NEWDEMO_NOT_RUN",
    "TABLE_I_AGENTS",
    "grid_jobs",
    "TEST_SHAPES",
    "EXCLUDED_DS_AGENTS",
    "TUNING_SHAPES",
]

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"


@dataclass(frozen=True)
class Grid:
    """Which agents run where: DS agents (registry names) and learned agents (PPO, SAC, TQC, behaviour
    cloning, ...: :data:`rds_gym.agents.variant.REGISTRY` names), with shapes and seeds."""

    ds_agents: tuple[str, ...] | None
    """Registry names; ``None`` = every registered method."""
    ds_shapes: tuple[str, ...]
    learned_variants: tuple[str, ...] | None
    """Learned agents (:data:`rds_gym.agents.variant.REGISTRY` names); ``None`` = every registered one."""
    learned_shapes: tuple[str, ...]
    learned_seeds: tuple[int, ...]
    learned_timesteps: int
    """Every learned agent's budget (environment steps per run) unless :attr:`budgets` names it."""
    joint_ds_agents: tuple[str, ...] = ("Linear+RDS",)
    joint_learned_variants: tuple[str, ...] = ()
    joint_learned_timesteps: int = 0
    protocol: Protocol = field(default=FULL_PROTOCOL)
    """How every job of the grid is evaluated (offsets and draws)."""
    reference_agents: tuple[str, ...] = ()
    """Reference agents (:data:`rds_gym.agents.references.REFERENCE_AGENTS`) on the grid's learned
    shapes and on JointReshape: the floor and the ceiling of every normalised score."""
    smoke: bool = False
    """A smoke test (``--quick``): its summary says it checks the wiring and shows nothing about the
    agents."""
    budgets: tuple[tuple[str, int], ...] = ()
    """(learned agent, budget) pairs on LASA that replace :attr:`learned_timesteps`: each agent runs until
    its own learning curves flatten (``results/bench/baselines_notes.md`` shows where they do)."""
    joint_references: bool = True
    """Whether the :attr:`reference_agents` also run on JointReshape."""

    def budget(self, agent: str) -> int:
        """The environment steps one LASA run of learned ``agent`` gets."""
        return dict(self.budgets).get(agent, self.learned_timesteps)


def _all_single() -> tuple[str, ...]:
    from rds_gym.data import lasa

    return tuple(lasa.SINGLE_NAMES)


TABLE_I_AGENTS = TABLE_I  # the catalogue's one order

QUICK = Grid(
    ds_agents=TABLE_I_AGENTS,
    ds_shapes=("Angle", "Sshape"),
    # the PPO baselines but the KL-anchored one (its wiring is bc-ppo's), and behaviour cloning
    learned_variants=(*(v for v in PPO_VARIANTS if v != "bc-ppo-kl"), "bc"),
    learned_shapes=("Angle",),
    learned_seeds=(0,),
    learned_timesteps=40_000,
    protocol=QUICK_PROTOCOL,
    smoke=True,
)
"""Two test shapes, the Table I agents, the PPO variants and behaviour cloning with a short budget
(40 k steps: the wiring, not a result; bc-ppo spends 20 k of them on its value warm-up), both
environments, the offsets with 2 draws on Sshape: the same tables and figures as the full bench."""

FULL = Grid(
    ds_agents=None,
    ds_shapes=("*",),
    # The learned agents this track was run with; the residuals on the fitted Linear+RDS model
    # (rds-residual-*) belong to the skill track, whose information rule they were built for.
    learned_variants=(
        "ppo",
        "bc-ppo",
        "bc-ppo-kl",
        "residual-ppo",
        "bc",
        "sac",
        "tqc",
        "sac-demo",
        "residual-sac",
    ),  # fmt: skip
    learned_shapes=TEST_SHAPES,
    learned_seeds=(0, 1, 2, 3, 4),
    learned_timesteps=200_000,
    # No learned agent on JointReshape here: the learned agents there are the skill track's (their
    # observation the training reference, their settings searched on the task's validation starts).
    # This track's PPO there saw no reference and ran the former LASA base untuned; its 2 of 5 runs
    # were withdrawn with that.
    protocol=FULL_PROTOCOL,
    # PPO from scratch was still falling at 200 k (19 of 20 runs) and flattens at 400-600 k on the
    # test shapes; bc-ppo and residual-ppo flatten at 700-800 k, bc-ppo-kl's Sshape curve still
    # falls at 1 M (the 1 M checks in results/bench-budget/); SAC's curves are flat from ~84 k.
    budgets=(
        ("ppo", 1_000_000),
        ("bc-ppo", 1_000_000),
        ("residual-ppo", 1_000_000),
        ("bc-ppo-kl", 1_000_000),
    ),
)
"""Every DS agent on all 26 shapes (offset starts on the 4 test shapes); the learned agents on the 4
test shapes (easy to hard, :mod:`rds_gym.bench.protocol`) × 5 seeds, 200 k environment steps each
except PPO from scratch, bc-ppo, residual-ppo and bc-ppo-kl (1 M, :attr:`Grid.budgets`); Linear+RDS alone
on JointReshape."""


SKILL = Grid(
    ds_agents=("Linear+RDS", "SEDS+RDS", "Linear+LMDS", "SEDS+LMDS", "SEDS", "DMP", "GP+CLFDM"),
    ds_shapes=SKILL_TEST_SHAPES,
    # The headline learned families, 5 seeds each (bc-ppo-kl, the offsets track's best row, too).
    learned_variants=("bc", "sac", "ppo", "bc-ppo-kl", "rds-residual-ppo", "rds-residual-sac"),
    learned_shapes=SKILL_TEST_SHAPES,
    learned_seeds=(0, 1, 2, 3, 4),
    learned_timesteps=200_000,
    joint_ds_agents=("Linear+RDS",),
    # JointReshape's learned agents observe the training reference (their configs' entries); their
    # settings come from the task's own search (python -m rds_gym.agents.search run --env joint).
    joint_learned_variants=("ppo", "sac"),
    joint_learned_timesteps=200_000,
    protocol=SKILL_PROTOCOL,
    reference_agents=("zero", "base-ds", "tracker"),
    budgets=(("ppo", 1_000_000), ("bc-ppo-kl", 1_000_000), ("rds-residual-ppo", 1_000_000)),
)
"""The skill track: no agent observes the scored demonstration (:data:`SKILL_PROTOCOL`). The DS
methods of Table I and GP+CLF-DM, the reference agents, and behaviour cloning, SAC and PPO from
scratch, bc-ppo-kl and residual PPO / SAC on the fitted Linear+RDS agent
(:mod:`rds_gym.agents.rds_residual`; their registered configurations, budgets as their base
learners') on the 8 :data:`~rds_gym.bench.protocol.SKILL_TEST_SHAPES` × 5 seeds; on JointReshape
Linear+RDS, the reference agents, and PPO and SAC × 5 seeds. Records are matched by job id, so an
agent or seed added here adds jobs and leaves every stored record of the others in the grid."""

QUICK_SKILL = Grid(
    ds_agents=("Linear+RDS",),
    ds_shapes=("Sshape",),
    learned_variants=("bc",),
    learned_shapes=("Sshape",),
    learned_seeds=(0,),
    learned_timesteps=40_000,
    joint_ds_agents=("Linear+RDS",),
    protocol=QUICK_SKILL_PROTOCOL,
    reference_agents=("zero", "base-ds", "tracker"),
    smoke=True,
)
"""The skill track's wiring on one shape (a smoke test, not a result)."""


NEWDEMO_NOT_RUN: dict[str, str] = {
    name: "its record on this track would come from training it again inside this grid "
    "(results/newdemo/models) at the skill grid's budget, the skill track's largest cost a second time, "
    "since the skill track's trained models are not kept with the results and the bench cannot evaluate "
    "another track's saved model under this protocol; short trainings from one seed are bit-identical "
    "(so a retrain should be the same agent) but that is not checked at the full budget"
    for name in ("sac", "ppo")
}
"""The skill grid's reference-conditioned RL agents the new-demonstration grid does not run yet, with
the reason (the summary lists them). Their hand-over is implemented (``LearnedAgent.with_demonstration``:
they observe the demonstration as their reference, zero-shot). The offsets grid's other learned
variants (bc-ppo, bc-ppo-kl, residual-ppo, tqc, sac-demo, residual-sac) are not skill-track agents;
most of their offsets records do not record the configuration they trained with, so a retrain here
could not be checked against them."""

NEWDEMO = Grid(
    ds_agents=SKILL.ds_agents,
    ds_shapes=SKILL_TEST_SHAPES,
    learned_variants=("bc",),
    learned_shapes=SKILL_TEST_SHAPES,
    learned_seeds=(0, 1, 2),
    learned_timesteps=200_000,
    joint_ds_agents=(),
    protocol=NEWDEMO_PROTOCOL,
    reference_agents=("zero", "base-ds", "tracker"),
    joint_references=False,
)
"""The new-demonstration track (:data:`NEWDEMO_PROTOCOL`): before each episode the demonstration it is
scored against is handed to the agent by its own means (``with_demonstration``). The DS agents of
:data:`SKILL` (incremental ones through ``add_demonstration``, SEDS and DMP refitted on the training
demonstrations plus it), the reference agents (unchanged: floors and ceiling), and behaviour cloning
(refitted on its data plus it; 0 environment steps, its budget unused; its training is bit-identical
from its seed, so its agent here is the skill track's) × 3 seeds, on the 8
:data:`~rds_gym.bench.protocol.SKILL_TEST_SHAPES`; LasaDraw only (JointReshape has one demonstration,
the training one: nothing new to hand over). Not yet run: SAC and PPO, the skill grid's
reference-conditioned RL agents (:data:`NEWDEMO_NOT_RUN` says why)."""

# The skill track's quick wiring on the new-demonstration protocol, without its joint-space jobs.
QUICK_NEWDEMO = replace(
    QUICK_SKILL, joint_ds_agents=(), protocol=QUICK_NEWDEMO_PROTOCOL, joint_references=False
)
"""The new-demonstration track's wiring on one shape (a smoke test, not a result)."""


EXCLUDED_DS_AGENTS: dict[str, str] = {
    "GP+CLFDM+RDS": "its RDS part learns only from demonstrations added after the base CLF-DM is fitted "
    "(partial_fit, the paper's case 3); fitted on the 3 training demonstrations at once it is GP+CLFDM "
    "exactly (identical in all 700 episodes of the previous bench)",
}
"""Registered methods the full grid leaves out, with the reason (summary and README say it)."""


def grid_jobs(grid: Grid, timesteps: int | None = None) -> list[Job]:
    """The jobs of ``grid`` (learned agents first: they are the long ones); ``timesteps`` overrides
    every learned agent's budget (:meth:`Grid.budget`)."""
    from rds_gym.catalogue import method_names

    ds_agents = (
        tuple(m for m in method_names() if m not in EXCLUDED_DS_AGENTS)
        if grid.ds_agents is None
        else grid.ds_agents
    )
    shapes = _all_single() if grid.ds_shapes == ("*",) else grid.ds_shapes

    def steps(agent: str) -> int:
        return grid.budget(agent) if timesteps is None else timesteps

    joint_steps = grid.joint_learned_timesteps if timesteps is None else timesteps
    # Shape-major: an interrupted run leaves whole shapes (every variant and seed) done.
    p = grid.protocol.name
    if grid.learned_variants is None:
        from rds_gym.agents.variant import variant_names

        learned = variant_names()
    else:
        learned = grid.learned_variants
    jobs = [
        Job(v, LASA, s, seed, steps(v), p)
        for s in grid.learned_shapes
        for seed in grid.learned_seeds
        for v in learned
    ]
    jobs += [
        Job(v, JOINT, None, seed, joint_steps, p)
        for v in grid.joint_learned_variants
        for seed in grid.learned_seeds
    ]
    # Reference agents next: every normalised score needs their floor and ceiling first.
    jobs += [Job(a, LASA, s, protocol=p) for s in grid.learned_shapes for a in grid.reference_agents]
    jobs += [Job(a, JOINT, None, protocol=p) for a in grid.reference_agents if grid.joint_references]
    # DS jobs on the offset shapes first: they are the long ones of the DS part.
    ordered = sorted(shapes, key=lambda s: not grid.protocol.runs_offsets(s))
    jobs += [Job(a, LASA, s, protocol=p) for s in ordered for a in ds_agents]
    jobs += [Job(a, JOINT, None, protocol=p) for a in grid.joint_ds_agents if a in ds_agents]
    return jobs
