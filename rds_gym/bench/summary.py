"""The bench's summary: ``episodes.csv``, ``curves.csv`` and ``summary.md``, the tables of
:mod:`rds_gym.bench.tables` written as Markdown (``median [low, high]`` for the headline numbers, each
with its bootstrap 95 % interval).
"""

from __future__ import annotations

import csv
import io
import json
import math
import re
import shlex
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym.bench.metric_table import episode_fields, summary_columns
from rds_gym.bench.protocol import TEST_SHAPES
from rds_gym.bench.tables import (
    CURVE_FIELDS,
    GOAL_FACTOR,
    REFERENCE_AGENT,
    agent_table,
    comparison_shapes,
    curve_rows,
    curve_table,
    episode_rows,
    glance_table,
    in_progress,
    offset_table,
    ratio_table,
    robustness_table,
    run_table,
    update_table,
)
from rds_gym.persistence import atomic_write_bytes

__all__ = ["write_summary", "columns", "glance_columns", "grid_line", "mixed_configs", "read_grid"]


def grid_line(protocol: str, timesteps: int | None) -> str:
    """The line of ``summary.md`` naming the grid its numbers come from (:func:`read_grid` reads it):
    the evaluation protocol and the learned agents' budget (``None``: the grid's own, per agent)."""
    budget = "the grid's own (per agent)" if timesteps is None else f"{timesteps} steps per run"
    return f"Grid: protocol `{protocol}`, learned budget {budget}."


_GRID_LINE = re.compile(
    r"^Grid: protocol `([^`]+)`, learned budget (?:the grid's own|([0-9]+) steps per run)"
)
_WRITTEN_BY = re.compile(r"^Written by `(rds-gym bench[^`]*)`")


def read_grid(summary: str | Path) -> tuple[str, int | None] | None:
    """``(protocol name, learned budget or None)`` of the bench summary at ``summary``, from its
    :func:`grid_line` or, for a summary written before that line, from the command it names
    (``--quick`` → the quick protocol, ``--timesteps N`` → budget ``N``); ``None`` when the file
    is not a bench summary (or cannot be read): its grid is unknown."""
    from rds_gym import validation
    from rds_gym.bench.protocol import FULL_PROTOCOL, QUICK_PROTOCOL

    try:
        text = validation.read_regular_file(summary, "bench summary", max_bytes=64 * 1024 * 1024)
        lines = text.decode("utf-8", errors="replace").splitlines()[:20]
    except (OSError, ValueError):
        return None
    for line in lines:
        m = _GRID_LINE.match(line)
        if m:
            return m.group(1), None if m.group(2) is None else int(m.group(2))
    for line in lines:
        m = _WRITTEN_BY.match(line)
        if m:
            try:
                words = shlex.split(m.group(1))
            except ValueError:
                return None
            protocol = QUICK_PROTOCOL.name if "--quick" in words else FULL_PROTOCOL.name
            timesteps = None
            if "--timesteps" in words:
                i = words.index("--timesteps")
                if i + 1 >= len(words) or not words[i + 1].isdigit():
                    return None
                timesteps = int(words[i + 1])
            return protocol, timesteps
    return None


def mixed_configs(records: list[dict[str, Any]]) -> dict[tuple[str, str], list[list[str]]]:
    """Rows (agent, env id) whose finished records were trained with different hyper-parameters.

    A learned record carries the resolved config it ran with (``config``; records written before that
    field have none and are not compared). One row of the tables must be one configuration, so a change
    of a config file that left older records beside newer ones shows up here: ``{(agent, env_id):
    [job ids of one config, job ids of another, ...]}``, only for the rows with more than one.
    """
    groups: dict[tuple[str, str], dict[str, list[str]]] = {}
    for r in records:
        if r.get("status") != "ok" or not isinstance(r.get("config"), dict):
            continue
        key = (r["job"]["agent"], r["job"]["env_id"])
        canon = json.dumps(r["config"], sort_keys=True)
        groups.setdefault(key, {}).setdefault(canon, []).append(r["job_id"])
    return {k: sorted(map(sorted, g.values())) for k, g in sorted(groups.items()) if len(g) > 1}


def _fmt(v: Any) -> str:
    if isinstance(v, tuple) and len(v) == 3:
        est, lo, hi = v
        if not math.isfinite(est):
            return "–"
        return f"{_fmt(float(est))} [{_fmt(float(lo))}, {_fmt(float(hi))}]"
    if isinstance(v, float):
        if v != v:
            return "–"
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def _md_table(rows: list[dict[str, Any]], columns: list[tuple[str, str]]) -> str:
    head = "| " + " | ".join(title for _, title in columns) + " |"
    sep = "|" + "|".join("---" for _ in columns) + "|"
    body = ["| " + " | ".join(_fmt(r.get(key, float("nan"))) for key, _ in columns) + " |" for r in rows]
    return "\n".join([head, sep, *body])


def columns() -> list[tuple[str, str]]:
    """The per-agent table's ``(key, header)`` columns: the agent, its shapes and runs, every metric of
    the metric table with a column (:func:`rds_gym.bench.metric_table.summary_columns`), its cost."""
    return [
        ("agent", "agent"), ("shapes", "shapes"), ("runs", "runs"), *summary_columns(),
        ("env_samples", "env samples"), ("train_seconds", "train [s]"), ("wall_clock_s", "wall-clock [s]"),
    ]  # fmt: skip


OFFSETS = [
    ("agent", "agent"), ("offset_mm", "offset [mm]"), ("episodes", "episodes"), ("sea_ci", "SEA"),
    ("shape_error", "shape err."), ("success_ci", "success"), ("stall_rate_ci", "stall rate"),
    ("final_distance", "final dist."),
]  # fmt: skip
ROBUSTNESS = [
    ("agent", "agent"), ("condition", "condition"), ("episodes", "episodes"), ("success_ci", "success"),
    ("success_loose", "success (5× tol.)"), ("stall_rate_ci", "stall rate"), ("sea", "SEA (all starts)"),
    ("final_distance", "final dist."),
]  # fmt: skip
LEARNING = [
    ("agent", "learned agent"), ("shape", "shape"), ("runs", "runs"), ("first_steps", "first eval. [steps]"),
    ("first_sea", "SEA first"), ("final_steps", "final eval. [steps]"), ("final_sea", "SEA final"),
    ("final_below_first", "final < first"), ("last_from", "last step from [steps]"),
    ("last_change", "last step, median change"), ("last_fell", "last step fell"),
]  # fmt: skip
PER_RUN = [
    ("agent", "learned agent"), ("shape", "shape"), ("seeds", "seeds"), ("sea_runs", "SEA seen per run"),
    ("ratio_runs", f"ratio to {REFERENCE_AGENT} per run"), ("success_runs", "success per run"),
    ("train_runs", "train [s] per run"),
]  # fmt: skip
UPDATES = [
    ("agent", "agent"), ("means", "means"), ("handovers", "hand-overs"),
    ("update_seconds", "update [s], median"), ("update_seconds_max", "update [s], max"),
    ("update_env_samples", "env samples"),
]  # fmt: skip
RATIOS = [
    ("agent", "learned agent"), ("shapes", "shapes"), ("ref_sea", f"{REFERENCE_AGENT} SEA seen"),
    ("agent_sea", "agent SEA seen"), ("sea_ratio", f"SEA ratio agent / {REFERENCE_AGENT}"),
    ("ref_success", f"{REFERENCE_AGENT} success"), ("agent_success", "agent success"),
    ("env_samples", "env samples"), ("samples_to_match", f"samples to match {REFERENCE_AGENT}"),
    ("within_goal", f"runs within {GOAL_FACTOR:g}× of it (same shape)"),
]  # fmt: skip


def glance_columns(offset_mm: float, units: str) -> list[tuple[str, str]]:
    """:func:`glance_table`'s columns (the README copies that table)."""
    return [
        ("agent", "agent"), ("runs", "runs"), ("env_samples", "env samples"),
        ("sea_seen_ci", f"SEA seen [{units}]"), ("sea_ratio", f"ratio to {REFERENCE_AGENT}"),
        ("within_goal", f"runs within {GOAL_FACTOR:g}×"), ("far_sea_ci", f"SEA at {offset_mm:g} mm offset"),
        ("far_stall_ci", f"stall rate at {offset_mm:g} mm"),
    ]  # fmt: skip


def _headline_shapes(env_rows: list[dict[str, Any]]) -> set[str]:
    """The test shapes every agent ran (LASA), else the test shapes present, else every shape."""
    present = {r["shape"] for r in env_rows}
    test = present & set(TEST_SHAPES)
    return (test & comparison_shapes(env_rows)) or test or present


def _env_sections(rows: list[dict[str, Any]], curves: list[dict[str, Any]], env_id: str) -> list[str]:
    units = "rad²" if "JointReshape" in env_id else "mm²"
    env_rows = [r for r in rows if r["env_id"] == env_id]
    shapes = sorted({r["shape"] for r in env_rows})
    head = _headline_shapes(env_rows)
    lines: list[str] = []
    title = ", ".join(sorted(head)) if shapes != ["-"] else "its one reference"
    lines += ["", f"## {env_id}: every agent on the test shapes ({title}), clean starts", ""]
    lines += [
        f"SEA and shape error in {units}, medians over episodes; success and stall rates over episodes;"
    ]
    lines += ["`x [lo, hi]`: estimate and bootstrap 95 % interval.", ""]
    unfinished = in_progress(env_rows)
    if unfinished:
        which = ", ".join(f"{a} ({n} shape{'s' * (n != 1)})" for a, n in sorted(unfinished.items()))
        lines += [
            f"Still running, so tabled on the shapes they have so far and left out when the tables pick "
            f"the shapes every agent ran: {which}.",
            "",
        ]
    clean = agent_table(rows, env_id, "clean", head)
    lines += [_md_table(clean, columns())]
    if len(shapes) > len(head):
        lines += [
            "",
            f"## {env_id}: every agent on all the shapes it ran ({len(shapes)} shapes), clean starts",
            "",
        ]
        lines += [_md_table(agent_table(rows, env_id, "clean"), columns())]
    offset_rows = [r for r in env_rows if r["condition"] == "offset"]
    common = comparison_shapes(offset_rows) or {r["shape"] for r in offset_rows}
    offsets = offset_table(rows, env_id, common)
    ratios = ratio_table(rows, env_id, curves)
    if ratios and offsets:
        largest = max(o["offset_mm"] for o in offsets)
        lines += ["", f"## {env_id}: at a glance", ""]
        lines += [
            f"Rows of the tables below, joined: runs, env samples and SEA seen [{units}] from the clean",
            f"table ({', '.join(sorted(head))}), the ratio and the runs within {GOAL_FACTOR:g}× from the",
            f"ratio table, SEA and stall rate at the {largest:g} mm offset from the offset table.",
            "",
        ]
        lines += [_md_table(glance_table(clean, ratios, offsets), glance_columns(largest, units))]
    if offsets:
        names = ", ".join(sorted(common))
        lines += [
            "",
            f"## {env_id}: start offsets around the seen starts (shapes every agent ran: {names})",
            "",
        ]
        lines += [
            "The same offset draws for every agent (rds_gym.bench.protocol); 0 mm = the clean seen starts.",
            "",
        ]
        lines += [_md_table(offsets, OFFSETS)]
    robust = robustness_table(rows, env_id, head)
    if robust:
        lines += ["", f"## {env_id}: robustness on the test shapes (noisy starts, push, hold)", ""]
        lines += ["Stall rate is not scored under hold (the arm is held by force).", ""]
        lines += [_md_table(robust, ROBUSTNESS)]
    if ratios:
        lines += ["", f"## {env_id}: learned agents against {REFERENCE_AGENT} (clean seen starts)", ""]
        lines += [
            "Samples to match: per run, the environment samples at which its learning curve first",
            f"reaches {REFERENCE_AGENT}'s median SEA on the same shape (linear between evaluations); a run",
            "that never does is right-censored at its budget (counted as later than every run that did);",
            'median over runs with a 95 % bootstrap interval, "beyond budget" where that order statistic',
            "is censored.",
            "",
        ]
        lines += [_md_table(ratios, RATIOS)]
        lines += ["", f"## {env_id}: learned agents per run (clean seen starts)", ""]
        lines += [
            f"One entry per run, in the order of its seeds: the median SEA [{units}] over its seen",
            f"starts, that over {REFERENCE_AGENT}'s median on the same shape, the success rate, the",
            "training seconds.",
            "",
        ]
        lines += [_md_table(run_table(rows, env_id), PER_RUN)]
    learning = curve_table(curves, env_id)
    if learning:
        lines += ["", f"## {env_id}: learning curves (`curves.csv`: path SEA on the seen starts)", ""]
        lines += [
            "Ranges are over runs (seeds); the last step is each curve's previous evaluation to its final",
            "one: a median change near 0 with as many runs rising as falling is a flat curve.",
            "",
        ]
        lines += [_md_table(learning, LEARNING)]
    return lines


NORMALISED = [
    ("agent", "agent"), ("observes", "observes"), ("runs_per_shape", "episodes per shape"),
    ("iqm_ci", "IQM"), ("median_ci", "median"), ("mean_ci", "mean"), ("p_better_ci", "P(better than {ref})"),
    ("p_better_bc_ci", "P(better than {bc})"),
]  # fmt: skip

IMPROVEMENT_BASES = (REFERENCE_AGENT, "bc")
"""The agents every other is compared with by probability of improvement: the paper's method and
the best learned agent of the offsets track."""


def verdict_lines(
    est: dict[str, dict[str, float]], p_better: dict[str, dict[str, tuple]], split: str
) -> list[str]:
    """What the normalised table of one split shows, in words, by stated rules and nothing else:
    which agent has the highest IQM and whether its 95 % interval is clear of every other agent's;
    and, for each base of :data:`IMPROVEMENT_BASES`, which agents improve on it (the interval of
    P(better) above 0.5), which are worse (below 0.5) and which are not separated from it."""
    from rds_gym.agents.references import REFERENCE_AGENTS

    # The floors and the ceiling place the contenders; they are not contenders themselves.
    order = sorted((a for a in est if a not in REFERENCE_AGENTS), key=lambda a: -est[a]["iqm"])
    if not order:
        return []
    top = order[0]
    e = est[top]
    overlap = [a for a in order[1:] if est[a]["iqm_high"] >= e["iqm_low"]]
    lines = [
        f"- {split}: highest normalised IQM (reference agents aside) {top} {_fmt(e['iqm'])} "
        f"[{_fmt(e['iqm_low'])}, {_fmt(e['iqm_high'])}]; "
        + (
            f"its interval overlaps {', '.join(overlap)}'s."
            if overlap
            else "its interval is clear of every other agent's."
        )
    ]
    for base in IMPROVEMENT_BASES:
        if base not in est:
            continue
        groups: dict[str, list[str]] = {"better": [], "worse": [], "not separated": []}
        for agent in order:
            p = p_better.get(agent, {}).get(base)
            if agent == base or p is None:
                continue
            key = "better" if p[1] > 0.5 else "worse" if p[2] < 0.5 else "not separated"
            groups[key].append(f"{agent} {_fmt(p[0])}")
        said = "; ".join(f"{k}: {', '.join(v)}" for k, v in groups.items() if v)
        lines.append(
            f"  - against {base} (P(better), interval clear of 0.5 or not): {said or 'no other agent'}."
        )
    return lines


def _normalised_sections(rows: list[dict[str, Any]], env_id: str) -> list[str]:
    """The normalised scores of :mod:`rds_gym.bench.aggregate` per split, and the raw per-shape
    medians they are made from (empty without the reference agents' floor and ceiling)."""
    from rds_gym.bench import aggregate

    env_rows = [r for r in rows if r["env_id"] == env_id]
    table = aggregate.anchors(env_rows)
    if not table:
        return []
    observes = {r["agent"]: r.get("observes", "") for r in env_rows}
    lines = [
        "",
        f"## {env_id}: normalised scores (0 = the unreshaped base system, 1 = the scripted tracker)",
        "",
    ]
    lines += [
        f"Per episode, (floor - SEA) / (floor - ceiling), floor and ceiling the median SEA of "
        f"`{aggregate.FLOOR_AGENT}` and `{aggregate.CEILING_AGENT}` on the same shape and split "
        "(rds_gym.bench.aggregate); higher is better, below 0 is worse than not reshaping. Aggregates "
        "over the (episodes × shapes) matrix as rliable computes them, with 95 % stratified-bootstrap "
        f"intervals; P(better than {REFERENCE_AGENT}): the probability that an episode of the agent scores "
        f"above one of {REFERENCE_AGENT} on the same shape. The tracker observes the scored demonstration "
        "(the ceiling); every other agent observes what its `observes` column says.",
    ]
    verdict: list[str] = []
    head = len(lines)
    for split in aggregate.SPLITS:
        matrices = aggregate.score_matrices(env_rows, env_id, split)
        if not matrices:
            continue
        est = aggregate.interval_estimates(matrices)
        p_better: dict[str, dict[str, tuple]] = {}
        out = []
        for agent in sorted(est, key=lambda a: -est[a]["iqm"]):
            e = est[agent]
            row: dict[str, Any] = {
                "agent": agent, "observes": observes.get(agent, ""), "runs_per_shape": e["runs_per_shape"],
                "iqm_ci": (e["iqm"], e["iqm_low"], e["iqm_high"]),
                "median_ci": (e["median"], e["median_low"], e["median_high"]),
                "mean_ci": (e["mean"], e["mean_low"], e["mean_high"]),
            }  # fmt: skip
            for base, key in zip(IMPROVEMENT_BASES, ("p_better_ci", "p_better_bc_ci"), strict=True):
                if base in matrices and agent != base:
                    row[key] = aggregate.probability_of_improvement(matrices, agent, base)
                    p_better.setdefault(agent, {})[base] = row[key]
            out.append(row)
        shapes = sorted({k[1] for k in table if k[2] == split})
        verdict += verdict_lines(est, p_better, f"{split} starts ({len(shapes)} shapes)")
        lines += ["", f"### {split} starts ({len(shapes)} shapes: {', '.join(shapes)})", ""]
        columns = [(k, t.format(ref=REFERENCE_AGENT, bc=IMPROVEMENT_BASES[1])) for k, t in NORMALISED]
        lines += [_md_table(out, columns)]
    if verdict:
        lines[head:head] = [
            "",
            f"### {env_id}: what these tables show (generated by rule from the tables below)",
            "",
            *verdict,
        ]
    lines += ["", f"### {env_id}: median SEA per shape and split (what the scores are made from)", ""]
    lines += _per_shape_lines(env_rows)
    return lines


def _track_lines(grid: tuple[str, int | None] | None) -> list[str]:
    """The new-demonstration track's rule, and the agents its grid does not run yet, under the protocol."""
    from rds_gym.bench.protocol import PROTOCOLS, TRACKS

    protocol = PROTOCOLS.get(grid[0]) if grid is not None else None
    if protocol is None or protocol.track != "newdemo":
        return []
    from rds_gym.bench import NEWDEMO_NOT_RUN

    lines = ["", f"Track `newdemo`: {TRACKS['newdemo']}."]
    if NEWDEMO_NOT_RUN:
        lines += ["", "Not yet run on this track:"]
        lines += [f"- {name}: {why}." for name, why in sorted(NEWDEMO_NOT_RUN.items())]
    return lines


def _update_lines(rows: list[dict[str, Any]], env_id: str) -> list[str]:
    """The new-demonstration track's section: what each agent spent on the demonstrations handed to it."""
    table = update_table(rows, env_id)
    if not table:
        return []
    return [
        "",
        f"## {env_id}: the new demonstration's hand-over, per agent",
        "",
        "Before each episode the demonstration it is scored against was handed to the agent by its own",
        "means (add_demonstration, refit, observation, none); one hand-over per run and demonstration,",
        "shared by the episodes scored against it. Wall time of the hand-over; environment steps it took.",
        "",
        _md_table(table, UPDATES),
    ]


def _per_shape_lines(env_rows: list[dict[str, Any]]) -> list[str]:
    from rds_gym.bench import aggregate

    med: dict[tuple[str, str, str], list[float]] = {}
    for r in env_rows:
        split = aggregate.episode_split(r)
        if split is not None and isinstance(r.get("sea"), (int, float)):
            med.setdefault((r["agent"], split, r["shape"]), []).append(float(r["sea"]))
    shapes = sorted({k[2] for k in med})
    agents = sorted({k[0] for k in med})
    head = "| agent | split | " + " | ".join(shapes) + " |"
    lines = [head, "|" + "---|" * (len(shapes) + 2)]
    for agent in agents:
        for split in aggregate.SPLITS:
            vals = [med.get((agent, split, s)) for s in shapes]
            if not any(vals):
                continue
            cells = [_fmt(float(np.median(v))) if v else "–" for v in vals]
            lines.append(f"| {agent} | {split} | " + " | ".join(cells) + " |")
    return lines


def _csv(rows: list[dict[str, Any]], fields: tuple[str, ...]) -> bytes:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(fields), extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue().encode()


SMOKE_LINES = [
    "**A smoke test, not a result.** `--quick` runs a few shapes, one seed and short learned budgets",
    "to check that every part of the bench runs and writes its tables and figures. Its numbers say",
    "nothing about how the agents compare (its learned agents stop long before they have learned):",
    "the full bench's summary does.",
    "",
]


def glance(markdown: str) -> str:
    """The part of a summary a terminal should show: its at-a-glance, normalised-score and hand-over
    sections (the whole file is too long to read there), else its opening paragraphs."""
    sections = markdown.split("\n## ")
    heads = ("at a glance", "normalised", "hand-over")
    keep = [s for s in sections[1:] if any(h in s.split("\n", 1)[0] for h in heads)]
    if not keep:
        return "\n\n".join(markdown.split("\n\n")[:4])
    return "\n".join("## " + s.rstrip() + "\n" for s in keep)


def coverage_lines(n_recorded: int, missing: list[Any]) -> list[str]:
    """What a summary cut short by compute must say first: how many of its grid's runs it holds
    and, per agent and environment, which shapes and seeds have no record yet (``[]`` when none)."""
    if not missing:
        return []
    by: dict[tuple[str, str], list[Any]] = {}
    for j in missing:
        by.setdefault((j.agent, j.env_id), []).append(j)
    lines = [
        f"**Incomplete grid: {n_recorded} of {n_recorded + len(missing)} runs are in these tables.** The",
        "runs below have no record yet (not run for lack of compute, not failed); every table is over the",
        "records that exist, so rows of different agents may rest on different seeds and shapes.",
        "",
    ]
    for (agent, env_id), jobs in sorted(by.items()):
        shapes = sorted({j.shape or "-" for j in jobs})
        seeds = sorted({j.seed for j in jobs})
        lines.append(
            f"- {agent} on {env_id}: {len(jobs)} run(s) missing (shapes {', '.join(shapes)}; "
            f"seeds {', '.join(str(s) for s in seeds)})"
        )
    return [*lines, ""]


def write_summary(
    records: list[dict[str, Any]],
    out: str | Path,
    command: str,
    bad: list[dict[str, Any]] | None = None,
    grid: tuple[str, int | None] | None = None,
    left_out: dict[str, list[str]] | None = None,
    missing: list[Any] | None = None,
    smoke: bool = False,
) -> Path:
    """Write ``episodes.csv``, ``curves.csv``, ``summary.md``; returns the Markdown path (the figures:
    :func:`rds_gym.bench.figures.write_all`, which reads these tables).

    ``grid`` (protocol name, learned budget) is stated in the summary (:func:`grid_line`), so a
    later run can tell whether it would replace results of another grid; ``left_out`` (reason →
    job ids) lists the valid records stored beside it that are not of that grid, hence not counted;
    ``missing`` (the grid's :class:`~rds_gym.bench.Job` s without a record) is stated near the top
    (:func:`coverage_lines`), so a table cut by compute says so.
    """
    out = Path(out)
    rows = episode_rows(records)
    curves = curve_rows(records)
    atomic_write_bytes(out / "episodes.csv", _csv(rows, episode_fields()))
    atomic_write_bytes(out / "curves.csv", _csv(curves, CURVE_FIELDS))
    lines = [
        "# Bench: demonstration-reshaped DS agents against learned baselines",
        "",
        # The summary covers every record stored beside it, not only the last command's runs.
        f"Written by `{command}` from the {len(records)} run records in `runs/` (every number below is "
        "computed from `episodes.csv`, which holds their episodes).",
        "",
        *([grid_line(*grid), ""] if grid is not None else []),
        *coverage_lines(len(records), missing or []),
        *(SMOKE_LINES if smoke else []),
        "Protocol (rds_gym.bench.protocol): every agent learns from the first 3 demonstrations of a shape;",
        "evaluation from the starts of all demonstrations (seen = the 3 training ones, held-out = the rest)",
        "and, on the test shapes, from the seen starts offset by 2-20 mm; deterministic actions, the plain",
        "environment. SEA: the paper's swept error area against that start's 100-sample demonstration",
        "(path re-sampling), medians; its floor is what a perfect tracing scores; shape error: both paths",
        "re-sampled by arc length (0 for a perfect tracing). Success: within the env's goal tolerance at",
        "the end / within 5x it. Stall: standing (< 5 % of the reference's mean speed for 1 s) farther",
        "than 5 tolerances from the goal.",
        *_track_lines(grid),
    ]
    for env_id in sorted({r["env_id"] for r in rows}):
        lines += _normalised_sections(rows, env_id)
        lines += _update_lines(rows, env_id)
        lines += _env_sections(rows, curves, env_id)
    mixed = mixed_configs(records)
    if mixed:
        lines += ["", "## Rows that mix configurations (their numbers pool different hyper-parameters)", ""]
        for (agent, env_id), ids in mixed.items():
            groups = "; ".join(", ".join(f"`{i}`" for i in g) for g in ids)
            lines.append(f"- {agent} on {env_id}: {len(ids)} configs: {groups}")
    failed = [r for r in records if r.get("status") != "ok"]
    if failed:
        lines += ["", "## Failed runs", ""]
        lines += [f"- `{r['job_id']}`: {str(r.get('error', '?'))[:300]}" for r in failed]
    if left_out:
        n = sum(len(v) for v in left_out.values())
        lines += ["", f"## Records of other grids ({n}: not counted above)", ""]
        lines += [
            "Valid run records in `runs/` that are not jobs of this summary's grid; the command that ran",
            "them (another `--timesteps`, `--quick`) tables them, into another `--out`.",
            "",
        ]
        for reason, job_ids in sorted(left_out.items()):
            shown = ", ".join(f"`{i}`" for i in job_ids[:10]) + (
                f" and {len(job_ids) - 10} more" if len(job_ids) > 10 else ""
            )
            lines.append(f"- {len(job_ids)} {reason}: {shown}")
    if bad:
        lines += ["", "## Records ignored (not counted; a run recomputes their jobs)", ""]
        lines += [f"- `{Path(b['file']).name}`: {b['error']}" for b in bad]
    md = out / "summary.md"
    atomic_write_bytes(md, ("\n".join(lines) + "\n").encode())
    return md
