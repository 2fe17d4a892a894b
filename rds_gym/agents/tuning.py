"""Tuning log of the PPO baselines: run named trials, record every outcome, write the table.

Trials are listed in a YAML file (default ``rds_gym/agents/configs/tuning_trials.yml``), each::

    - name: ppo-sshape-g995          # unique
      variant: ppo                   # a registered learned agent (rds_gym.agents.variant)
      shape: Sshape
      timesteps: 300000              # the budget (env steps, BC's included)
      seed: 0
      note: why this trial           # free text, copied to the table
      config: {gamma: 0.995, ...}    # overrides of the variant's YAML entry (top-level keys)

``run`` trains the trials that are not yet in the CSV, one at a time (resumable: a trial is recorded
only when it has finished), evaluates the saved final and best models with
:func:`rds_gym.agents.episodes.evaluate_starts` on the plain environment and appends one row per trial to
``--csv`` and one row per start to ``<csv stem>_starts.csv``; ``table`` rewrites the Markdown table
from the CSV (with ``<csv stem>_notes.md``, if it exists, above the table). Usage::

    python -m rds_gym.agents.tuning run [--only NAME ...] [--trials FILE] [--csv FILE] [--runs DIR]
    python -m rds_gym.agents.tuning table [--csv FILE] [--md FILE]
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml  # type: ignore[import-untyped]

from rds_gym import validation
from rds_gym.agents.config import CONFIG_DIR
from rds_gym.agents.episodes import LOOSE_FACTOR, evaluate_starts, evaluation_starts, summarize
from rds_gym.agents.learned import LearnedAgent
from rds_gym.agents.training import LASA_ENV_ID, plain_env, train
from rds_gym.agents.variant import variant_names
from rds_gym.envs import task_spec

TRIALS_FILE = CONFIG_DIR / "tuning_trials.yml"
BASE_FILE = CONFIG_DIR / "tuning_base.yml"
"""The frozen per-variant base the trials' ``config`` overrides (not the live recommended YAML)."""
DEFAULT_CSV = Path("results/bench/ppo_tuning.csv")
DEFAULT_RUNS = Path("runs/tuning")
COLUMNS = (
    "name", "variant", "shape", "seed", "timesteps", "env_steps", "wall_clock_s", "model",
    "train_success", "train_loose_success", "train_sea", "train_final_distance", "train_return",
    "heldout_success", "heldout_loose_success", "heldout_sea", "heldout_final_distance", "heldout_return",
    "best_env_steps", "best_train_success", "best_train_sea", "best_heldout_success", "best_heldout_sea",
    "per_start", "config", "note", "resolved_config",
)  # fmt: skip
START_COLUMNS = (
    "name", "model", "demo", "split", "success", "loose_success", "sea", "final_distance", "episode_return",
    "steps",
)  # fmt: skip

_RECORD_KEY = {"loose_success": "success_loose", "sea": "env_sea", "episode_return": "return"}
"""Column of the per-start CSV → key of :func:`rds_gym.agents.episodes.run_episode`'s record."""


def read_trials(path: Path) -> list[dict[str, Any]]:
    """The trials of a YAML file, checked (names unique, variants known, budgets positive)."""
    with open(path) as fh:
        trials = yaml.safe_load(fh) or []
    if not isinstance(trials, list):
        raise ValueError(f"{path} must hold a list of trials")
    seen: set[str] = set()
    for t in trials:
        if not isinstance(t, dict) or "name" not in t:
            raise ValueError(f"every trial needs a name, got {t!r}")
        if t["name"] in seen:
            raise ValueError(f"trial name {t['name']!r} is used twice in {path}")
        seen.add(t["name"])
        validation.choice("variant", t.get("variant"), variant_names())
        validation.positive_int("timesteps", t.get("timesteps"))
        validation.non_negative_int("seed", t.get("seed", 0))
    return trials


def _done(csv_path: Path) -> set[str]:
    if not csv_path.is_file():
        return set()
    with open(csv_path, newline="") as fh:
        return {row["name"] for row in csv.DictReader(fh)}


def _append(path: Path, columns: Sequence[str], rows: list[dict[str, Any]]) -> None:
    new = not path.is_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns))
        if new:
            writer.writeheader()
        writer.writerows(rows)


def _per_start(outcomes: list[dict[str, Any]]) -> str:
    """``d0:S/123`` per start: ``S`` success, ``s`` loose success only, ``-`` neither; then the SEA."""
    marks = []
    for o in outcomes:
        m = "S" if o["success"] else ("s" if o["success_loose"] else "-")
        marks.append(f"d{o['demo']}:{m}/{o['env_sea']:.0f}")
    return " ".join(marks)


def run_trial(trial: dict[str, Any], runs: Path, env_id: str = LASA_ENV_ID) -> tuple[dict, list[dict]]:
    """Train one trial, evaluate its final and best models; returns the summary row and per-start rows."""
    out = runs / trial["name"]
    with open(BASE_FILE) as fh:
        base = yaml.safe_load(fh)[trial["variant"]]
    result = train(
        trial["variant"], env_id, trial.get("shape"), int(trial["timesteps"]), int(trial.get("seed", 0)), out,
        config=trial.get("config"), eval_freq=trial.get("eval_freq"), base_config=base,
    )  # fmt: skip
    env = plain_env(env_id, trial.get("shape"))
    starts = evaluation_starts(task_spec(env))
    try:
        final = evaluate_starts(LearnedAgent.load(out), env, starts)
        best_dir = out / "best"
        best = (
            evaluate_starts(LearnedAgent.load(best_dir), env, starts)
            if (best_dir / "agent.json").is_file()
            else []
        )
        best_steps = json.loads((best_dir / "agent.json").read_text()).get("env_steps") if best else None
    finally:
        env.close()
    s_final, s_best = summarize(final), summarize(best) if best else {}
    row: dict[str, Any] = {
        "name": trial["name"], "variant": trial["variant"], "shape": trial.get("shape"),
        "seed": trial.get("seed", 0), "timesteps": trial["timesteps"], "env_steps": result.env_steps,
        "wall_clock_s": round(result.wall_clock_s, 1), "model": "final", **s_final,
        "best_env_steps": best_steps, "best_train_success": s_best.get("train_success"),
        "best_train_sea": s_best.get("train_sea"), "best_heldout_success": s_best.get("heldout_success"),
        "best_heldout_sea": s_best.get("heldout_sea"), "per_start": _per_start(final),
        "config": json.dumps(trial.get("config") or {}, sort_keys=True), "note": trial.get("note", ""),
        "resolved_config": (out / "config.json").read_text().replace("\n", " "),
    }  # fmt: skip
    start_rows = [
        {"name": trial["name"], "model": model, **{k: o[_RECORD_KEY.get(k, k)] for k in START_COLUMNS[2:]}}
        for model, outcomes in (("final", final), ("best", best))
        for o in outcomes
    ]
    return row, start_rows


def write_table(csv_path: Path, md_path: Path) -> None:
    """Rewrite the Markdown tuning table from the CSV (every trial, in the order run)."""
    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))

    def pct(v: str) -> str:
        return "" if v in ("", None) else f"{100 * float(v):.0f}%"

    def num(v: str, fmt: str = ".0f") -> str:
        return "" if v in ("", None) else format(float(v), fmt)

    header = f"""# PPO baselines: tuning log

Written by `python -m rds_gym.agents.tuning table` from `results/bench/ppo_tuning.csv` (trials run by
`python -m rds_gym.agents.tuning run`, defined in `rds_gym/agents/configs/tuning_trials.yml`). Every
trial is evaluated the same way: the plain `rds_gym/LasaDraw-v0` (no shaping, no start noise),
deterministic actions, one episode from each of the 3 training starts (demonstrations 0-2) and the 4
held-out starts (3-6). *Success*: the env's goal tolerance (1 mm) reached; *loose*: the episode ends
within {LOOSE_FACTOR:g} x the tolerance (5 mm). SEA: the env's end-of-episode SEA (mm²), mean over
the starts. Final distance in mm. *best*: the checkpoint with the best training-start success (then
SEA) among the periodic evaluations (held-out starts never select). Per start: `S` success, `s` loose
success only, `-` neither, then the SEA.
"""
    notes = csv_path.with_name(csv_path.stem + "_notes.md")
    lines = [*header.splitlines(), ""]
    if notes.is_file():  # the findings, written by hand beside the CSV, go above the table
        lines += [*notes.read_text().rstrip().splitlines(), ""]
    lines += [
        "| trial | variant | shape | steps | wall [s] | train succ / loose | train SEA | train dist | "
        "held-out succ / loose | held-out SEA | held-out dist "
        "| best @ steps: train succ / SEA, held-out succ / SEA "
        "| per start (final) | note |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        best = ""
        if r.get("best_env_steps"):
            best = (
                f"{int(float(r['best_env_steps']))}: "
                f"{pct(r['best_train_success'])} / {num(r['best_train_sea'])}, "
                f"{pct(r['best_heldout_success'])} / {num(r['best_heldout_sea'])}"
            )
        lines.append(
            f"| {r['name']} | {r['variant']} | {r['shape']} | {r['env_steps']} | {num(r['wall_clock_s'])} "
            f"| {pct(r['train_success'])} / {pct(r['train_loose_success'])} | {num(r['train_sea'])} "
            f"| {num(r['train_final_distance'], '.1f')} "
            f"| {pct(r['heldout_success'])} / {pct(r['heldout_loose_success'])} | {num(r['heldout_sea'])} "
            f"| {num(r['heldout_final_distance'], '.1f')} | {best} | {r['per_start']} | {r['note']} |"
        )
    lines += [
        "",
        "Configs: overrides of the variant's base in `rds_gym/agents/configs/tuning_base.yml` (the CSV's",
        "`resolved_config` column has each trial's complete configuration):",
        "",
    ]
    lines += [f"- `{r['name']}`: `{r['config']}`" for r in rows]
    md_path.write_text("\n".join(lines) + "\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rds_gym.agents.tuning", description=__doc__.split("\n\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="train and record the trials not yet in the CSV")
    run.add_argument("--trials", type=Path, default=TRIALS_FILE)
    run.add_argument("--only", nargs="*", help="run just these trial names")
    run.add_argument("--csv", type=Path, default=DEFAULT_CSV)
    run.add_argument("--runs", type=Path, default=DEFAULT_RUNS)
    table = sub.add_parser("table", help="rewrite the Markdown table from the CSV")
    table.add_argument("--csv", type=Path, default=DEFAULT_CSV)
    table.add_argument("--md", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.command == "table":
        write_table(args.csv, args.md or args.csv.with_suffix(".md"))
        return 0
    trials = read_trials(args.trials)
    if args.only:
        unknown = sorted(set(args.only) - {t["name"] for t in trials})
        if unknown:
            raise SystemExit(f"unknown trials {unknown}")
        trials = [t for t in trials if t["name"] in args.only]
    starts_csv = args.csv.with_name(args.csv.stem + "_starts.csv")
    for trial in trials:
        if trial["name"] in _done(args.csv):
            print(f"{trial['name']}: already recorded, skipped")
            continue
        print(
            f"{trial['name']}: training {trial['variant']} on {trial.get('shape')} for {trial['timesteps']}"
        )
        row, start_rows = run_trial(trial, args.runs)
        _append(args.csv, COLUMNS, [row])
        _append(starts_csv, START_COLUMNS, start_rows)
        write_table(args.csv, args.csv.with_suffix(".md"))
        print(
            f"{trial['name']}: train success {row['train_success']:.2f} SEA {row['train_sea']:.0f}; "
            f"held-out success {row['heldout_success']:.2f} SEA {row['heldout_sea']:.0f}; {row['per_start']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
