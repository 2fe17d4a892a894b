"""``rds-gym teach``: teaching sessions on a grid, their records and ``results/teach/``.

Each session (:func:`rds_gym.teach.session.run_session`: one learner × shape × seed) is written to
its own record file under ``OUT/runs/`` as soon as it ends; a rerun skips every record that is there,
so an interrupted grid resumes. The summary (:mod:`rds_gym.teach.summary`: ``summary.md``, the CSVs,
figures) is rewritten from whatever records there are (``--summary-only`` does only that).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym.teach.session import SessionPlan, record_path, run_session, write_record
from rds_gym.teach.summary import write_summary

__all__ = [
    "GRID_LEARNERS", "QUICK", "QUICK_OUT", "TEACH_OUT", "add_parser", "bench_selection", "bench_track", "run",
    "run_grid",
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

TUNE_LEARNERS: tuple[str, ...] = tuple(n for n in GRID_LEARNERS[LASA] if n != "sac-demo")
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
    summary = write_summary(root, command, GRID_LEARNERS)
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
