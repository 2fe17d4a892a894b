"""The comparison bench: agents × shapes × seeds → ``results/bench/``.

``rds-gym bench`` runs the :data:`FULL` grid (resumable), ``rds-gym bench --quick`` the :data:`QUICK` one.
See :mod:`rds_gym.bench.evaluate` for the evaluation protocol shared by every agent,
:mod:`rds_gym.bench.runner` for jobs, the store and the backends, :mod:`rds_gym.bench.summary` for
the tables.
"""

from __future__ import annotations

from dataclasses import dataclass

from rds_gym.bench.runner import PPO_VARIANTS, Job, load_records, run_jobs

__all__ = [
    "Grid",
    "QUICK",
    "FULL",
    "TABLE_I_AGENTS",
    "grid_jobs",
    "Job",
    "run_jobs",
    "load_records",
    "PPO_VARIANTS",
]

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"


@dataclass(frozen=True)
class Grid:
    """Which agents run where: DS agents (registry names) and PPO variants, with shapes and seeds."""

    ds_agents: tuple[str, ...] | None
    """Registry names; ``None`` = every registered method."""
    ds_shapes: tuple[str, ...]
    ppo_variants: tuple[str, ...]
    ppo_shapes: tuple[str, ...]
    ppo_seeds: tuple[int, ...]
    ppo_timesteps: int
    joint_ds_agents: tuple[str, ...] = ("Linear+RDS",)
    joint_ppo_variants: tuple[str, ...] = ()
    joint_ppo_timesteps: int = 0


def _all_single() -> tuple[str, ...]:
    from rds_gym.data import lasa

    return tuple(lasa.SINGLE_NAMES)


TABLE_I_AGENTS = ("Linear+RDS", "Linear+RDS-gated", "Linear+LMDS", "SEDS", "SEDS+RDS", "SEDS+LMDS", "DMP")

QUICK = Grid(
    ds_agents=TABLE_I_AGENTS,
    ds_shapes=("Angle", "Sshape"),
    ppo_variants=PPO_VARIANTS,
    ppo_shapes=("Angle",),
    ppo_seeds=(0,),
    ppo_timesteps=40_000,
)
"""Two shapes, the Table I agents, short PPO (40 k steps: the wiring, not a result; bc-ppo spends 20 k
of them on its value warm-up), both environments: about 4 minutes on 2 idle cores."""

FULL = Grid(
    ds_agents=None,
    ds_shapes=("*",),
    ppo_variants=PPO_VARIANTS,
    ppo_shapes=("Angle", "Sshape", "GShape", "Snake"),
    ppo_seeds=(0, 1),
    ppo_timesteps=200_000,
    joint_ppo_variants=("ppo",),
    joint_ppo_timesteps=200_000,
)
"""Every DS agent on all 26 shapes; the three PPO variants on 4 shapes (easy to hard) × 2 seeds, 200 k
environment steps each (the tuning runs, at 300 k, had their best training-start checkpoint at or before
60 k steps on Sshape, bc-ppo's right after behaviour cloning); PPO from scratch on JointReshape × 2 seeds."""


def grid_jobs(grid: Grid, timesteps: int | None = None) -> list[Job]:
    """The jobs of ``grid`` (PPO first: they are the long ones); ``timesteps`` overrides PPO's budget."""
    from rds_gym.methods import method_names

    ds_agents = method_names() if grid.ds_agents is None else grid.ds_agents
    shapes = _all_single() if grid.ds_shapes == ("*",) else grid.ds_shapes
    steps = grid.ppo_timesteps if timesteps is None else timesteps
    joint_steps = grid.joint_ppo_timesteps if timesteps is None else timesteps
    # Shape-major: an interrupted run leaves whole shapes (every variant and seed) done.
    jobs = [
        Job(v, LASA, s, seed, steps)
        for s in grid.ppo_shapes
        for seed in grid.ppo_seeds
        for v in grid.ppo_variants
    ]
    jobs += [
        Job(v, JOINT, None, seed, joint_steps) for v in grid.joint_ppo_variants for seed in grid.ppo_seeds
    ]
    jobs += [Job(a, LASA, s) for s in shapes for a in ds_agents]
    jobs += [Job(a, JOINT, None) for a in grid.joint_ds_agents if a in ds_agents]
    return jobs
