"""Train the learned-baseline grid: every agent x test shape x seed, resumable, one run at a time.

Each run is :func:`rds_gym.agents.training.train` with the agent's configured hyper-parameters, the
final agent saved in ``<out>/<agent>/<shape>/seed<k>/`` with its learning curve (``curve.csv``,
seen and held-out starts of the plain env). A run whose ``agent.json`` and ``train_summary.json``
exist is skipped, so rerunning the same command resumes the grid; a run interrupted midway restarts
from scratch. ``<out>/curves.csv`` (agent, shape, seed, env steps, SEA, success) is rewritten after
every run from all finished ones. Evaluating the trained agents under the issue's protocol (start
offsets, stall rate, intervals) is ``rds-gym bench``'s job.

Usage::

    OMP_NUM_THREADS=1 nice -n 10 python benchmarks/train_baselines_grid.py \\
        [--agents bc,sac,tqc,sac-demo,residual-sac] [--shapes Angle,GShape,Sshape,Snake] \\
        [--seeds 0,1,2,3,4] [--timesteps 200000] [--out results/bench/baselines_runs] [--dry-run]

The default budget, 200 k environment steps per run, is the issue's floor; ``bc`` spends none (its
budget argument is unused). On the 2-core development machine one SAC run of 200 k steps took ~3 h
under load (see ``results/bench/baselines_notes.md``), so the full grid needs an idle machine or
several.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

from rds_gym.agents.training import LASA_ENV_ID, train
from rds_gym.agents.variant import variant_names
from rds_gym.data import lasa

TEST_SHAPES = ("Angle", "GShape", "Sshape", "Snake")
AGENTS = ("bc", "sac", "tqc", "sac-demo", "residual-sac")


def run_dir(out: Path, agent: str, shape: str, seed: int) -> Path:
    return out / agent / shape / f"seed{seed}"


def done(path: Path) -> bool:
    return (path / "agent.json").is_file() and (path / "train_summary.json").is_file()


def write_curves(out: Path, agents: list[str], shapes: list[str], seeds: list[int]) -> Path:
    """``curves.csv`` from every finished run's ``curve.csv``."""
    rows = []
    for agent in agents:
        for shape in shapes:
            for seed in seeds:
                path = run_dir(out, agent, shape, seed)
                if not done(path) or not (path / "curve.csv").is_file():
                    continue
                with open(path / "curve.csv", newline="") as fh:
                    for r in csv.DictReader(fh):
                        rows.append(
                            {
                                "agent": agent,
                                "shape": shape,
                                "seed": seed,
                                "env_steps": r["env_steps"],
                                "sea": r.get("train_path_sea", r.get("train_sea")),
                                "success": r["train_success"],
                                "heldout_sea": r.get("heldout_path_sea", r.get("heldout_sea", "")),
                                "heldout_success": r.get("heldout_success", ""),
                            }
                        )
    target = out / "curves.csv"
    out.mkdir(parents=True, exist_ok=True)
    with open(target, "w", newline="") as fh:
        keys = ["agent", "shape", "seed", "env_steps", "sea", "success", "heldout_sea", "heldout_success"]
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows(rows)
    return target


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--agents", default=",".join(AGENTS))
    parser.add_argument("--shapes", default=",".join(TEST_SHAPES))
    parser.add_argument("--seeds", default="0,1,2,3,4")
    parser.add_argument("--timesteps", type=int, default=200_000)
    parser.add_argument("--out", type=Path, default=Path("results/bench/baselines_runs"))
    parser.add_argument("--dry-run", action="store_true", help="list the runs still to do")
    args = parser.parse_args(argv)
    agents = [a for a in args.agents.split(",") if a]
    shapes = [s for s in args.shapes.split(",") if s]
    seeds = [int(s) for s in args.seeds.split(",") if s]
    for a in agents:
        if a not in variant_names():
            parser.error(f"unknown agent {a!r}; registered: {', '.join(variant_names())}")
    for s in shapes:
        if s not in lasa.NAMES:
            parser.error(f"unknown shape {s!r}")
    todo = [(a, s, k) for a in agents for s in shapes for k in seeds if not done(run_dir(args.out, a, s, k))]
    print(f"{len(todo)} of {len(agents) * len(shapes) * len(seeds)} runs to do", flush=True)
    if args.dry_run:
        for a, s, k in todo:
            print(f"  {a} {s} seed {k}")
        return 0
    for a, s, k in todo:
        t0 = time.perf_counter()
        result = train(a, LASA_ENV_ID, s, args.timesteps, k, run_dir(args.out, a, s, k), eval_starts="all")
        last = result.curve[-1]
        sea = last.get("train_path_sea", last["train_sea"])
        print(
            f"{a} {s} seed {k}: {result.env_steps} env steps, {time.perf_counter() - t0:.0f} s, "
            f"seen SEA {sea:.0f}, success {last['train_success']:.2f}",
            flush=True,
        )
        write_curves(args.out, agents, shapes, seeds)
    write_curves(args.out, agents, shapes, seeds)
    return 0


if __name__ == "__main__":
    sys.exit(main())
