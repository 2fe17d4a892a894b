"""The bench's summary: ``episodes.csv``, ``curves.csv`` and ``summary.md``, the tables of
:mod:`rds_gym.bench.tables` written as Markdown (``median [low, high]`` for the headline numbers, each
with its bootstrap 95 % interval).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym.bench.protocol import TEST_SHAPES
from rds_gym.bench.tables import (
    CURVE_FIELDS,
    EPISODE_FIELDS,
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
)
from rds_gym.persistence import atomic_write_bytes

__all__ = ["write_summary", "COLUMNS", "glance_columns", "mixed_configs"]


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


COLUMNS = [
    ("agent", "agent"), ("shapes", "shapes"), ("runs", "runs"),
    ("sea_seen_ci", "SEA seen"), ("sea_held_out_ci", "SEA held-out"),
    ("shape_error_seen", "shape err. seen"), ("shape_error_held_out", "shape err. held-out"),
    ("sea_floor", "SEA floor"), ("success_ci", "success"), ("success_loose", "success (5× tol.)"),
    ("stall_rate_ci", "stall rate"), ("final_distance", "final dist."), ("time_to_goal", "time to goal [s]"),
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
    lines += [_md_table(clean, COLUMNS)]
    if len(shapes) > len(head):
        lines += [
            "",
            f"## {env_id}: every agent on all the shapes it ran ({len(shapes)} shapes), clean starts",
            "",
        ]
        lines += [_md_table(agent_table(rows, env_id, "clean"), COLUMNS)]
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
]  # fmt: skip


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
    for split in aggregate.SPLITS:
        matrices = aggregate.score_matrices(env_rows, env_id, split)
        if not matrices:
            continue
        est = aggregate.interval_estimates(matrices)
        out = []
        for agent in sorted(est, key=lambda a: -est[a]["iqm"]):
            e = est[agent]
            row: dict[str, Any] = {
                "agent": agent, "observes": observes.get(agent, ""), "runs_per_shape": e["runs_per_shape"],
                "iqm_ci": (e["iqm"], e["iqm_low"], e["iqm_high"]),
                "median_ci": (e["median"], e["median_low"], e["median_high"]),
                "mean_ci": (e["mean"], e["mean_low"], e["mean_high"]),
            }  # fmt: skip
            if REFERENCE_AGENT in matrices and agent != REFERENCE_AGENT:
                row["p_better_ci"] = aggregate.probability_of_improvement(matrices, agent, REFERENCE_AGENT)
            out.append(row)
        shapes = sorted({k[1] for k in table if k[2] == split})
        lines += ["", f"### {split} starts ({len(shapes)} shapes: {', '.join(shapes)})", ""]
        columns = [(k, t.format(ref=REFERENCE_AGENT)) for k, t in NORMALISED]
        lines += [_md_table(out, columns)]
    lines += ["", f"### {env_id}: median SEA per shape and split (what the scores are made from)", ""]
    lines += _per_shape_lines(env_rows)
    return lines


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


def write_summary(
    records: list[dict[str, Any]],
    out: str | Path,
    command: str,
    bad: list[dict[str, Any]] | None = None,
) -> Path:
    """Write ``episodes.csv``, ``curves.csv``, ``summary.md``; returns the Markdown path (the figures:
    :func:`rds_gym.bench.figures.write_all`, which reads these tables)."""
    out = Path(out)
    rows = episode_rows(records)
    curves = curve_rows(records)
    atomic_write_bytes(out / "episodes.csv", _csv(rows, EPISODE_FIELDS))
    atomic_write_bytes(out / "curves.csv", _csv(curves, CURVE_FIELDS))
    lines = [
        "# Bench: demonstration-reshaped DS agents against learned baselines",
        "",
        # The summary covers every record stored beside it, not only the last command's runs.
        f"Written by `{command}` from the {len(records)} run records in `runs/` (every number below is "
        "computed from `episodes.csv`, which holds their episodes).",
        "",
        "Protocol (rds_gym.bench.protocol): every agent learns from the first 3 demonstrations of a shape;",
        "evaluation from the starts of all demonstrations (seen = the 3 training ones, held-out = the rest)",
        "and, on the test shapes, from the seen starts offset by 2-20 mm; deterministic actions, the plain",
        "environment. SEA: the paper's swept error area against that start's 100-sample demonstration",
        "(path re-sampling), medians; its floor is what a perfect tracing scores; shape error: both paths",
        "re-sampled by arc length (0 for a perfect tracing). Success: within the env's goal tolerance at",
        "the end / within 5x it. Stall: standing (< 5 % of the reference's mean speed for 1 s) farther",
        "than 5 tolerances from the goal.",
    ]
    for env_id in sorted({r["env_id"] for r in rows}):
        lines += _normalised_sections(rows, env_id)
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
    if bad:
        lines += ["", "## Records ignored (not counted; a run recomputes their jobs)", ""]
        lines += [f"- `{Path(b['file']).name}`: {b['error']}" for b in bad]
    md = out / "summary.md"
    atomic_write_bytes(md, ("\n".join(lines) + "\n").encode())
    return md
