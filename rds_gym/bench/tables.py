"""The bench's tables, computed from its records: every episode and every learning-curve point as a
row, then per agent (and condition, offset, shape) the medians, rates and ratios the summary reports,
the headline ones with bootstrap 95 % intervals (:func:`rds_gym.bench.protocol.bootstrap_ci`, runs
resampled within shapes, episodes within runs) as ``(estimate, low, high)``.

:mod:`rds_gym.bench.summary` writes them as Markdown and CSV, :mod:`rds_gym.bench.figures` draws them.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from rds_gym.bench import metric_table
from rds_gym.bench.protocol import bootstrap_ci, bootstrap_ratio_ci

__all__ = [
    "episode_rows",
    "curve_rows",
    "agent_table",
    "offset_table",
    "samples_to_match",
    "run_samples_to_match",
    "format_samples_to_match",
    "aligned_curves",
    "ratio_table",
    "curve_table",
    "run_table",
    "robustness_table",
    "comparison_shapes",
    "in_progress",
    "glance_table",
    "update_table",
    "REFERENCE_AGENT",
    "GOAL_FACTOR",
    "CURVE_FIELDS",
]

REFERENCE_AGENT = "Linear+RDS"
"""The DS agent learned agents are measured against (the paper's method on its simplest base)."""
GOAL_FACTOR = 2.0
"""The issue's goal for a learned agent: a run's seen-start SEA within this factor of the reference's
on the same shape (the ratio table counts such runs)."""

CURVE_FIELDS = ("agent", "shape", "seed", "env_steps", "sea", "success")


def _shape_label(shape: str | None) -> str:
    return "-" if shape is None else str(shape)


def episode_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One flat row per evaluated episode of the successful records (shape ``"-"`` without shapes), with
    the fields of ``episodes.csv`` (:func:`rds_gym.bench.metric_table.episode_fields`) the episode has.
    The ``update_*`` fields are the new-demonstration track's hand-over
    (:class:`rds_gym.bench.evaluate.HandOver`): absent on the other tracks."""
    fields = metric_table.episode_fields()
    rows = []
    for rec in records:
        if rec.get("status") != "ok":
            continue
        job = rec["job"]
        for ep in rec["episodes"]:
            rows.append({
                **{k: ep[k] for k in fields if k in ep},
                "agent": job["agent"], "kind": rec["kind"], "env_id": job["env_id"],
                "shape": _shape_label(job["shape"]), "seed": job["seed"], "env_samples": rec["env_samples"],
                "train_seconds": rec["train_seconds"], "wall_clock_s": rec.get("wall_clock_s", float("nan")),
            })  # fmt: skip
    return rows


def _curve_value(point: dict[str, Any], key: str) -> float:
    """A curve point's ``key`` (``sea``, ``success``; training's curves store them as ``train_<key>``).

    ``sea`` is the paper's path SEA (``train_path_sea``), the measure every bench table and the DS
    agents' lines use; the environment's time-aligned area (``train_sea``) only where a curve has no
    path SEA (records written before training's curve kept it)."""
    keys = (key, "train_path_sea", f"train_{key}") if key == "sea" else (key, f"train_{key}")
    for k in keys:
        v = point.get(k)
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            return float(v)
    return float("nan")


def curve_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Learning-curve points of every learned run: agent, shape, seed, env_steps, sea, success."""
    rows = []
    for rec in records:
        if rec.get("status") != "ok" or not rec.get("curve"):
            continue
        job = rec["job"]
        for point in rec["curve"]:
            if not isinstance(point, dict):
                continue
            steps = point.get("env_steps", point.get("timesteps"))
            if not isinstance(steps, (int, float)) or isinstance(steps, bool):
                continue
            rows.append({
                "agent": job["agent"], "env_id": job["env_id"], "shape": _shape_label(job["shape"]),
                "seed": job["seed"], "env_steps": int(steps), "sea": _curve_value(point, "sea"),
                "success": _curve_value(point, "success"),
            })  # fmt: skip
    return rows


def _num(v: Any) -> float:
    if v is None or isinstance(v, str):
        return float("nan")
    return float(v)


def _runs(rows: Iterable[dict[str, Any]], key: str) -> tuple[list[list[float]], list[str]]:
    """Episode values of ``key`` grouped by run (shape, seed), and each run's shape (the stratum)."""
    by: dict[tuple[str, int], list[float]] = defaultdict(list)
    for r in rows:
        by[(r["shape"], r["seed"])].append(_num(r.get(key)))
    keys = sorted(by)
    return [by[k] for k in keys], [k[0] for k in keys]


def _ci(rows: list[dict[str, Any]], key: str, stat: Callable[[np.ndarray], float]) -> tuple[float, ...]:
    runs, strata = _runs(rows, key)
    return bootstrap_ci(runs, stat, strata)


def _median(values: list[Any]) -> float:
    arr = np.asarray([_num(v) for v in values], dtype=float)
    arr = arr[np.isfinite(arr)]
    return float(np.median(arr)) if arr.size else float("nan")


def _mean(values: list[Any]) -> float:
    arr = np.asarray([_num(v) for v in values], dtype=float)
    arr = arr[np.isfinite(arr)]
    return float(np.mean(arr)) if arr.size else float("nan")


def agent_table(
    rows: list[dict[str, Any]],
    env_id: str,
    condition: str = "clean",
    shapes: set | None = None,
    intervals: bool = True,
) -> list[dict[str, Any]]:
    """Per agent on ``env_id`` under ``condition`` (on ``shapes``, default all): env samples, training
    and wall-clock time, and every metric of :data:`rds_gym.bench.metric_table.METRICS` as the table
    says (median or mean; seen / held-out; SEA, shape error, success, stall rate, final distance, time
    to goal, ...); with ``intervals`` the metrics that have one as ``(estimate, low, high)`` in
    ``*_ci`` keys."""
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["env_id"] == env_id and r["condition"] == condition and (shapes is None or r["shape"] in shapes):
            groups[r["agent"]].append(r)
    table = []
    for agent, rs in groups.items():
        seen = [r for r in rs if r["split"] == "seen"]
        held = [r for r in rs if r["split"] == "held-out"]
        runs = {(r["shape"], r["seed"]): r for r in rs}
        row: dict[str, Any] = {
            "agent": agent,
            "kind": rs[0]["kind"],
            "shapes": len({r["shape"] for r in rs}),
            "runs": len(runs),
            "episodes": len(rs),
            "env_samples": _mean([r["env_samples"] for r in runs.values()]),
            "train_seconds": _mean([r["train_seconds"] for r in runs.values()]),
            "wall_clock_s": _mean([r.get("wall_clock_s") for r in runs.values()]),
        }
        for (
            m
        ) in metric_table.METRICS:  # the metric table: each metric's aggregate, per split, with its interval
            agg, stat = (_median, np.median) if m.aggregate == "median" else (_mean, np.mean)
            parts = ((f"{m.key}_seen", seen), (f"{m.key}_held_out", held)) if m.by_split else ((m.key, rs),)
            for key, group in parts:
                row[key] = agg([r.get(m.name) for r in group])
                if intervals and m.interval:
                    row[f"{key}_ci"] = _ci(group, m.name, stat)
        table.append(row)
    return sorted(table, key=lambda t: (t["kind"] != "ds", t["agent"]))


def offset_table(rows: list[dict[str, Any]], env_id: str, shapes: set | None = None) -> list[dict[str, Any]]:
    """Per agent and start offset (condition ``offset``): SEA, shape error, success and stall rate."""
    by: dict[tuple[str, float], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["env_id"] == env_id and r["condition"] == "offset" and (shapes is None or r["shape"] in shapes):
            by[(r["agent"], float(r["offset_mm"]))].append(r)
    out = []
    for (agent, offset), rs in sorted(by.items(), key=lambda kv: (kv[1][0]["kind"] != "ds", kv[0])):
        out.append({
            "agent": agent, "offset_mm": offset, "episodes": len(rs), "shapes": len({r["shape"] for r in rs}),
            "sea_ci": _ci(rs, "sea", np.median), "shape_error": _median([r["shape_error"] for r in rs]),
            "success_ci": _ci(rs, "success", np.mean), "stall_rate_ci": _ci(rs, "stalled", np.mean),
            "final_distance": _median([r["final_distance"] for r in rs]),
        })  # fmt: skip
    return out


def aligned_curves(
    curves: list[dict[str, Any]], agent: str, key: str, shapes: set | None = None, points: int = 21
) -> tuple[np.ndarray, dict[tuple[str, int], np.ndarray]]:
    """``agent``'s learning curves on a common grid of environment steps, one array per run.

    Runs evaluate at different steps (PPO's rollouts, BC's warm-up), so each run's value at a grid
    point is its latest evaluation at or before it (NaN before its first). The grid runs from 0 to
    the shortest run's last evaluation, in ``points`` steps.
    """
    runs: dict[tuple[str, int], list[tuple[int, float]]] = defaultdict(list)
    for c in curves:
        if c["agent"] == agent and (shapes is None or c["shape"] in shapes):
            runs[(c["shape"], c["seed"])].append((c["env_steps"], c[key]))
    if not runs:
        return np.zeros(0), {}
    end = min(max(s for s, _ in pts) for pts in runs.values())
    grid = np.linspace(0, end, points).round()
    out = {}
    for run, pts in runs.items():
        pts.sort()
        steps = np.array([s for s, _ in pts], dtype=float)
        vals = np.array([v for _, v in pts], dtype=float)
        idx = np.searchsorted(steps, grid, side="right") - 1
        out[run] = np.where(idx >= 0, vals[np.clip(idx, 0, None)], np.nan)
    return grid, out


def run_samples_to_match(points: Iterable[tuple[float, float]], target: float) -> tuple[float, bool]:
    """The environment samples at which one run's learning curve first reaches ``target`` SEA.

    ``points`` are the run's ``(env_steps, sea)`` evaluations. Between the last evaluation above the
    target and the first at or below it the curve is taken as linear in samples, so the count is
    not quantised to the evaluation grid. Returns ``(samples, True)`` when it is reached (at the
    first evaluation: that evaluation's count, which for a run that starts from a clone is the
    clone's, as recorded), else ``(last evaluation's samples, False)``: right-censored there.
    """
    pts = sorted((float(s), float(v)) for s, v in points if math.isfinite(float(v)))
    if not pts:
        raise ValueError("run_samples_to_match needs at least one finite evaluation")
    if not math.isfinite(target):
        raise ValueError(f"the target SEA must be finite, got {target!r}")
    prev = None
    for steps, sea in pts:
        if sea <= target:
            if prev is None:
                return steps, True
            s0, v0 = prev
            return s0 + (v0 - target) / (v0 - sea) * (steps - s0), True
        prev = (steps, sea)
    return pts[-1][0], False


def samples_to_match(
    curves: list[dict[str, Any]],
    agent: str,
    targets: dict[str, float],
    shapes: set | None = None,
    reps: int = 2000,
    seed: int = 0,
) -> dict[str, Any] | None:
    """Per run of ``agent`` (shape, seed), :func:`run_samples_to_match` of its curve against the
    target of its own shape (``targets[shape]``: the reference's median SEA there, since shapes'
    scales differ); then the median over runs with a 95 % bootstrap interval (runs resampled).

    A run that never reaches its target counts as reaching it after every run that did (right
    censoring: all runs share one budget, so it is later than any observed count). The median and
    the interval's ends are order statistics (``inverted_cdf``), so each is either an observed
    count or ``inf`` — said as "beyond the budget", never a number the curves do not hold.
    Returns ``None`` without runs.
    """
    runs: dict[tuple[str, int], list[tuple[float, float]]] = defaultdict(list)
    for c in curves:
        if c["agent"] == agent and (shapes is None or c["shape"] in shapes) and c["shape"] in targets:
            runs[(c["shape"], c["seed"])].append((c["env_steps"], c["sea"]))
    values, censored = [], 0
    for (shape, _), pts in sorted(runs.items()):
        samples, reached = run_samples_to_match(pts, targets[shape])
        values.append(samples if reached else math.inf)
        censored += not reached
    if not values:
        return None
    x = np.array(values)
    rng = np.random.default_rng(seed)
    boot = np.sort(x[rng.integers(0, len(x), (reps, len(x)))], axis=1)
    meds = boot[:, (len(x) - 1) // 2]  # the lower median, an order statistic like np's inverted_cdf
    return {
        "median": float(np.percentile(x, 50, method="inverted_cdf")),
        "low": float(np.percentile(meds, 2.5, method="inverted_cdf")),
        "high": float(np.percentile(meds, 97.5, method="inverted_cdf")),
        "runs": len(x), "censored": censored,
    }  # fmt: skip


def format_samples_to_match(m: dict[str, Any] | None) -> str:
    """``"92 k [61 k, 130 k] (1/20 censored)"``; ``inf`` as "beyond budget"."""
    if m is None:
        return "–"

    def one(v: float) -> str:
        return "beyond budget" if math.isinf(v) else _samples(v)

    return f"{one(m['median'])} [{one(m['low'])}, {one(m['high'])}] ({m['censored']}/{m['runs']} censored)"


def ratio_table(
    rows: list[dict[str, Any]],
    env_id: str,
    curves: list[dict[str, Any]] | None = None,
    reference: str = REFERENCE_AGENT,
) -> list[dict[str, Any]]:
    """Per learned agent, on the shapes it shares with ``reference`` (clean seen starts): both median
    SEAs, their ratio with a bootstrap interval, success, and the samples it needs to match."""
    clean = [r for r in rows if r["env_id"] == env_id and r["condition"] == "clean" and r["split"] == "seen"]
    learned = sorted({r["agent"] for r in clean if r["kind"] != "ds"})
    out = []
    for agent in learned:
        mine = [r for r in clean if r["agent"] == agent]
        shapes = {r["shape"] for r in mine}
        ref = [r for r in clean if r["agent"] == reference and r["shape"] in shapes]
        if not ref:
            continue
        shapes &= {r["shape"] for r in ref}
        mine = [r for r in mine if r["shape"] in shapes]
        (num, num_strata), (den, den_strata) = _runs(mine, "sea"), _runs(ref, "sea")
        ref_sea = _median([r["sea"] for r in ref])
        targets = {sh: _median([r["sea"] for r in ref if r["shape"] == sh]) for sh in shapes}
        env_curves = [c for c in curves or [] if c["env_id"] == env_id]
        match = samples_to_match(env_curves, agent, targets, shapes)
        out.append({
            "agent": agent, "shapes": len(shapes), "ref_sea": ref_sea,
            "agent_sea": _ci(mine, "sea", np.median),
            "sea_ratio": bootstrap_ratio_ci(num, den, np.median, num_strata, den_strata),
            "ref_success": _ci(ref, "success", np.mean), "agent_success": _ci(mine, "success", np.mean),
            "env_samples": _mean([r["env_samples"] for r in mine]),
            "samples_to_match": format_samples_to_match(match),
            "within_goal": _runs_within(num, num_strata, ref, GOAL_FACTOR),
        })  # fmt: skip
    return out


def _samples(v: float) -> str:
    """Environment samples as a reader counts them: 0, 201 k, 1.0 M."""
    if not math.isfinite(v):
        return "–"
    if v >= 1e6:
        return f"{v / 1e6:.1f} M"
    return f"{v / 1e3:.0f} k" if v >= 1e3 else f"{v:.0f}"


def glance_table(
    clean: list[dict[str, Any]], ratios: list[dict[str, Any]], offsets: list[dict[str, Any]]
) -> list[dict[str, Any]]:
    """One row per agent joining the tables already computed: the clean table's runs, samples and
    seen-start SEA (:func:`agent_table`), the ratio table's ratio and runs within the goal
    (:func:`ratio_table`), and SEA and stall rate at the largest start offset (:func:`offset_table`)."""
    ratio_by = {r["agent"]: r for r in ratios}
    largest = max((o["offset_mm"] for o in offsets), default=None)
    far = {o["agent"]: o for o in offsets if o["offset_mm"] == largest}
    out = []
    for t in clean:
        agent, rt, o = t["agent"], ratio_by.get(t["agent"], {}), far.get(t["agent"], {})
        out.append({
            "agent": agent, "runs": t["runs"], "env_samples": _samples(t["env_samples"]),
            "sea_seen_ci": t["sea_seen_ci"],
            "sea_ratio": "1 (the reference)" if agent == REFERENCE_AGENT else rt.get("sea_ratio", "–"),
            "within_goal": rt.get("within_goal", "–"), "far_sea_ci": o.get("sea_ci", "–"),
            "far_stall_ci": o.get("stall_rate_ci", "–"),
        })  # fmt: skip
    return out


def _median_sea_by_shape(rows: Iterable[dict[str, Any]]) -> dict[str, float]:
    """Each shape's median SEA over the given episode rows."""
    by: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        by[r["shape"]].append(r["sea"])
    return {shape: _median(v) for shape, v in by.items()}


def _runs_within(runs: list[list[float]], shapes: list[str], ref: list[dict[str, Any]], factor: float) -> str:
    """``k / n``: of the runs (:func:`_runs`: episode values and each run's shape), those whose median
    SEA is at most ``factor`` times the reference's median SEA on the same shape."""
    ref_sea = _median_sea_by_shape(ref)
    ok = sum(_median(v) <= factor * ref_sea.get(s, math.nan) for v, s in zip(runs, shapes, strict=True))
    return f"{ok} / {len(runs)}"


def _value(v: float) -> str:
    """One SEA (or seconds) value as the tables write it: whole units from 100 up."""
    if not math.isfinite(v):
        return "–"
    return f"{v:.0f}" if abs(v) >= 100 else f"{v:.3g}"


def _range(values: list[float]) -> str:
    """``min–max`` of SEA values, to the mm² above 100 (a single value when they agree)."""
    lo, hi = (_value(v) for v in (min(values), max(values)))
    return lo if lo == hi else f"{lo}–{hi}"


def curve_table(curves: list[dict[str, Any]], env_id: str) -> list[dict[str, Any]]:
    """Per learned agent and shape, what its learning curves (seen-start path SEA) did: the range over
    runs of the first and the final evaluation, in how many runs the final one is below the first, and
    the last step of each curve (previous evaluation to final, median relative change; in how many
    runs it still fell), which says whether the curves had flattened at the end of the budget."""
    runs: dict[tuple[str, str, int], list[tuple[int, float]]] = defaultdict(list)
    for c in curves:
        if c["env_id"] == env_id and math.isfinite(c["sea"]):
            runs[(c["agent"], c["shape"], c["seed"])].append((c["env_steps"], c["sea"]))
    by: dict[tuple[str, str], list[list[tuple[int, float]]]] = defaultdict(list)
    for (agent, shape, _), pts in runs.items():
        by[(agent, shape)].append(sorted(pts))
    out = []
    for (agent, shape), curves_ in sorted(by.items()):
        first = [pts[0][1] for pts in curves_]
        final = [pts[-1][1] for pts in curves_]
        tails = [(pts[-2], pts[-1]) for pts in curves_ if len(pts) > 1]
        change = [(b[1] - a[1]) / a[1] for a, b in tails if a[1] > 0]
        n = len(curves_)
        out.append({
            "agent": agent, "shape": shape, "runs": n,
            "first_steps": round(_median([pts[0][0] for pts in curves_])),
            "first_sea": _range(first),
            "final_steps": round(_median([pts[-1][0] for pts in curves_])),
            "final_sea": _range(final),
            "final_below_first": f"{sum(b < a for a, b in zip(first, final, strict=True))} / {n}",
            "last_from": round(_median([a[0] for a, _ in tails])) if tails else "–",
            "last_change": f"{round(100 * _median(change)):+d} %" if change else "–",
            "last_fell": f"{sum(b[1] < a[1] for a, b in tails)} / {len(tails)}" if tails else "–",
        })  # fmt: skip
    return out


def run_table(
    rows: list[dict[str, Any]], env_id: str, reference: str = REFERENCE_AGENT
) -> list[dict[str, Any]]:
    """Per learned agent and shape, each run (seed, in order) on the clean seen starts: its median SEA,
    that over the reference's median SEA on the same shape, its success rate, and its training seconds
    (each list ``a / b / ...``, one entry per seed) -- the numbers prose about single runs quotes."""
    clean = [r for r in rows if r["env_id"] == env_id and r["condition"] == "clean" and r["split"] == "seen"]
    ref_sea = _median_sea_by_shape(r for r in clean if r["agent"] == reference)
    runs: dict[tuple[str, str], dict[int, list[dict[str, Any]]]] = defaultdict(lambda: defaultdict(list))
    for r in clean:
        if r["kind"] != "ds":
            runs[(r["agent"], r["shape"])][int(r["seed"])].append(r)
    out = []
    for (agent, shape), by_seed in sorted(runs.items()):
        seeds = sorted(by_seed)
        sea = [_median([e["sea"] for e in by_seed[s]]) for s in seeds]
        ref = ref_sea.get(shape, math.nan)
        has_ref = math.isfinite(ref) and ref > 0
        out.append({
            "agent": agent, "shape": shape, "seeds": " / ".join(map(str, seeds)),
            "sea_runs": " / ".join(map(_value, sea)),
            "ratio_runs": " / ".join(f"{v / ref:.2f}" if has_ref else "–" for v in sea),
            "success_runs": " / ".join(f"{_mean([e['success'] for e in by_seed[s]]):.2g}" for s in seeds),
            "train_runs": " / ".join(_value(_num(by_seed[s][0]["train_seconds"])) for s in seeds),
        })  # fmt: skip
    return out


def robustness_table(rows: list[dict[str, Any]], env_id: str, shapes: set | None) -> list[dict[str, Any]]:
    """Per agent and perturbation condition: success and stall rates, median SEA and final distance."""
    out = []
    conditions = {r["condition"] for r in rows if r["condition"] not in ("clean", "offset")}
    for cond in sorted(conditions):
        for t in agent_table(rows, env_id, cond, shapes):
            rs = [
                r for r in rows
                if r["env_id"] == env_id and r["condition"] == cond and r["agent"] == t["agent"]
                and (shapes is None or r["shape"] in shapes)
            ]  # fmt: skip
            out.append({**t, "condition": cond, "sea": _median([r["sea"] for r in rs])})
    return sorted(out, key=lambda t: (t["kind"] != "ds", t["agent"], t["condition"]))


def _shapes_by_agent(rows: list[dict[str, Any]]) -> tuple[dict[str, set[str]], dict[str, str]]:
    by_agent: dict[str, set[str]] = defaultdict(set)
    kinds: dict[str, str] = {}
    for r in rows:
        by_agent[r["agent"]].add(r["shape"])
        kinds[r["agent"]] = str(r.get("kind", ""))
    return by_agent, kinds


def comparison_shapes(rows: list[dict[str, Any]]) -> set[str]:
    """The shapes every agent in ``rows`` ran (so a table compares agents on the same shapes), leaving
    out the agents still in progress (:func:`in_progress`): their grid is committed as it finishes, and
    one unfinished agent must not shrink every other agent's comparison to its few shapes."""
    by_agent, kinds = _shapes_by_agent(rows)
    unfinished = _unfinished(by_agent, kinds)
    complete = [shapes for agent, shapes in by_agent.items() if agent not in unfinished]
    return set.intersection(*complete) if complete else set()


def in_progress(rows: list[dict[str, Any]]) -> dict[str, int]:
    """Agents whose shapes are a strict subset of another agent's of the same kind (a learned agent
    whose runs have not all finished), with the number of shapes they have."""
    by_agent, kinds = _shapes_by_agent(rows)
    return {agent: len(by_agent[agent]) for agent in _unfinished(by_agent, kinds)}


def _unfinished(by_agent: dict[str, set[str]], kinds: dict[str, str]) -> list[str]:
    return [
        agent for agent, shapes in by_agent.items()
        if any(shapes < other for b, other in by_agent.items() if kinds[b] == kinds[agent])
    ]  # fmt: skip


def update_table(rows: list[dict[str, Any]], env_id: str) -> list[dict[str, Any]]:
    """Per agent, what the new-demonstration track's hand-overs cost (rows with ``update_seconds``):
    the means, how many hand-overs (one per run and demonstration: the episodes scored against one
    demonstration share it), the median and largest wall time and the environment samples, each
    hand-over counted once."""
    by: dict[str, dict[tuple[Any, ...], dict[str, Any]]] = defaultdict(dict)
    for r in rows:
        if r["env_id"] != env_id or not isinstance(r.get("update_seconds"), (int, float)):
            continue
        by[r["agent"]][(r["shape"], r["seed"], r["demo"])] = r
    out = []
    for agent, handovers in sorted(by.items()):
        seconds = [float(h["update_seconds"]) for h in handovers.values()]
        out.append({
            "agent": agent,
            "means": ", ".join(sorted({str(h.get("update_means")) for h in handovers.values()})),
            "handovers": len(handovers),
            "update_seconds": float(np.median(seconds)),
            "update_seconds_max": float(np.max(seconds)),
            "update_env_samples": int(sum(int(h.get("update_env_samples") or 0) for h in handovers.values())),
        })  # fmt: skip
    return out
