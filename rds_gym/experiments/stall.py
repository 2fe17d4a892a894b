"""RDS's failure mode, measured: how often each DS agent stalls away from the goal under start offsets.

The paper's RDS can wait in a spurious equilibrium of ``f + u`` (``u = -f`` there) until its clock
switches ``u`` off at ``t_f`` (paper Sec. V-D). This experiment counts those stalls for every DS agent
in pure rollouts (:func:`rds_gym.generators.integrate.rollout`, no physics), from the bench's offset
starts (:func:`rds_gym.protocol.offset_starts`: 0, 2, 5, 10, 20 mm around each of the 3 training
starts, 20 seeded directions per non-zero offset, the very draws the bench uses), on the bench's test
shapes (or any given), and scores each reproduction against the demonstration it starts from.

Protocol (fixed before the numbers were looked at)
    Training data and references as Table I (:func:`rds_gym.experiments.accuracy.training_demos` and
    ``reference_demos``: the first 3 demonstrations, 100 samples, the last 10 dropped for training), every
    method with its catalogue defaults. SEDS+RDS and SEDS+RDS-switch share one SEDS fit per shape (the
    catalogue's settings; the same fit each would make for itself). RK4 at ``dt = 0.01 s`` (a start RK4
    refuses as unstable for the agent's field is reported as refused, :data:`MAX_REFUSED`) for
    ``off_time + the longest reference + 5 s`` (every agent's motion is over by then: the clock is off and
    the base converges). Per reproduction: **stalled** (:func:`rds_gym.metrics.stalls`, the bench's
    definition: over some 1 s window lying wholly farther than 5 × the environments' 1 mm goal tolerance
    from the goal, the motion moves less than 5 % of the reference's mean path speed × 1 s), the total
    time stalled (the time covered by stalled windows), the SEA against the reference (paper's: the path
    re-sampled along its arc length), the time to the goal (first arrival within 1 mm; the horizon if
    never) and the final distance. Intervals: percentile bootstrap 95 % (2000 resamples) over the
    reproductions, stratified by shape (:func:`rds_gym.protocol.bootstrap_ci`).
"""

from __future__ import annotations

import re
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import catalogue, metrics
from rds_gym.experiments import accuracy
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.experiments.parallel import parallel_map, wall_time
from rds_gym.generators.integrate import DivergenceError, Rollout, rollout
from rds_gym.generators.rds import RDS
from rds_gym.generators.stall_switch import StallSwitchRDS

__all__ = ["COMMAND", "AGENTS", "GOAL_TOLERANCE_MM", "DT", "run", "shape_rows", "build_agents"]

COMMAND = "rds-gym reproduce stall"

AGENTS: tuple[str, ...] = (
    "Linear+RDS",
    "SEDS+RDS",
    "Linear+LMDS",
    "DMP",
    "Linear+RDS-gated",
    "Linear+RDS-switch",
    "SEDS+RDS-switch",
)
"""Every DS agent of the comparison that can stall (SEDS and the CLF-DM rows have no reshaping input)."""

GOAL_TOLERANCE_MM = 1.0
"""The environments' goal tolerance (``rds_gym/LasaDraw-v0``): arrival, and 5 × it the stall radius."""

DT = 0.01
"""Integration step (s), as Table I's rollouts."""

MAX_REFUSED = 20
"""Starts per agent and shape that RK4 may refuse (:class:`~rds_gym.generators.integrate.StepSizeError`:
or a :class:`~rds_gym.generators.integrate.DivergenceError`: the local rate of the agent's field makes the
step unstable -- seen for Linear+RDS-gated on GShape and Sshape, about 270 /s, where halving the step down
to 1.25 ms did not help either). A refused start is reported as such, not scored; beyond this many, all
of the agent's starts on the shape are."""

EXTRA_SECONDS = 5.0
"""Rollout horizon beyond ``off_time`` + the longest reference."""

SEDS_SHARED = ("SEDS+RDS", "SEDS+RDS-switch")


def _default_shapes() -> tuple[str, ...]:
    from rds_gym.protocol import TEST_SHAPES

    return TEST_SHAPES


def build_agents(shape: str, agents: Sequence[str] = AGENTS) -> dict[str, Any]:
    """Every agent of ``agents`` fitted on ``shape``'s Table I training demonstrations (one SEDS shared)."""
    train = accuracy.training_demos(shape)
    fitted: dict[str, Any] = {}
    seds = None
    for name in agents:
        if name in SEDS_SHARED:
            if seds is None:
                seds = accuracy.fit_seds(shape, train)
            params = catalogue.get_method(name).params(train)
            params.pop("seds")
            cls = StallSwitchRDS if name.endswith("-switch") else RDS
            fitted[name] = cls(seds, **params).fit(train)
        else:
            fitted[name] = catalogue.fit_method(name, train)
    return fitted


def _starts(shape: str, demos: Sequence[Any], offsets: Sequence[float], draws: int) -> list[dict]:
    from rds_gym.protocol import offset_starts

    starts = []
    for i, demo in enumerate(demos):
        for off in offsets:
            for k, delta in enumerate(offset_starts(shape, i, off, draws)):
                starts.append({"demo": i, "offset_mm": float(off), "draw": k, "x0": demo.pos[0] + delta})
    return starts


def shape_rows(
    shape: str,
    agents: Sequence[str] = AGENTS,
    offsets: Sequence[float] | None = None,
    draws: int | None = None,
    dt: float = DT,
) -> list[dict]:
    """One row per (agent, start) on ``shape``: stalled, time stalled, SEA, time to goal, final distance."""
    from rds_gym.protocol import N_DRAWS, OFFSETS_MM

    offsets = OFFSETS_MM if offsets is None else tuple(offsets)
    draws = N_DRAWS if draws is None else int(draws)
    refs = accuracy.reference_demos(shape)
    starts = _starts(shape, refs, offsets, draws)
    x0 = np.stack([s["x0"] for s in starts])
    ref_speed = [metrics.path_speed(r) for r in refs]
    rows = []
    for name, gen in build_agents(shape, agents).items():
        duration = float(gen.off_time) + max(r.duration for r in refs) + EXTRA_SECONDS
        roll, kept = _integrate(gen, x0, dt, duration)
        goal = np.asarray(gen.goal, dtype=float)
        for i in sorted(set(range(len(starts))) - set(kept.tolist())):
            rows.append({**_refused_row(name, shape, starts[i])})
        for j, i in enumerate(kept):
            assert roll is not None
            start = starts[i]
            ref = refs[start["demo"]]
            path = roll.x[j]
            found = metrics.stalls(roll.t, path, goal, ref_speed[start["demo"]], GOAL_TOLERANCE_MM)
            k = int(roll.arrival_index[j])
            rows.append(
                {
                    "agent": name,
                    "shape": shape,
                    "demo": start["demo"],
                    "offset_mm": start["offset_mm"],
                    "draw": start["draw"],
                    "stalled": bool(found),
                    "stall_s": float(sum(b - a for a, b, _ in found)),
                    "stall_x_mm": float(found[0][2][0]) if found else float("nan"),
                    "stall_y_mm": float(found[0][2][1]) if found else float("nan"),
                    "sea_mm2": metrics.swept_error_area(path, ref.pos, resample="path"),
                    "time_to_goal_s": float(roll.t[k]) if k >= 0 else float(roll.t[-1]),
                    "arrived": k >= 0,
                    "final_distance_mm": float(np.linalg.norm(path[-1] - goal)),
                    "refused": False,
                }
            )
    return rows


def _refused_row(name: str, shape: str, start: dict) -> dict:
    nan = float("nan")
    return {
        "agent": name,
        "shape": shape,
        "demo": start["demo"],
        "offset_mm": start["offset_mm"],
        "draw": start["draw"],
        "stalled": nan,
        "stall_s": nan,
        "stall_x_mm": nan,
        "stall_y_mm": nan,
        "sea_mm2": nan,
        "time_to_goal_s": nan,
        "arrived": nan,
        "final_distance_mm": nan,
        "refused": True,
    }


def _integrate(gen: Any, x0: np.ndarray, dt: float, duration: float) -> tuple[Rollout | None, np.ndarray]:
    """:func:`rollout` of the batch ``x0`` at ``dt``; a start whose trajectory RK4 refuses
    (:class:`~rds_gym.generators.integrate.StepSizeError` names it) is left out and the rest integrated
    again (at most :data:`MAX_REFUSED` times, then every start counts as refused: ``(None, [])``).
    Returns the rollout of the kept starts and their indices."""
    keep = np.arange(x0.shape[0])
    for _ in range(MAX_REFUSED + 1):
        try:
            roll = rollout(gen, x0[keep], dt=dt, duration=duration, tol=1e-3, arrival_tol=GOAL_TOLERANCE_MM)
        except DivergenceError as exc:
            found = re.search(r"for trajectory (\d+)", str(exc))
            if found is None or keep.size == 1:
                raise
            keep = np.delete(keep, int(found.group(1)))
            continue
        return roll, keep
    return None, np.arange(0)  # more than MAX_REFUSED refused: the agent's batch is reported as refused


def _job(args: tuple[str, tuple[str, ...], tuple[float, ...] | None, int | None]) -> list[dict]:
    shape, agents, offsets, draws = args
    return shape_rows(shape, agents, offsets, draws)


def _ci(rows: list[dict], key: str, statistic: Any = np.mean) -> tuple[float, float, float]:
    from rds_gym.protocol import bootstrap_ci

    shapes = sorted({r["shape"] for r in rows})
    runs = [[float(r[key]) for r in rows if r["shape"] == s] for s in shapes]
    return bootstrap_ci(runs, statistic, strata=shapes)


def _fmt(ci: tuple[float, float, float], scale: float = 1.0, digits: int = 0, unit: str = "") -> str:
    est, lo, hi = (scale * v for v in ci)
    return f"{est:.{digits}f}{unit} [{lo:.{digits}f}, {hi:.{digits}f}]"


def summarise(rows: list[dict], agents: Sequence[str], offsets: Sequence[float]) -> list[dict]:
    """Per agent and offset (all shapes pooled, stratified): stall rate, median SEA, mean time to goal."""
    out = []
    for name in agents:
        for off in offsets:
            sel = [r for r in rows if r["agent"] == name and r["offset_mm"] == off and not r["refused"]]
            if not sel:
                continue
            out.append(
                {
                    "agent": name,
                    "offset_mm": off,
                    "n": len(sel),
                    "stall_rate": _ci(sel, "stalled"),
                    "sea_median": _ci(sel, "sea_mm2", np.median),
                    "time_to_goal_mean": _ci(sel, "time_to_goal_s"),
                    "stall_s_mean": _ci(sel, "stall_s"),
                }
            )
    return out


def run(
    out: Path,
    figures: bool = True,
    shapes: Sequence[str] | None = None,
    agents: Sequence[str] = AGENTS,
    offsets: Sequence[float] | None = None,
    draws: int | None = None,
    workers: int | None = None,
) -> list[dict]:
    """Measure every agent's stalls on ``shapes`` (default the bench's test shapes); write
    ``stall.csv`` (one row per reproduction), ``stall.md`` and ``stall.png`` into ``out``."""
    from rds_gym.protocol import OFFSETS_MM

    t0 = time.perf_counter()
    shapes = _default_shapes() if shapes is None else tuple(shapes)
    offsets_t = OFFSETS_MM if offsets is None else tuple(float(o) for o in offsets)
    jobs = [(s, tuple(agents), offsets_t, draws) for s in shapes]
    rows = [r for part in parallel_map(_job, jobs, workers=workers, label="stall") for r in part]
    write_csv(rows, out / "stall.csv")
    summary = summarise(rows, agents, offsets_t)
    timing = wall_time(time.perf_counter() - t0, workers)
    write_markdown(_markdown(rows, summary, shapes, agents, offsets_t, timing), out / "stall.md", COMMAND)
    if figures:
        _figure(out / "stall.png", summary, agents, offsets_t)
    return rows


def _markdown(
    rows: list[dict],
    summary: list[dict],
    shapes: Sequence[str],
    agents: Sequence[str],
    offsets: Sequence[float],
    timing: str,
) -> str:
    """``stall.md``; ``timing``: the run's :func:`~rds_gym.experiments.parallel.wall_time`."""
    n_starts = len({(r["shape"], r["demo"], r["offset_mm"], r["draw"]) for r in rows})
    refused: dict[tuple[str, str], int] = {}
    for r in rows:
        if r["refused"]:
            refused[(r["agent"], r["shape"])] = refused.get((r["agent"], r["shape"]), 0) + 1
    note = (
        " RK4 refused the step (StepSizeError: the field's local rate makes dt = 0.01 s unstable) for some "
        "starts, which are left out of every number: "
        + ", ".join(f"{a} on {s}: {n}" for (a, s), n in sorted(refused.items()))
        + "."
        if refused
        else ""
    )
    text = (
        "# Stalls of the DS agents under start offsets\n\n"
        f"Pure rollouts (RK4, dt = {DT:g} s), {n_starts} starts on {', '.join(shapes)}: the bench's offset "
        "starts (0 mm: the training start; otherwise 20 seeded directions per offset around each of the 3 "
        "training starts), scored against the demonstration they start from. **Stalled** (the bench's "
        f"definition): over some {metrics.STALL_SECONDS:g} s window lying wholly farther than "
        f"{metrics.STALL_RADIUS_FACTOR:g} × {GOAL_TOLERANCE_MM:g} mm from the goal, the motion moves less "
        f"than {metrics.STALL_SPEED_FRACTION:g} × the reference's mean path speed × "
        f"{metrics.STALL_SECONDS:g} s "
        "(`rds_gym.metrics.stalled`). Brackets: bootstrap 95 % "
        "intervals over the reproductions, stratified by shape. Protocol: `rds_gym/experiments/stall.py`."
        f"{note}\n\n"
    )
    text += "## Stall rate [%] by start offset (all shapes)\n\n"
    header = ["agent", *(f"{o:g} mm" for o in offsets)]
    table = []
    for name in agents:
        cells = [name]
        for off in offsets:
            row = next((s for s in summary if s["agent"] == name and s["offset_mm"] == off), None)
            cells.append("–" if row is None else _fmt(row["stall_rate"], 100.0))
        table.append(cells)
    text += markdown_table(header, table)
    for key, title, digits in (
        ("time_to_goal_mean", "Mean time to the goal [s] (first arrival within 1 mm)", 2),
        ("sea_median", "Median SEA [mm²]", 0),
    ):
        text += f"\n## {title}\n\n"
        table = []
        for name in agents:
            cells = [name]
            for off in offsets:
                row = next((s for s in summary if s["agent"] == name and s["offset_mm"] == off), None)
                cells.append("–" if row is None else _fmt(row[key], digits=digits))
            table.append(cells)
        text += markdown_table(header, table)
    text += "\n## Stall rate [%] per shape (all offsets)\n\n"
    table = []
    for name in agents:
        cells = [name]
        for shape in shapes:
            sel = [r for r in rows if r["agent"] == name and r["shape"] == shape and not r["refused"]]
            cells.append(f"{100.0 * np.mean([r['stalled'] for r in sel]):.0f}" if sel else "–")
        table.append(cells)
    text += markdown_table(["agent", *shapes], table)
    text += f"\n{len(rows)} reproductions (refused ones included); {timing}.\n"
    return text


def _figure(path: Path, summary: list[dict], agents: Sequence[str], offsets: Sequence[float]) -> None:
    from rds_gym.experiments.plots import plt, save

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    xs = np.arange(len(offsets))
    width = 0.8 / max(1, len(agents))
    for i, name in enumerate(agents):
        for ax, key, scale in ((axes[0], "stall_rate", 100.0), (axes[1], "time_to_goal_mean", 1.0)):
            vals = [next((s[key] for s in summary if s["agent"] == name and s["offset_mm"] == o), None)
                    for o in offsets]  # fmt: skip
            est = np.array([np.nan if v is None else scale * v[0] for v in vals])
            lo = np.array([np.nan if v is None else scale * v[1] for v in vals])
            hi = np.array([np.nan if v is None else scale * v[2] for v in vals])
            ax.bar(xs + (i - (len(agents) - 1) / 2) * width, est, width, yerr=[est - lo, hi - est],
                   capsize=2, label=name)  # fmt: skip
    for ax, title in ((axes[0], "stall rate [%]"), (axes[1], "mean time to the goal [s]")):
        ax.set_xticks(xs, [f"{o:g} mm" for o in offsets])
        ax.set_xlabel("start offset")
        ax.set_title(title)
    axes[0].legend(fontsize=7)
    fig.suptitle("DS agents from offset starts (pure rollouts; bootstrap 95 % intervals)")
    save(fig, path)
