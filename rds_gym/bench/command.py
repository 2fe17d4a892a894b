"""The ``rds-gym bench`` command: which jobs a command line selects, where they write, running them.

**Tracks.** ``--track`` names one (:data:`TRACK_NAMES`, and the tracks the command line adds,
:class:`OtherTrack`: the teach track of :mod:`rds_gym.teach`, which sits above the bench); without it
the command runs the skill track (:data:`DEFAULT_TRACK`, the paper's setting) into ``results/skill``,
and ``--quick`` the quick grids of the skill and the offsets tracks (:data:`QUICK_TRACKS`) and of every
added track, each into its own folder (``results/skill-quick``, ``results/bench-quick``,
``results/teach-quick``) with its own summary. Every bench track's selection and output are checked
before any job runs; one progress bar and one ETA (:mod:`rds_gym.bench.eta`) cover them all; an added
track runs after them, by its own runner.

A subset of the grid (``--agents``, ``--shapes``, ``--seeds``) never writes over the committed full
results unless it is a ``--part`` at the grid's budget: then its records add to the full directory,
so a long grid can be run agent by agent and seed by seed. "The full results" are both
the track's folder (``results/skill``, ``results/bench``, ...) under the working directory and the one
beside the package (a source checkout's committed results), compared as resolved paths, so ``--out
/path/to/checkout/results/skill`` from elsewhere is refused too.

**Nothing a user saved is replaced without a word.** ``summary.md`` states the grid it tables
(protocol, learned budget: :func:`rds_gym.bench.summary.grid_line`); a run whose grid differs from
the one of the ``summary.md`` / ``episodes.csv`` already in its output directory (or that finds
them without a readable grid) is refused before anything runs, naming the file, unless
``--overwrite`` is given. Valid records of ``runs/`` that are not of the run's grid are never
counted, and never dropped silently either: a warning and a section of ``summary.md`` count them.
Errors in the selection are :class:`~rds_gym.validation.UsageError`.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rds_gym import persistence
from rds_gym.validation import UsageError

FULL_BENCH = Path("results/bench")
QUICK_BENCH = Path("results/bench-quick")
SKILL_BENCH = Path("results/skill")
QUICK_SKILL_BENCH = Path("results/skill-quick")
NEWDEMO_BENCH = Path("results/newdemo")
QUICK_NEWDEMO_BENCH = Path("results/newdemo-quick")


TRACK_NAMES = ("skill", "offsets", "newdemo")
"""What ``--track`` accepts."""

DEFAULT_TRACK = "skill"
"""The track ``rds-gym bench`` runs without ``--track``: the skill track, the paper's setting."""

QUICK_TRACKS = ("skill", "offsets")
"""The tracks ``rds-gym bench --quick`` runs without ``--track``, each into its own folder."""


@dataclass(frozen=True)
class OtherTrack:
    """A track the command line adds to ``rds-gym bench`` from a package above the bench (the bench
    does not import it): its runner and its selection check (each given the bench's parsed arguments;
    the check raises :class:`EmptySelection` for a selection that leaves the track nothing, a
    :class:`~rds_gym.validation.UsageError` for a bad one), and its two folders."""

    run: Callable[[argparse.Namespace], int]
    select: Callable[[argparse.Namespace], object]
    out: Path
    quick_out: Path


class EmptySelection(UsageError):
    """A selection (``--agents``, ``--shapes``, ``--seeds``, ``--part``) that leaves a track no job."""


def track_of(args: argparse.Namespace) -> str:
    """The one track a command line's selection is made on: its ``--track``, else :data:`DEFAULT_TRACK`."""
    return getattr(args, "track", None) or DEFAULT_TRACK


def tracks_of(args: argparse.Namespace) -> tuple[str, ...]:
    """The tracks a command line runs, in order: its ``--track``; without one, :data:`QUICK_TRACKS`
    with ``--quick`` (the smoke test of both tables), else :data:`DEFAULT_TRACK`."""
    track = getattr(args, "track", None)
    if track is not None:
        return (track,)
    others = tuple(getattr(args, "other_tracks", None) or {})
    return (*QUICK_TRACKS, *others) if getattr(args, "quick", False) else (DEFAULT_TRACK,)


def grid_of(args: argparse.Namespace) -> Any:
    """The :class:`~rds_gym.bench.Grid` a command line selects (``--track``, ``--quick``)."""
    from rds_gym import bench

    track = track_of(args)
    if track == "skill":
        return bench.QUICK_SKILL if args.quick else bench.SKILL
    if track == "newdemo":
        return bench.QUICK_NEWDEMO if args.quick else bench.NEWDEMO
    return bench.QUICK if args.quick else bench.FULL


def full_dir(args: argparse.Namespace) -> Path:
    """The grid's own results directory (what a run writes unless it is a subset)."""
    track = track_of(args)
    other = (getattr(args, "other_tracks", None) or {}).get(track)
    if other is not None:
        return other.quick_out if args.quick else other.out
    if track == "skill":
        return QUICK_SKILL_BENCH if args.quick else SKILL_BENCH
    if track == "newdemo":
        return QUICK_NEWDEMO_BENCH if args.quick else NEWDEMO_BENCH
    return QUICK_BENCH if args.quick else FULL_BENCH


def track_dir(args: argparse.Namespace, track: str) -> Path:
    """:func:`full_dir` of ``args`` on ``track``."""
    return full_dir(argparse.Namespace(**{**vars(args), "track": track}))


PACKAGE_RESULTS: Path | None = persistence.checkout_results()
"""The ``results/`` folder beside the package: a source checkout's committed results (``None`` for an
installed package)."""


def _same_dir(a: Path, b: Path) -> bool:
    """Whether ``a`` and ``b`` are the same directory (``os.path.samefile`` when both exist, else
    their resolved paths: symlinks, ``..`` and the working directory do not matter)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except OSError:
        return False


def protected_dirs(full: Path) -> list[Path]:
    """Where the full results of the grid written to ``full`` live: under the working directory and
    beside the package."""
    return [full] + ([] if PACKAGE_RESULTS is None else [PACKAGE_RESULTS / full.name])


JOINT_SHAPE = "JointReshape"  # how --shapes names the bench's joint-space jobs (they have no LASA shape)


def agent_names() -> list[str]:
    """Every name ``--agents`` accepts: the registered methods, then each agent kind's own names."""
    from rds_gym.bench.runner import AGENT_KINDS
    from rds_gym.catalogue import method_names

    names = list(method_names())
    for kind in AGENT_KINDS.values():
        names += [a for a in kind.names() or () if a not in names]
    return names


def select_jobs(args: argparse.Namespace) -> tuple[list, Path, str]:
    """The jobs, output directory and command line of a bench run; ``UsageError`` for bad selections."""
    from rds_gym import bench
    from rds_gym.bench.runner import AGENT_KINDS

    grid = grid_of(args)
    jobs = bench.grid_jobs(grid, timesteps=args.timesteps)
    # The summary's command rebuilds its directory whatever the default track: it names the track.
    command = f"rds-gym bench --track {track_of(args)}"
    command += " --quick" if args.quick else ""
    if args.part:
        # One part of the grid (the agents that learn nothing from the environment, DS and reference
        # agents, or the learned ones) into the full directory: the parts add up to the full bench.
        jobs = [j for j in jobs if (not AGENT_KINDS[j.kind].learned) == (args.part == "ds")]
        command += f" --part {args.part}"
    if args.agents:
        known = agent_names()
        unknown = [a for a in args.agents if a not in known]
        if unknown:
            raise UsageError(f"unknown agent(s) {', '.join(unknown)}; valid: {', '.join(known)}")
        jobs = [j for j in jobs if j.agent in args.agents]
        command += " --agents " + " ".join(args.agents)
    if args.shapes:
        from rds_gym.data import lasa

        shapes = (*lasa.SINGLE_NAMES, JOINT_SHAPE)
        unknown = [s for s in args.shapes if s not in shapes]
        if unknown:
            raise UsageError(f"unknown shape(s) {', '.join(unknown)}; valid: {', '.join(shapes)}")
        # A JointReshape job has no LASA shape: it is selected by that name, never by default.
        jobs = [j for j in jobs if (JOINT_SHAPE if j.shape is None else j.shape) in args.shapes]
        command += " --shapes " + " ".join(args.shapes)
    if args.seeds:
        jobs = [j for j in jobs if j.kind == "ds" or j.seed in args.seeds]
        command += " --seeds " + " ".join(str(s) for s in args.seeds)
    if args.timesteps is not None:
        command += f" --timesteps {args.timesteps}"
    if not jobs:
        raise EmptySelection(
            f"the selection leaves no bench job on the {track_of(args)} track (those agents do not run "
            "on those shapes there)"
        )
    subset = bool(args.agents or args.shapes or args.seeds)
    # With --part, a subset is still jobs of the grid itself (same budget, same ids): it adds its records
    # to the full directory as a part does, so a long grid can be run agent by agent. Without --part, or
    # with another budget, a subset never writes into the committed full results (as `reproduce`).
    into_full = bool(args.part) and args.timesteps is None
    full = full_dir(args)
    if args.out:
        out = Path(args.out)
        hit = next((p for p in protected_dirs(full) if _same_dir(out, p)), None)
        if subset and not into_full and hit is not None:
            raise UsageError(
                f"a run on a subset (--agents / --shapes) must not write over {hit} (the full results) "
                "unless it is a --part at the grid's budget; use another --out"
            )
        command += f" --out {args.out}"  # the summary's command must rebuild this directory
    else:
        out = Path(args.partial_root) / full.name if subset and not into_full else full
    return jobs, out, command


def check_grid(out: Path, grid: tuple[str, int | None], overwrite: bool) -> None:
    """Refuse (:class:`UsageError`) to write a summary of ``grid`` (protocol, learned budget) over
    the ``summary.md`` / ``episodes.csv`` / ``curves.csv`` of another grid in ``out`` (or of one
    that cannot be told), unless ``overwrite``."""
    from rds_gym.bench.summary import grid_line, read_grid

    existing = [out / n for n in ("summary.md", "episodes.csv", "curves.csv") if (out / n).exists()]
    if overwrite or not existing:
        return
    stored = read_grid(out / "summary.md") if (out / "summary.md").exists() else None
    if stored == grid:
        return
    theirs = (
        f"results of another grid ({grid_line(*stored)[len('Grid: ') :].rstrip('.')})"
        if stored is not None
        else "results whose grid cannot be told (no readable 'Grid:' or 'Written by `rds-gym bench'"
        " line in summary.md)"
    )
    raise UsageError(
        f"{existing[0]} holds {theirs}; this run's is {grid_line(*grid)[len('Grid: ') :].rstrip('.')}, "
        "and writing its summary would replace them. Nothing was run or written: use another --out "
        "(or the command that wrote them), or pass --overwrite to replace them"
    )


def _left_out(records: list[dict], ids: set[str], grid_jobs: list, protocol: str) -> dict[str, list[str]]:
    """The valid records not of the grid (reason → job ids): another protocol, another budget of a
    grid job, or a job outside the grid."""
    by_run = {(j.agent, j.env_id, j.shape, j.seed): j for j in grid_jobs}
    out: dict[str, list[str]] = {}
    for r in records:
        if r.get("job_id") in ids:
            continue
        given = r.get("job")
        job: dict = given if isinstance(given, dict) else {}
        twin = by_run.get((job.get("agent"), job.get("env_id"), job.get("shape"), job.get("seed")))
        if job.get("protocol") != protocol:
            reason = f"of protocol {job.get('protocol')!r} (the grid's: {protocol!r})"
        elif twin is not None and job.get("timesteps") != twin.timesteps:
            reason = f"at another budget ({job.get('timesteps')} steps; the grid's: {twin.timesteps})"
        else:
            reason = "of jobs outside the grid (agent, shape or seed)"
        out.setdefault(reason, []).append(str(r.get("job_id")))
    return out


@dataclass
class _Plan:
    """One track's part of a bench command: its jobs, output directory, command line and grid."""

    track: str
    args: argparse.Namespace
    jobs: list
    out: Path
    command: str
    grid: Any
    grid_jobs: list


def _plan(args: argparse.Namespace) -> _Plan:
    """The jobs of ``args``'s one track, its output checked (nothing runs before every track's is)."""
    from rds_gym import bench
    from rds_gym.bench.runner import check_out_dir

    jobs, out, command = select_jobs(args)
    grid = grid_of(args)
    check_out_dir(out)
    check_grid(out, (grid.protocol.name, args.timesteps), args.overwrite)
    return _Plan(track_of(args), args, jobs, out, command, grid, bench.grid_jobs(grid, args.timesteps))


def plans_of(args: argparse.Namespace) -> list[_Plan]:
    """Every track's part of the command line (:func:`tracks_of`), all checked before anything runs.

    With several tracks (``--quick`` without ``--track``) a selection that leaves one track no job
    skips that track (a note says so) and is an error only if it leaves every track none; ``--out``,
    one folder, is refused: each track writes its own."""
    tracks = tracks_of(args)
    if len(tracks) > 1 and args.out:
        raise UsageError(
            f"--quick without --track runs the {' and '.join(tracks)} tracks, each into its own folder "
            f"({', '.join(str(track_dir(args, t)) for t in tracks)}); "
            "--out names one: add --track " + " or --track ".join(tracks)
        )
    plans: list[_Plan] = []
    empty: list[EmptySelection] = []
    others = getattr(args, "other_tracks", None) or {}
    for track in tracks:
        try:
            one = argparse.Namespace(**{**vars(args), "track": track})
            if track in others:
                others[track].select(one)  # it runs after the bench's tracks, by its own runner
                continue
            plans.append(_plan(one))
        except EmptySelection as error:
            if len(tracks) == 1:
                raise
            empty.append(error)
    if len(empty) == len(tracks):
        raise EmptySelection("; ".join(str(e) for e in empty))
    for skipped in empty:
        print(f"rds-gym: note: {skipped}; that track is skipped", file=sys.stderr)
    return plans


def other_tracks_of(args: argparse.Namespace) -> list[str]:
    """The added tracks (:class:`OtherTrack`) a command line runs: those of :func:`tracks_of` whose
    selection leaves them something (:func:`plans_of` has said which it skips)."""
    others = getattr(args, "other_tracks", None) or {}
    out = []
    for track in (t for t in tracks_of(args) if t in others):
        try:
            others[track].select(argparse.Namespace(**{**vars(args), "track": track}))
        except EmptySelection:
            continue
        out.append(track)
    return out


class _Progress:
    """The progress bar of a bench command (every track's jobs) with the ETA of :mod:`rds_gym.bench.eta`."""

    def __init__(self, total: int, workers: int, enabled: bool) -> None:
        from rds_gym.bench.eta import EtaTracker

        self.tracker = EtaTracker(workers)
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(
                total=total, desc="bench: ", unit="run",
                bar_format="{desc}{n_fmt}/{total_fmt} runs |{bar}| {elapsed} elapsed{postfix}",
            )  # fmt: skip

    def _show(self, last: str = "") -> None:
        from rds_gym.bench.eta import format_seconds

        if self.bar is None:
            return
        now = time.monotonic()
        left = self.tracker.remaining(now)
        ends = time.strftime("%H:%M", time.localtime(time.time() + left))
        self.bar.set_postfix_str(f"ETA {format_seconds(left)} (≈ {ends})" + (f"; {last}" if last else ""))

    def start(self, plan: _Plan, todo: list, later: list, later_starts: int) -> None:
        """``plan``'s jobs to run (``todo``, in order; the others were finished before) start now;
        ``later`` jobs run after them, in ``later_starts`` more calls."""
        if self.bar is None:  # no bar, no ETA (its priors import the learned agents' modules)
            return
        self.tracker.start(todo, time.monotonic(), later, later_starts)
        self.bar.total -= len(plan.jobs) - len(todo)
        self.bar.set_description(f"bench ({plan.track})")
        self._show()

    def finished(self, rec: dict) -> None:
        if self.bar is None:
            return
        seconds = rec.get("wall_clock_s")  # its compute time in the worker (no start-up)
        self.tracker.finish(rec["job_id"], time.monotonic(), seconds if isinstance(seconds, float) else None)
        self.bar.update(1)
        self._show(f"{rec['job_id']}: {rec['status']}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run(args: argparse.Namespace) -> int:
    """Run (or resume) the selected jobs of every track (:func:`plans_of`), then write each track's
    summary, CSVs and figures; the exit status."""
    import signal

    from rds_gym import bench

    plans = plans_of(args)
    if args.backend == "ray" and args.address:
        from rds_gym.bench.runner import check_ray_address

        check_ray_address(args.address)
    t0 = time.perf_counter()

    def on_term(signum: int, frame: Any) -> None:  # SIGTERM stops like Ctrl-C: finished runs are kept
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, on_term)
    if args.summary_only or args.figures_only:
        for p in plans:
            p.jobs = []
    total = sum(len(p.jobs) for p in plans)
    progress = _Progress(total, args.workers, not args.no_progress and total > 0)
    new: dict[str, list[dict]] = {}
    bad: list[dict] = []

    def finished(i: int, n: int, rec: dict) -> None:
        progress.finished(rec)

    try:
        for i, p in enumerate(plans):
            later = [j for q in plans[i + 1 :] for j in q.jobs]
            starts = sum(1 for q in plans[i + 1 :] if q.jobs)

            def started(todo: list, p: _Plan = p, later: list = later, starts: int = starts) -> None:
                progress.start(p, todo, later, starts)

            new[p.track] = [] if not p.jobs else bench.run_jobs(
                p.jobs, p.out, backend=args.backend, workers=args.workers, address=args.address,
                progress=finished, bad=bad, on_start=started,
            )  # fmt: skip
    except KeyboardInterrupt:
        progress.close()
        outs = " and ".join(f"{p.out}/runs/" for p in plans)
        print(
            f"rds-gym: interrupted; the finished runs are kept in {outs} (rerun to resume)", file=sys.stderr
        )
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    progress.close()
    for b in bad:
        print(f"rds-gym: warning: ignored and recomputed {b['file']}: {b['error']}", file=sys.stderr)
    failed = 0
    several = len(tracks_of(args)) > 1
    for p in plans:
        if several:
            print(f"\n## The {p.track} track ({p.out}/)\n")
        failed += _summarise(p, new.get(p.track, []), t0)
    others = getattr(args, "other_tracks", None) or {}
    for track in other_tracks_of(args):
        if several:
            print(f"\n## The {track} track ({track_dir(args, track)}/)\n")
        failed += others[track].run(args)
    return 1 if failed else 0


def _summarise(plan: _Plan, new: list[dict], t0: float) -> int:
    """Write ``plan``'s summary, CSVs and figures from every record of its grid in its folder and
    print its at-a-glance table; the number of failed runs."""
    from rds_gym import bench
    from rds_gym.bench import figures
    from rds_gym.bench.summary import glance, mixed_configs, write_summary
    from rds_gym.bench.tables import episode_rows

    args, out, grid = plan.args, plan.out, plan.grid
    # Every record of this grid stored in ``out`` (earlier parts and runs included), nothing else.
    ids = {j.job_id for j in plan.grid_jobs} | {j.job_id for j in plan.jobs}
    still_bad: list[dict] = []  # records that are still unusable (e.g. a copy under another name)
    stored = bench.load_records(out, still_bad)
    records = [r for r in stored if r.get("job_id") in ids]
    if args.figures_only:  # the figures of the stored records, nothing else rewritten
        written = figures.write_all(records, episode_rows(records), out)
        print(
            f"{len(written)} figures from {len(records)} run records → {out}/: "
            + ", ".join(p.name for p in written)
        )
        return 0
    left_out = _left_out(stored, ids, plan.grid_jobs, grid.protocol.name)
    if args.summary_only:
        for b in still_bad:
            print(f"rds-gym: warning: ignored {b['file']}: {b['error']}", file=sys.stderr)
    if left_out:
        n = sum(len(v) for v in left_out.values())
        why = "; ".join(f"{len(v)} {reason}" for reason, v in sorted(left_out.items()))
        print(
            f"rds-gym: warning: {n} valid run record(s) in {out}/runs/ are not of this grid and are not "
            f"counted ({len(records)} counted, {len(stored)} valid on disk): {why}; summary.md lists them",
            file=sys.stderr,
        )
    have = {r.get("job_id") for r in records}
    # A subset run tables only its own jobs; the grid's coverage is stated for the grid's own directory.
    missing = [j for j in plan.grid_jobs if j.job_id not in have] if _same_dir(out, full_dir(args)) else []
    md = write_summary(
        records,
        out,
        plan.command,
        bad=still_bad,
        grid=(grid.protocol.name, args.timesteps),
        left_out=left_out,
        missing=missing,
        smoke=grid.smoke,
    )
    for (agent, env_id), groups in mixed_configs(records).items():
        print(
            f"rds-gym: warning: {agent} on {env_id} pools runs of {len(groups)} configs (see summary.md)",
            file=sys.stderr,
        )
    rows = episode_rows(records)
    if not args.no_figures and rows:
        figures.write_all(records, rows, out)
    failed = [r for r in records if r.get("status") != "ok"]
    print(glance(md.read_text()))
    print(f"The whole summary (every table): {md}")
    print(
        f"{len(new)} runs now, {len(records) - len(new)} reused, {len(failed)} failed; "
        f"{time.perf_counter() - t0:.0f} s; written to {out}/"
    )
    return len(failed)


def add_parser(
    subparsers: Any, partial_root: Path, other_tracks: dict[str, OtherTrack] | None = None
) -> argparse.ArgumentParser:
    """Add the ``bench`` sub-command to ``subparsers``; a subset run outside the grid writes under
    ``partial_root``; ``other_tracks`` are the tracks the command line adds (:class:`OtherTrack`)."""
    others = dict(other_tracks or {})
    b = subparsers.add_parser(
        "bench",
        help="DS agents against learned baselines, the skill track by default → results/skill/ (resumable)",
    )
    b.add_argument(
        "--quick",
        action="store_true",
        help="a smoke test of the wiring (one or two shapes, short learned runs; a few minutes): without "
        "--track, the quick grids of the skill and the offsets tracks → results/skill-quick/ and "
        "results/bench-quick/"
        + "".join(f" and of the {t} track → {o.quick_out}/" for t, o in others.items())
        + "; with --track, that track's alone",
    )
    b.add_argument(
        "--track",
        choices=(*TRACK_NAMES, *others),
        default=None,
        help="skill (the default): the paper's setting, no agent observes the scored demonstration "
        "(reference agents as floor and ceiling; 8 test shapes) → results/skill/; offsets: the earlier "
        "protocol (learned agents observe the scored demonstration) → results/bench/; newdemo: the skill "
        "track's shapes, each start's demonstration handed to the agent before its episode (its update "
        "time recorded) → results/newdemo/"
        + (
            "; teach: a simulated teacher corrects each learner, what the teacher pays → results/teach/"
            if "teach" in others
            else ""
        ),
    )
    b.add_argument(
        "--out",
        help="output directory (default the track's folder: results/skill, results/bench or "
        "results/newdemo, their names ending in -quick under --quick; with --agents / --shapes / --seeds "
        "results/partial/<that folder's name>, never the full one); one track only",
    )
    b.add_argument("--backend", choices=("local", "ray"), default="local")
    b.add_argument("--address", help="Ray cluster address host:port (backend ray; default: a local instance)")
    b.add_argument("--workers", type=int, default=2, help="parallel runs (default 2)")
    b.add_argument(
        "--agents", nargs="+", metavar="AGENT", help="only these agents (method names, PPO variants)"
    )
    b.add_argument(
        "--shapes", nargs="+", metavar="SHAPE",
        help=f"only these LASA shapes ({JOINT_SHAPE} for the joint-space jobs)",
    )  # fmt: skip
    b.add_argument("--seeds", nargs="+", type=int, metavar="SEED", help="only these seeds (learned agents)")
    b.add_argument(
        "--part",
        choices=("ds", "learned"),
        help="only the grid's DS and reference agents or its learned agents, into the full directory "
        "(the parts add up)",
    )
    b.add_argument(
        "--timesteps",
        type=int,
        help="every learned agent's budget per run (default: the grid's, per agent)",
    )
    b.add_argument(
        "--summary-only",
        action="store_true",
        help="run nothing: rebuild summary.md, the CSVs and the figures from the records stored in --out",
    )
    b.add_argument(
        "--figures-only",
        action="store_true",
        help="run nothing and rewrite nothing but the figures, drawn from the grid's records stored in --out",
    )
    b.add_argument(
        "--overwrite",
        action="store_true",
        help="replace a summary.md / episodes.csv in --out that tables another grid (protocol, budget); "
        "without it such a run is refused before anything runs",
    )
    b.add_argument("--no-figures", action="store_true")
    b.add_argument("--no-progress", action="store_true")
    b.set_defaults(func=run, partial_root=partial_root, other_tracks=others)
    return b
