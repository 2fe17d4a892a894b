"""``rds-gym teach``: teaching sessions on a grid, their records and ``results/teach/``.

Each session (:func:`rds_gym.teach.session.run_session`: one learner × shape × seed) is written to
its own record file under ``OUT/runs/`` as soon as it ends; a rerun skips every record that is there,
so an interrupted grid resumes. The summary (``summary.md``, ``sessions.csv``, ``evaluations.csv``,
figures) is rewritten from whatever records there are (``--summary-only`` does only that).
"""

from __future__ import annotations

import argparse
import csv
import math
import shlex
import sys
import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym.teach.session import (
    NOT_REACHED,
    TARGET_SCORE,
    SessionPlan,
    record_path,
    run_session,
    write_record,
)

__all__ = [
    "GRID_LEARNERS", "QUICK", "QUICK_OUT", "TEACH_OUT", "add_parser", "bench_selection", "bench_track", "run",
    "run_grid", "write_summary",
]  # fmt: skip

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"
TEACH_OUT = Path("results/teach")
"""Where the default grid writes (``--out``'s default)."""
QUICK_OUT = Path("results/teach-quick")
"""Where ``--quick`` writes without ``--out``: its sessions are shorter (K = 2), so they never sit
beside the default grid's, where a rerun would take them for the grid's and skip them."""

GRID_LEARNERS: dict[str, tuple[str, ...]] = {
    LASA: (
        "Linear+RDS", "SEDS+RDS", "Linear+RDS-switch", "SEDS+RDS-switch", "Linear+LMDS", "SEDS+LMDS",
        "GP+CLFDM", "GP+CLFDM+RDS", "SEDS", "DMP", "bc", "sac-demo",
    ),
    JOINT: (
        "Linear+RDS", "SEDS+RDS", "Linear+RDS-switch", "SEDS+RDS-switch", "GP+CLFDM", "GP+CLFDM+RDS", "SEDS",
        "DMP", "bc", "sac-demo",
    ),
}  # fmt: skip
"""The learners of the default grid: every learner of :data:`~rds_gym.teach.learners.LEARNERS` where
it is defined (LMDS is 2-D/3-D only, so not on JointReshape)."""

QUICK: dict[str, Any] = {
    "envs": [LASA], "shapes": ["Angle"], "seeds": [0], "learners": ["Linear+RDS", "DMP"], "episodes": 2,
    "eval_every": 2,
}  # fmt: skip
"""``--quick``: one shape, one seed, two learners, two episodes (well under two minutes)."""


def add_parser(subparsers: Any) -> argparse.ArgumentParser:
    from rds_gym.bench.protocol import TEST_SHAPES

    p = subparsers.add_parser(
        "teach",
        help="teaching sessions: a simulated teacher corrects each learner; what the teacher pays",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--out", help=f"output directory (default {TEACH_OUT}; {QUICK_OUT} with --quick)")
    p.add_argument("--envs", nargs="+", choices=(LASA, JOINT), default=[LASA, JOINT])
    p.add_argument("--shapes", nargs="+", metavar="SHAPE", default=list(TEST_SHAPES),
                   help=f"LASA shapes (default the test shapes {' '.join(TEST_SHAPES)})")  # fmt: skip
    p.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    p.add_argument("--learners", nargs="+", metavar="NAME", help="default: GRID_LEARNERS per environment")
    p.add_argument("--episodes", type=int, default=SessionPlan().episodes, help="teaching episodes K")
    p.add_argument(
        "--eval-every", type=int, default=SessionPlan().eval_every, help="episodes between evaluations"
    )
    p.add_argument(
        "--quick", action="store_true", help=f"1 shape, 1 seed, 2 learners, 2 episodes → {QUICK_OUT}/"
    )
    p.add_argument("--summary-only", action="store_true", help="rewrite the summary from OUT/runs")
    p.add_argument(
        "--tune", action="store_true",
        help=f"sweep the teacher's δ ({', '.join(f'{d:g}' for d in TUNE_DELTAS_MM)} mm) on the tuning shapes "
        "with every learner but the RL one, seed 0: OUT/tuning.md",
    )  # fmt: skip
    from rds_gym.teach.web import add_web_arguments

    add_web_arguments(p)  # --web: a person as the teacher, at a local page (rds_gym.teach.web)
    p.set_defaults(func=run)
    return p


def jobs(args: argparse.Namespace) -> list[tuple[str, str | None, int, str]]:
    """``(env_id, shape, seed, learner)`` in the order they run: seed by seed, so an unfinished grid
    has whole seeds."""
    from rds_gym.teach.learners import LEARNERS

    out = []
    for seed in args.seeds:
        for env_id in args.envs:
            shapes: list[str | None] = list(args.shapes) if env_id == LASA else [None]
            names = args.learners or GRID_LEARNERS[env_id]
            for name in names:
                if name not in LEARNERS:
                    raise ValueError(f"unknown learner {name!r}; the learners: {', '.join(LEARNERS)}")
                if env_id == JOINT and name in ("Linear+LMDS", "SEDS+LMDS"):
                    continue  # not defined there (GRID_LEARNERS)
                for shape in shapes:
                    out.append((env_id, shape, int(seed), name))
    return out


TUNE_DELTAS_MM: tuple[float, ...] = (3.0, 5.0, 10.0)
"""The teacher's ``δ`` values ``--tune`` sweeps (LasaDraw, tuning shapes only)."""

TUNE_LEARNERS: tuple[str, ...] = (
    "Linear+RDS", "SEDS+RDS", "Linear+LMDS", "GP+CLFDM", "GP+CLFDM+RDS", "SEDS", "DMP", "bc",
)  # fmt: skip
"""The learners ``--tune`` runs: LasaDraw's default grid but the RL learner (its sessions cost minutes
each, the others' seconds; the sweep is about the teacher, which every learner meets the same way)."""


def tune(root: Path, episodes: int, eval_every: int) -> Path:
    """Sweep ``δ`` on :data:`~rds_gym.bench.protocol.TUNING_SHAPES` (:data:`TUNE_LEARNERS`, seed 0);
    write ``root/tuning.md`` (records under ``root/tuning/``, skipped if present).

    δ = 5 mm was stated before the sweep ran and is not chosen by it (the teacher is part of the
    protocol, not a setting of a learner): the sweep shows how each learner's teacher time and outcome
    move with δ, and whether the learners' order by teacher time at δ = 5 mm holds at the others."""
    from rds_gym import validation
    from rds_gym.bench.protocol import TUNING_SHAPES
    from rds_gym.teach.teacher import DEFAULT_TEACHER

    rows = []
    for delta in TUNE_DELTAS_MM:
        plan = SessionPlan(episodes, eval_every, replace(DEFAULT_TEACHER, delta_mm=delta))
        for name in TUNE_LEARNERS:
            for shape in TUNING_SHAPES:
                path = record_path(root / "tuning" / f"delta_{delta:g}mm", LASA, shape, name, 0)
                if path.is_file():
                    rec = validation.read_json_file(path, "teaching record", max_bytes=64 * 1024 * 1024)
                else:
                    rec = run_session(name, LASA, shape, 0, plan)
                    write_record(path, rec)
                    print(
                        f"tune δ={delta:g} mm {name} {shape}: teacher {rec['teacher_seconds']:.2f} s",
                        flush=True,
                    )
                rows.append((delta, name, shape, rec))
    lines = [
        "# Teacher's δ on the tuning shapes",
        "",
        "`rds-gym teach --tune` (seed 0; the tuning shapes "
        f"{', '.join(TUNING_SHAPES)} only, never reported as results; K = {episodes}, an evaluation every "
        f"{eval_every}). δ = {DEFAULT_TEACHER.delta_mm:g} mm was stated before this sweep ran (see "
        "`rds_gym.teach.teacher.TeacherSettings`) and is not chosen by it; the sweep shows how the "
        "teacher's effort and each learner's outcome move with it. Per learner and δ: means over the "
        "tuning shapes.",
        "",
        "| δ (mm) | learner | teacher s | interventions | score before | final score | reached target | "
        "unstable evaluations |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    order: dict[float, list[str]] = {}
    for delta in TUNE_DELTAS_MM:
        means = []
        for name in TUNE_LEARNERS:
            recs = [r for d, n, _, r in rows if d == delta and n == name]
            teacher = float(np.mean([r["teacher_seconds"] for r in recs]))
            unstable = sum(r["unstable_evaluations"] for r in recs)
            n_ev = sum(len(r["evaluations"]) - 1 for r in recs)
            lines.append(
                f"| {delta:g} | {name} | {teacher:.2f} | {np.mean([r['interventions'] for r in recs]):.1f} | "
                f"{np.mean([r['evaluations'][0]['score'] for r in recs]):.2f} | "
                f"{np.mean([r['evaluations'][-1]['score'] for r in recs]):.2f} | "
                f"{sum(r['seconds_to_target'] is not None for r in recs)}/{len(recs)} | {unstable}/{n_ev} |"
            )
            means.append((teacher, name))
        order[delta] = [n for _, n in sorted(means)]
    stated = order[DEFAULT_TEACHER.delta_mm] if DEFAULT_TEACHER.delta_mm in order else None
    lines += ["", "Learners by mean teacher seconds, least first:", ""]
    for delta, names in order.items():
        same = (
            ""
            if stated is None or delta == DEFAULT_TEACHER.delta_mm
            else (
                " (the same order as at the stated δ)"
                if names == stated
                else " (another order than at the stated δ)"
            )
        )
        lines.append(f"- δ = {delta:g} mm: {', '.join(names)}{same}")
    out = root / "tuning.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    return out


def run(args: argparse.Namespace) -> int:
    if getattr(args, "web", False):
        from rds_gym.teach.web import run_web

        return run_web(args)
    if args.tune:
        print(f"wrote {tune(Path(args.out or TEACH_OUT), int(args.episodes), int(args.eval_every))}")
        return 0
    if args.quick:
        for key, value in QUICK.items():
            setattr(args, key, value)
    root = Path(args.out) if args.out else (QUICK_OUT if args.quick else TEACH_OUT)
    command = (
        "rds-gym teach " + " ".join(shlex.quote(a) for a in sys.argv[2:])
        if sys.argv[1:2] == ["teach"]
        else None
    )
    plan = replace(SessionPlan(), episodes=int(args.episodes), eval_every=int(args.eval_every))
    return run_grid(root, jobs(args), plan, command, summary_only=bool(args.summary_only))


def check_plans(root: Path, todo: Sequence[tuple[str, str | None, int, str]], plan: SessionPlan) -> None:
    """Refuse (:class:`~rds_gym.validation.UsageError`, before anything runs) a grid whose sessions are
    recorded in ``root`` under another plan (K, evaluation interval, teacher settings): a rerun skips a
    recorded session, so it would table the other plan's as this one's."""
    from rds_gym import validation
    from rds_gym.validation import UsageError

    want = {"episodes": plan.episodes, "eval_every": plan.eval_every, "teacher": asdict(plan.teacher)}
    for env_id, shape, seed, name in todo:
        path = record_path(root, env_id, shape, name, seed)
        if not path.is_file():
            continue
        rec = validation.read_json_file(path, "teaching record", max_bytes=64 * 1024 * 1024)
        if rec.get("plan") != want:
            raise UsageError(
                f"{path} was run with the plan {rec.get('plan')}; this grid's is {want}. A rerun would "
                "skip it and table it as this plan's: nothing was run; use another --out"
            )


def run_grid(
    root: Path,
    todo: Sequence[tuple[str, str | None, int, str]],
    plan: SessionPlan,
    command: str | None = None,
    summary_only: bool = False,
) -> int:
    """Run the sessions ``todo`` (``(env_id, shape, seed, learner)``) that ``root/runs/`` does not hold
    yet, each written as it ends, then rewrite the summary from every record there; the exit status."""
    root = Path(root)
    if not summary_only:
        check_plans(root, todo, plan)
        for i, (env_id, shape, seed, name) in enumerate(todo):
            path = record_path(root, env_id, shape, name, seed)
            if path.is_file():
                continue
            t0 = time.perf_counter()
            try:
                rec = run_session(name, env_id, shape, seed, plan)
            except Exception as exc:  # one failed session does not stop the grid; rerun retries it
                print(
                    f"[{i + 1}/{len(todo)}] {name} {shape or 'JointReshape'} seed {seed}: FAILED {exc!r}",
                    flush=True,
                )
                continue
            rec["command"] = command
            write_record(path, rec)
            print(
                f"[{i + 1}/{len(todo)}] {name} {shape or 'JointReshape'} seed {seed}: teacher "
                f"{rec['teacher_seconds']:.2f} s, final score {rec['evaluations'][-1]['score']:.3f}, "
                f"{time.perf_counter() - t0:.0f} s",
                flush=True,
            )
    summary = write_summary(root, command)
    print(f"wrote {summary}")
    return 0


def bench_selection(
    args: argparse.Namespace,
) -> tuple[Path, list[tuple[str, str | None, int, str]], SessionPlan, str]:
    """``rds-gym bench --track teach`` (and the teach part of ``rds-gym bench --quick``): this command's
    grid from the bench's selection, as ``(out, sessions, plan, command line)``. ``--agents`` names
    learners (the bench's other agents select none here; a name neither knows is refused), ``--shapes``
    LASA shapes (``JointReshape`` the joint-space sessions, as on the bench), ``--seeds`` seeds;
    ``--part ds`` the DS learners, ``--part learned`` the others; ``--summary-only`` /
    ``--figures-only`` rewrite the summary; ``--out`` (one track only) else :data:`TEACH_OUT` or, with
    ``--quick``, :data:`QUICK_OUT`.
    :class:`~rds_gym.bench.command.EmptySelection` when it leaves no session."""
    from rds_gym.bench.command import EmptySelection, agent_names
    from rds_gym.bench.protocol import TEST_SHAPES
    from rds_gym.data import lasa
    from rds_gym.teach.learners import INCREMENTAL_DS, LEARNERS, REFIT_DS
    from rds_gym.validation import UsageError

    quick = bool(args.quick)
    learners = [a for a in args.agents if a in LEARNERS] if args.agents else None
    if args.agents:
        unknown = [a for a in args.agents if a not in LEARNERS and a not in agent_names()]
        if unknown:
            raise UsageError(
                f"unknown agent(s) {', '.join(unknown)}; the teach track's learners: {', '.join(LEARNERS)}"
            )
        if not learners:
            raise EmptySelection(
                f"no learner of the teach track among {', '.join(args.agents)} ({', '.join(LEARNERS)})"
            )
    envs, shapes = (
        (list(QUICK["envs"]), list(QUICK["shapes"])) if quick else ([LASA, JOINT], list(TEST_SHAPES))
    )
    if args.shapes:
        unknown = [s for s in args.shapes if s != "JointReshape" and s not in lasa.SINGLE_NAMES]
        if unknown:
            raise UsageError(f"unknown shape(s) {', '.join(unknown)}")
        shapes = [s for s in args.shapes if s != "JointReshape"]
        envs = ([LASA] if shapes else []) + ([JOINT] if "JointReshape" in args.shapes else [])
    seeds = list(args.seeds) if args.seeds else (list(QUICK["seeds"]) if quick else [0, 1, 2])
    grid_args = argparse.Namespace(
        envs=envs,
        shapes=shapes,
        seeds=seeds,
        learners=learners or (list(QUICK["learners"]) if quick else None),
    )
    todo = jobs(grid_args)
    if args.part:
        ds = set(INCREMENTAL_DS) | set(REFIT_DS)
        todo = [j for j in todo if (j[3] in ds) == (args.part == "ds")]
    if not todo:
        raise EmptySelection("the selection leaves no teaching session on the teach track")
    plan = SessionPlan()
    if quick:
        plan = replace(plan, episodes=int(QUICK["episodes"]), eval_every=int(QUICK["eval_every"]))
    root = Path(args.out) if args.out else (QUICK_OUT if quick else TEACH_OUT)
    command = "rds-gym bench --track teach" + (" --quick" if quick else "")
    for flag, value in (("--agents", args.agents), ("--shapes", args.shapes), ("--seeds", args.seeds)):
        if value:
            command += f" {flag} " + " ".join(map(str, value))
    if args.part:
        command += f" --part {args.part}"
    if args.out:
        command += f" --out {args.out}"
    return root, todo, plan, command


def bench_track(args: argparse.Namespace) -> int:
    """Run :func:`bench_selection`'s grid (``--summary-only`` / ``--figures-only``: rewrite its summary)."""
    root, todo, plan, command = bench_selection(args)
    return run_grid(root, todo, plan, command, summary_only=bool(args.summary_only or args.figures_only))


def load_records(root: Path) -> list[dict[str, Any]]:
    from rds_gym import validation

    out = []
    for path in sorted((Path(root) / "runs").glob("*/*/*.json")):
        out.append(validation.read_json_file(path, "teaching record", max_bytes=64 * 1024 * 1024))
    return out


SESSION_FIELDS = (
    "env_id", "shape", "learner", "seed", "episodes", "teacher_seconds", "interventions", "update_seconds",
    "env_samples", "fit_env_samples", "fit_seconds", "initial_score", "final_score", "final_success",
    "final_stall_rate", "unstable_evaluations", "update_errors", "seconds_to_target",
)  # fmt: skip
EVAL_FIELDS = (
    "env_id", "shape", "learner", "seed", "after_episodes", "teacher_seconds", "interventions",
    "update_seconds", "env_samples", "dataset_size", "score", "success", "stall_rate", "diverge_rate",
    "stable",
)  # fmt: skip


def session_row(rec: dict[str, Any]) -> dict[str, Any]:
    evs = rec["evaluations"]
    return {
        "env_id": rec["env_id"], "shape": rec["shape"], "learner": rec["learner"], "seed": rec["seed"],
        "episodes": rec["plan"]["episodes"], "teacher_seconds": rec["teacher_seconds"],
        "interventions": rec["interventions"], "update_seconds": rec["update_seconds"],
        "env_samples": rec["env_samples"], "fit_env_samples": rec.get("fit_env_samples", 0),
        "fit_seconds": rec["fit_seconds"],
        "initial_score": evs[0]["score"], "final_score": evs[-1]["score"],
        "final_success": evs[-1]["success"],
        "final_stall_rate": evs[-1]["stall_rate"], "unstable_evaluations": rec["unstable_evaluations"],
        "update_errors": rec["update_errors"],
        "seconds_to_target": "" if rec["seconds_to_target"] is None else rec["seconds_to_target"],
    }  # fmt: skip


def _write_csv(path: Path, fields: Sequence[str], rows: list[dict[str, Any]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(fields))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items() if k in fields})


def _fmt_ci(est: float, lo: float, hi: float, digits: int = 2) -> str:
    if not math.isfinite(est):
        return "—"
    return f"{est:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _seconds(v: float) -> str:
    return "not reached" if v >= NOT_REACHED else f"{v:.2f}"


def upper_median(values: Any) -> float:
    """The upper median: one of the sessions' own values (of an even number, the higher middle one), so
    that a median over sessions half of which never reach the target is "not reached", not a mean of
    a time and :data:`NOT_REACHED`."""
    return float(np.quantile(np.asarray(values, dtype=float), 0.5, method="higher"))


def learner_table(records: list[dict[str, Any]], env_id: str) -> list[dict[str, Any]]:
    """Per learner on ``env_id``: the summary's row (medians, rates, intervals over seeds × shapes)."""
    from rds_gym.bench.aggregate import interval_estimates
    from rds_gym.bench.protocol import bootstrap_ci

    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        if r["env_id"] == env_id:
            by[r["learner"]].append(r)
    rows = []
    for name, recs in by.items():
        shapes = sorted({r["shape"] for r in recs})
        per_shape = {s: sorted((r for r in recs if r["shape"] == s), key=lambda r: r["seed"]) for s in shapes}
        final = None
        if len({len(v) for v in per_shape.values()}) == 1:
            m = np.array([[r["evaluations"][-1]["score"] for r in per_shape[s]] for s in shapes]).T
            final = interval_estimates({name: m})[name]
        to_target = [
            NOT_REACHED if r["seconds_to_target"] is None else float(r["seconds_to_target"]) for r in recs
        ]
        est, lo, hi = bootstrap_ci([[v] for v in to_target], upper_median, strata=[r["shape"] for r in recs])
        rows.append(
            {
                "learner": name,
                "sessions": len(recs),
                "shapes": len(shapes),
                "teacher_s": float(np.median([r["teacher_seconds"] for r in recs])),
                "interventions": float(np.mean([r["interventions"] for r in recs])),
                "update_s": float(np.mean([r["update_seconds"] for r in recs])),
                "env_samples": float(np.mean([r["env_samples"] for r in recs])),
                "fit_env_samples": float(np.mean([r.get("fit_env_samples", 0) for r in recs])),
                "initial": float(np.mean([r["evaluations"][0]["score"] for r in recs])),
                "final_mean": float(np.mean([r["evaluations"][-1]["score"] for r in recs])),
                "final_iqm": final,
                "success": float(np.mean([r["evaluations"][-1]["success"] for r in recs])),
                "stall": float(np.mean([r["evaluations"][-1]["stall_rate"] for r in recs])),
                "unstable": int(sum(r["unstable_evaluations"] for r in recs)),
                "evaluations": int(sum(len(r["evaluations"]) - 1 for r in recs)),
                "reached": sum(1 for r in recs if r["seconds_to_target"] is not None),
                "to_target": (est, lo, hi),
            }
        )
    rows.sort(key=_order)
    return rows


def _order(row: dict[str, Any]) -> tuple[float, float]:
    """Table order: least teacher time to the target first, then the higher final score."""
    est, _, _ = row["to_target"]
    return (float(est), -float(row["final_mean"]))


def write_summary(root: Path, command: str | None = None) -> Path:
    """``summary.md``, the CSVs and the figures from every record under ``root/runs``."""
    root = Path(root)
    records = load_records(root)
    _write_csv(root / "sessions.csv", SESSION_FIELDS, [session_row(r) for r in records])
    evals = []
    for r in records:
        for ev in r["evaluations"]:
            evals.append({**{k: r[k] for k in ("env_id", "shape", "learner", "seed")}, **ev})
    _write_csv(root / "evaluations.csv", EVAL_FIELDS, evals)
    lines = ["# Teaching: what the teacher pays", ""]
    cmds = sorted(({r.get("command") or "" for r in records} | {command or ""}) - {""})
    lines += [
        "Regenerate: `rds-gym teach` (the default grid; it skips every session already recorded under "
        "`runs/`), then `rds-gym teach --summary-only` rewrites this file, the CSVs and the figures."
        + (f" The sessions here were run by: {'; '.join(f'`{c}`' for c in cmds)}." if cmds else ""),
        "",
        "A simulated teacher (`rds_gym.teach.teacher`: δ = 5 mm / 0.05 rad, 0.2 s reaction, hand noise "
        "10 % of the demonstration's speed, hands back after 0.5 s within δ/2 or at the goal) watches each "
        "learner "
        "from held-out and offset starts and takes over where the arm strays or stalls; the learner updates "
        "after each episode on the teacher's segments by its own path (incremental DS: `add_demonstration` "
        "and its c̄ rule; SEDS, DMP: refit; bc: HG-DAgger; sac-demo: the teacher's steps into its "
        "demonstration buffer, its own into its replay, then more SAC steps). Evaluations run without the "
        "teacher on other starts. Score: each evaluation episode's SEA normalised between the unreshaped "
        "base DS (0) and the "
        f"tracker (1), as the skill track; the target ({TARGET_SCORE}) counts only at an evaluation in which "
        "no start stalls or diverges. Intervals: 95 % bootstrap over sessions (seeds × shapes, stratified by "
        "shape); a session that never reaches the target enters the median as not reached.",
        "",
    ]
    plans = sorted({(r["plan"]["episodes"], r["plan"]["eval_every"]) for r in records})
    if plans:
        lines += [
            "Sessions: "
            + ", ".join(f"K = {k} teaching episodes, an evaluation every {e}" for k, e in plans)
            + " (and one before teaching).",
            "",
        ]
    lines += _scope(records)
    lines += least_teacher_time(records)
    figures = _figures(root, records)
    for env_id in sorted({r["env_id"] for r in records}):
        rows = learner_table(records, env_id)
        lines += [f"## {env_id}", ""]
        lines += [
            "| learner | sessions | teacher s to target (median [95 % CI]) | reached | teacher s (median) | "
            "interventions / session | update s / session | env samples / session (updates) | "
            "env samples / session (fit) | score before | "
            "final score (mean) | final score IQM [95 % CI] | success | stall rate | unstable evaluations |",
            "|" + " --- |" * 15,
        ]
        for r in rows:
            est, lo, hi = r["to_target"]
            tt = "—" if not math.isfinite(est) else f"{_seconds(est)} [{_seconds(lo)}, {_seconds(hi)}]"
            iqm = r["final_iqm"]
            iqm_s = "—" if iqm is None else _fmt_ci(iqm["iqm"], iqm["iqm_low"], iqm["iqm_high"])
            cells = [
                r["learner"], f"{r['sessions']} ({r['shapes']} shape(s))", tt,
                f"{r['reached']}/{r['sessions']}", f"{r['teacher_s']:.2f}", f"{r['interventions']:.1f}",
                f"{r['update_s']:.2f}", f"{r['env_samples']:.0f}", f"{r['fit_env_samples']:.0f}",
                f"{r['initial']:.2f}",
                f"{r['final_mean']:.2f}", iqm_s, f"{r['success']:.0%}", f"{r['stall']:.0%}",
                f"{r['unstable']}/{r['evaluations']}",
            ]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        for fig in figures.get(env_id, []):
            lines.append(f"![{fig.stem}]({fig.relative_to(root).as_posix()})")
        lines.append("")
    lines += [
        "Columns: *teacher s to target*: cumulative seconds the teacher was in control before the first "
        "stable evaluation scoring at least the target (the upper median over sessions, so it is a time "
        "only if more than half of them reach the target); *update s*: the learner's update wall clock "
        "summed over the session; *env samples / session (updates)*: environment steps the updates took, "
        "mean over sessions (the teaching episodes themselves are not counted: every learner runs the same "
        "K); *env samples / session (fit)*: environment steps of the learner's fit before teaching "
        "(sac-demo: its demonstration rollouts and SAC learning; 0 for a fit that steps none); *unstable "
        "evaluations*: evaluations "
        "after teaching began in which some start stalled or diverged (of all such evaluations).",
        "",
    ]
    out = root / "summary.md"
    out.write_text("\n".join(lines))
    return out


def least_teacher_time(records: list[dict[str, Any]]) -> list[str]:
    """The summary's answer, per environment, from its own tables: which learner reaches the target
    with the least teacher time (the least median of *teacher s to target*, then the most sessions
    reaching it), by how much against the next, and what the RL learners spent in environment samples
    (per session, fit and updates) for what they reached."""
    from rds_gym.teach.learners import RL_LEARNERS

    out = ["## Least teacher time to the target", ""]
    for env_id in sorted({r["env_id"] for r in records}):
        rows = learner_table(records, env_id)
        reaching = [r for r in rows if r["reached"] > 0]
        ranked = sorted(reaching, key=lambda r: (float(r["to_target"][0]), -r["reached"]))
        if not ranked:
            text = f"{env_id}: no learner reaches the target ({TARGET_SCORE}) in any session."
        else:
            best = ranked[0]
            est, lo, hi = best["to_target"]
            text = (
                f"{env_id}: {best['learner']} reaches the target with the least teacher time: median "
                f"{_seconds(est)} s [{_seconds(lo)}, {_seconds(hi)}] over its sessions, reached in "
                f"{best['reached']}/{best['sessions']} (score before teaching {best['initial']:.2f})."
            )
            if len(ranked) > 1:
                nxt = ranked[1]
                n_est = float(nxt["to_target"][0])
                gap = "" if n_est >= NOT_REACHED else f", {n_est - float(est):.2f} s more"
                unit = " s" if n_est < NOT_REACHED else ""
                text += (
                    f" The next, {nxt['learner']}: median {_seconds(n_est)}{unit}, "
                    f"reached in {nxt['reached']}/{nxt['sessions']}{gap}."
                )
            others = [r["learner"] for r in rows if r["reached"] == 0]
            if others:
                text += f" Never reached: {', '.join(others)}."
        for name in RL_LEARNERS:
            recs = [r for r in records if r["env_id"] == env_id and r["learner"] == name]
            if not recs:
                continue
            fit = float(np.mean([r.get("fit_env_samples", 0) for r in recs]))
            upd = float(np.mean([r["env_samples"] for r in recs]))
            reached = sum(1 for r in recs if r["seconds_to_target"] is not None)
            text += (
                f" The RL learner {name} spent {fit:.0f} environment samples fitting and {upd:.0f} in its "
                f"updates per session (mean over {len(recs)}), and reached the target in "
                f"{reached}/{len(recs)}."
            )
        out += [f"- {text}", ""]
    return out


def _scope(records: list[dict[str, Any]]) -> list[str]:
    """What this summary covers per environment, and which learners of the default grid it lacks."""
    out = []
    for env_id in sorted({r["env_id"] for r in records}):
        recs = [r for r in records if r["env_id"] == env_id]
        names = sorted({r["learner"] for r in recs})
        shapes = sorted({r["shape"] for r in recs})
        seeds = sorted({r["seed"] for r in recs})
        missing = [n for n in GRID_LEARNERS.get(env_id, ()) if n not in names]
        text = (
            f"{env_id}: {len(recs)} sessions — learners {', '.join(names)}; shapes {', '.join(shapes)}; "
            f"seeds {', '.join(map(str, seeds))}."
        )
        if missing:
            text += (
                f" Not run here: {', '.join(missing)} (the grid was cut to fit its time on two shared cores; "
                "`rds-gym teach` runs them, skipping what is recorded)."
            )
        out += [text, ""]
    return out


def _figures(root: Path, records: list[dict[str, Any]]) -> dict[str, list[Path]]:
    from rds_gym.bench.figures import agent_styles, outside_legend
    from rds_gym.plotting import plt, save
    from rds_gym.teach.learners import INCREMENTAL_DS, REFIT_DS

    out: dict[str, list[Path]] = defaultdict(list)
    names = sorted({r["learner"] for r in records})
    # One colour and marker per learner across both environments; the line style of its kind (DS dashed).
    styles = agent_styles({n: "ds" if n in (*INCREMENTAL_DS, *REFIT_DS) else "learned" for n in names})
    for env_id in sorted({r["env_id"] for r in records}):
        recs = [r for r in records if r["env_id"] == env_id]
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.8), layout="constrained")
        handles, labels = [], []
        for name in sorted({r["learner"] for r in recs}):
            mine = [r for r in recs if r["learner"] == name]
            n_eval = min(len(r["evaluations"]) for r in mine)
            x = [np.mean([r["evaluations"][i]["teacher_seconds"] for r in mine]) for i in range(n_eval)]
            y = [np.mean([r["evaluations"][i]["score"] for r in mine]) for i in range(n_eval)]
            s = [np.mean([r["evaluations"][i]["stall_rate"] for r in mine]) for i in range(n_eval)]
            (line,) = a1.plot(x, y, **styles[name], ms=5, label=name)
            a2.plot(x, s, **styles[name], ms=5)
            handles.append(line)
            labels.append(name)
        a1.axhline(TARGET_SCORE, color="k", ls=":", lw=1)
        a1.set_xlabel("cumulative teacher seconds (mean over sessions)")
        a1.set_ylabel("evaluation SEA, normalised (0 base DS, 1 tracker)")
        a2.set_xlabel("cumulative teacher seconds (mean over sessions)")
        a2.set_ylabel("evaluation stall rate")
        outside_legend(
            fig, handles, labels, title="learner (mean over its sessions; dashed: the DS learners)"
        )
        fig.suptitle(f"{env_id}: evaluation without the teacher against the teacher's time", fontsize=10)
        short = env_id.split("/")[-1]
        out[env_id].append(save(fig, root / f"score_vs_teacher_{short}.png"))
        if env_id == LASA:
            for shape in sorted({r["shape"] for r in recs}):
                p = _paths_figure(root, [r for r in recs if r["shape"] == shape], shape)
                if p is not None:
                    out[env_id].append(p)
    return out


def _paths_figure(root: Path, recs: list[dict[str, Any]], shape: str) -> Path | None:
    from rds_gym.data import lasa
    from rds_gym.plotting import plt, save

    seed = min(r["seed"] for r in recs)
    recs = sorted((r for r in recs if r["seed"] == seed), key=lambda r: r["learner"])
    if not recs:
        return None
    demos = lasa.load(shape).demos
    cols = min(len(recs), 4)
    rows = int(np.ceil(len(recs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 3.3 * rows), squeeze=False)
    for ax, rec in zip(axes.flat, recs, strict=False):
        for d in demos:
            ax.plot(d.pos[:, 0], d.pos[:, 1], color="0.75", lw=1.0, ls=":")
        for ep in rec["episodes"]:
            p = np.asarray(ep["path"])
            m = np.asarray(ep["teacher"], dtype=bool)
            ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=0.9)
            tp = np.where(m[:, None], p, np.nan)
            ax.plot(tp[:, 0], tp[:, 1], color="tab:red", lw=2.0)
        ax.set_title(f"{rec['learner']}: teacher {rec['teacher_seconds']:.1f} s", fontsize=9)
        ax.plot(0, 0, "k*", ms=8)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[len(recs) :]:
        ax.axis("off")
    fig.suptitle(
        f"{shape}, seed {seed}: teaching episodes, arm under the learner (blue), under the teacher (red); "
        "demonstrations grey",
        fontsize=9,
    )
    return save(fig, root / f"paths_{shape}.png")
