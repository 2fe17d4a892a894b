"""How long a learned agent trains on the bench: its budget, read from curves on tuning data only.

``python -m rds_gym.agents.budget run --agent ppo|sac [--env lasa|joint] [--deadline HH:MM]`` trains the
agent's configured settings (``configs/<agent>.yml``: its search's adopted trial) on the search's tuning
data, scores its checkpoints by the search's objective, and writes ``<agent>_budget.csv`` / ``.md``
(``<agent>_joint_budget`` for JointReshape) in ``results/bench/tuning/``; ``summary`` rewrites them from
the runs done. Resumable: each (shape, seed) run's curve is kept in ``budget/<agent>-<env>/`` once its
run and its evaluations are done, and a second ``run`` trains only the missing runs.

Protocol, fixed before any run:

- **Data**: the search's task (:data:`rds_gym.agents.search_task.TASKS`): LasaDraw's tuning shapes, or
  JointReshape, with the search's seeds (:data:`~rds_gym.agents.search.TRIAL_SEEDS`) on each. No test
  shape and no reported start decides a budget (the bench's curves on the test shapes are reported and
  decide nothing).
- **Curve**: a checkpoint every :data:`GRID` env steps (PPO 25 k, SAC 10 k: the evaluation spacing the
  bench's samples-to-match uses) up to :data:`CEILING` (PPO 1 M, SAC 300 k: the longest runs a 2-core
  machine affords across a grid, ~40 and ~35 min each here); each checkpoint scored on the validation
  starts by the search's objective (:func:`~rds_gym.agents.search.validation_episodes`,
  :func:`~rds_gym.agents.search.episode_cost`), deterministic actions in the plain environment.
- **Rule** (:func:`flat_from`): ``c(b)`` the mean cost over runs at checkpoint ``b``; the budget is the
  smallest ``b`` from which no later checkpoint is lower by more than :data:`TOLERANCE` = 0.05 (in
  ``log10`` area: 12 %), ``min_{b' > b} c(b') >= c(b) - 0.05``. A curve still falling at the ceiling
  gives the ceiling, and the summary says so.
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import io
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import persistence, validation
from rds_gym.agents import search
from rds_gym.agents.learned import LearnedAgent
from rds_gym.agents.training import train

AGENTS: tuple[str, ...] = ("ppo", "sac")
"""The agents whose budget is read from a curve (BC trains from the demonstrations, 0 env steps)."""
CEILING: dict[str, int] = {"ppo": 1_000_000, "sac": 300_000}
GRID: dict[str, int] = {"ppo": 25_000, "sac": 10_000}
TOLERANCE = 0.05
"""How much lower (mean cost, log10 area) a later checkpoint must be for the curve not to be flat yet."""
RESULTS_DIR = search.RESULTS_DIR


def flat_from(steps: list[int], costs: list[float], tolerance: float = TOLERANCE) -> int:
    """The smallest ``steps[i]`` from which no later cost is lower than ``costs[i] - tolerance``
    (``steps`` increasing; the last step if only the end is flat)."""
    if len(steps) != len(costs) or not steps:
        raise ValueError(f"steps and costs must be as long and not empty, got {len(steps)} and {len(costs)}")
    if any(b <= a for a, b in zip(steps, steps[1:], strict=False)):
        raise ValueError(f"steps must increase, got {steps}")
    c = validation.finite_array("costs", costs, ndim=1)
    later_min = np.minimum.accumulate(c[::-1])[::-1]  # min over i..end
    for i in range(len(steps) - 1):
        if later_min[i + 1] >= c[i] - tolerance:
            return int(steps[i])
    return int(steps[-1])


def run_dir(agent: str, task: search.SearchTask, results: Path) -> Path:
    return results / "budget" / f"{agent}-{task.key}"


def curve_of_run(
    agent: str, task: search.SearchTask, unit: str | None, seed: int, workdir: Path
) -> list[dict[str, Any]]:
    """Train one run to the ceiling with a checkpoint every :data:`GRID` steps; each checkpoint's
    validation cost, SEA median and success (a row per checkpoint, in order of steps)."""
    out = workdir / f"{task.label(unit)}_s{seed}"
    t0 = time.perf_counter()
    train(agent, task.env_id, unit, CEILING[agent], seed, out, eval_starts="none", save_freq=GRID[agent])
    train_s = time.perf_counter() - t0
    checkpoints = sorted(
        (out / "checkpoints").glob("steps_*"), key=lambda p: int(p.name.removeprefix("steps_"))
    )
    rows: list[dict[str, Any]] = []
    for path in [*checkpoints, out]:  # the final agent last
        model = LearnedAgent.load(path)
        steps = int(model.meta.get("env_steps") or CEILING[agent])
        if rows and steps <= rows[-1]["env_steps"]:
            continue  # the final agent is the last checkpoint
        episodes = search.validation_episodes(model, unit, task)
        costs = [search.episode_cost(s, ok, task.sea_floor) for s, ok in episodes]
        rows.append({
            "env_steps": steps, "cost": float(np.mean(costs)),
            "sea_median": float(np.median([s for s, _ in episodes])),
            "success": float(np.mean([ok for _, ok in episodes])), "train_s": train_s,
        })  # fmt: skip
    return rows


def run(
    agent: str,
    task: str | search.SearchTask = "lasa",
    results: Path = RESULTS_DIR,
    workdir: Path = Path("/tmp/rds_gym_budget"),
    deadline: dt.datetime | None = None,
) -> Path:
    """Train the runs not yet kept (unit by unit, seed by seed; none starts after ``deadline``, a UTC
    datetime), keep each run's curve, and write the summary; returns the Markdown file."""
    validation.choice("agent", agent, AGENTS)
    t = search.get_task(task)
    kept = run_dir(agent, t, results)
    kept.mkdir(parents=True, exist_ok=True)
    for seed in search.TRIAL_SEEDS:
        for unit in t.units:
            path = kept / f"{t.label(unit)}_s{seed}.json"
            if path.is_file():
                continue
            if deadline is not None and dt.datetime.now(dt.UTC) >= deadline:
                return write_summary(agent, t, results)
            rows = curve_of_run(agent, t, unit, seed, workdir / t.key)
            record = {"agent": agent, "task": t.key, "unit": t.label(unit), "seed": seed, "curve": rows}
            persistence.atomic_write_bytes(path, json.dumps(record, indent=1).encode())
            write_summary(agent, t, results)
    return write_summary(agent, t, results)


def read_runs(agent: str, task: search.SearchTask, results: Path) -> list[dict[str, Any]]:
    """The kept runs (``ValueError`` naming a file that is not one of this agent's and task's)."""
    out = []
    for path in sorted(run_dir(agent, task, results).glob("*.json")):
        rec = json.loads(path.read_text())
        if not isinstance(rec, dict) or rec.get("agent") != agent or rec.get("task") != task.key:
            raise ValueError(f"{path} is not a {agent} budget run on {task.key}")
        if not isinstance(rec.get("curve"), list) or not rec["curve"]:
            raise ValueError(f"{path} has no curve")
        out.append(rec)
    return out


def mean_curve(runs: list[dict[str, Any]]) -> tuple[list[int], list[float]]:
    """The checkpoints every run has, and the mean cost over runs at each."""
    common = sorted(set.intersection(*({int(r["env_steps"]) for r in rec["curve"]} for rec in runs)))
    by_run = [{int(r["env_steps"]): float(r["cost"]) for r in rec["curve"]} for rec in runs]
    return common, [float(np.mean([b[s] for b in by_run])) for s in common]


def chosen_budget(agent: str, task: str | search.SearchTask = "lasa", results: Path = RESULTS_DIR) -> int:
    """The budget the rule gives on every kept run (``ValueError`` unless every planned run is kept)."""
    t = search.get_task(task)
    runs = read_runs(agent, t, results)
    planned = len(search.TRIAL_SEEDS) * len(t.units)
    if len(runs) != planned:
        raise ValueError(f"{agent}'s budget check on {t.key} has {len(runs)} of its {planned} runs")
    return flat_from(*mean_curve(runs))


def write_summary(agent: str, task: search.SearchTask, results: Path) -> Path:
    """``<stem>_budget.csv`` (a row per run and checkpoint) and ``.md`` (the mean curve, the budget)."""
    runs = read_runs(agent, task, results)
    stem = task.file_stem(agent).removesuffix("_search") + "_budget"
    md = results / f"{stem}.md"
    planned = len(search.TRIAL_SEEDS) * len(task.units)
    flag = "" if task.key == "lasa" else f" --env {task.key}"
    units, seeds = ", ".join(task.label(u) for u in task.units), ", ".join(map(str, search.TRIAL_SEEDS))
    lines = [
        f"# {agent.upper()}'s training budget, from its validation curve ({task.key})",
        "",
        f"Written by `python -m rds_gym.agents.budget run --agent {agent}{flag}`; the protocol and the rule "
        f"are in `rds_gym/agents/budget.py`'s docstring. Runs kept: {len(runs)} of {planned} "
        f"({units} × seeds {seeds}); "
        f"a checkpoint every {GRID[agent]} env steps up to {CEILING[agent]}.",
        "",
    ]
    if runs:
        buf = io.StringIO(newline="")
        writer = csv.writer(buf)
        writer.writerow(["unit", "seed", "env_steps", "cost", "sea_median", "success"])
        for rec in runs:
            for r in rec["curve"]:
                writer.writerow(
                    [rec["unit"], rec["seed"], r["env_steps"], r["cost"], r["sea_median"], r["success"]]
                )
        persistence.atomic_write_bytes(results / f"{stem}.csv", buf.getvalue().encode())
        steps, costs = mean_curve(runs)
        budget = flat_from(steps, costs)
        state = "" if len(runs) == planned else " (not every run is kept yet: not a decision)"
        falling = " The curve is still falling at the ceiling." if budget == steps[-1] else ""
        lines += [
            f"**Budget by the rule: {budget} env steps**{state}.{falling}",
            "",
            "| env steps | mean cost | " + " | ".join(f"{r['unit']} s{r['seed']}" for r in runs) + " |",
            "|---|---|" + "---|" * len(runs),
        ]
        by_run = [{int(r["env_steps"]): r for r in rec["curve"]} for rec in runs]
        for s, c in zip(steps, costs, strict=True):
            mark = " ←" if s == budget else ""
            cells = " | ".join(f"{b[s]['cost']:.3f}" for b in by_run)
            lines.append(f"| {s} | {c:.3f}{mark} | {cells} |")
    persistence.atomic_write_bytes(md, ("\n".join(lines) + "\n").encode())
    return md


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rds_gym.agents.budget", description=__doc__.split("\n\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for name in ("run", "summary"):
        p = sub.add_parser(name)
        p.add_argument("--agent", choices=AGENTS, required=True)
        p.add_argument("--env", choices=tuple(search.TASKS), default="lasa")
        p.add_argument("--results", type=Path, default=RESULTS_DIR)
        if name == "run":
            p.add_argument("--deadline", help="UTC HH:MM after which no new run starts")
            p.add_argument("--workdir", type=Path, default=Path("/tmp/rds_gym_budget"))
    args = parser.parse_args(argv)
    if args.command == "run":
        md = run(args.agent, args.env, args.results, args.workdir, search.parse_deadline(args.deadline))
    else:
        md = write_summary(args.agent, search.get_task(args.env), args.results)
    print(f"written {md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
