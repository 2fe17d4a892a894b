"""Bench figures: the paths each agent drew, PPO learning curves, and bars per agent."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rds_gym.bench.tables import REFERENCE_AGENT, agent_table, aligned_curves, comparison_shapes  # noqa: E402
from rds_gym.envs import is_lasa  # noqa: E402
from rds_gym.plotting import save  # noqa: E402
from rds_gym.protocol import TEST_SHAPES, bootstrap_ci  # noqa: E402

__all__ = [
    "paths_figure",
    "learning_curves",
    "headline",
    "bars",
    "profiles_figure",
    "write_all",
    "steps_label",
]


def steps_label(steps: float, _pos: object = None) -> str:
    """A step count as a short tick label (0, 50k, 1.2M): raw counts overlap at 50 k ticks."""
    for scale, suffix in ((1e6, "M"), (1e3, "k")):
        if abs(steps) >= scale:
            return f"{steps / scale:.4g}{suffix}"
    return f"{steps:.4g}"


def _steps_axis(*axes: Any) -> None:
    from matplotlib.ticker import FuncFormatter

    for ax in axes:
        ax.xaxis.set_major_formatter(FuncFormatter(steps_label))


def paths_figure(records: list[dict[str, Any]], shape: str, path: Path, seed: int = 0) -> Path | None:
    """One panel per agent: its clean-start paths (seen solid, held-out dashed) over the demonstrations."""
    from rds_gym.data import lasa

    recs = [
        r for r in records
        if r.get("status") == "ok" and r["job"]["shape"] == shape and is_lasa(r["job"]["env_id"])
        and r["job"]["seed"] == seed
    ]  # fmt: skip
    if not recs:
        return None
    demos = lasa.load(shape).demos
    n = len(recs)
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.2 * rows), squeeze=False)
    for ax, rec in zip(axes.flat, recs, strict=False):
        for d in demos:
            ax.plot(d.pos[:, 0], d.pos[:, 1], color="0.7", lw=1.0, ls=":")
        for ep in rec["episodes"]:
            if ep["condition"] != "clean":
                continue
            p = np.asarray(ep["path"])
            seen = ep["split"] == "seen"
            ax.plot(
                p[:, 0], p[:, 1], color="tab:blue" if seen else "tab:red", lw=1.2, ls="-" if seen else "--"
            )
        ok = np.mean([ep["success"] for ep in rec["episodes"] if ep["condition"] == "clean"])
        ax.set_title(f"{rec['job']['agent']} (success {ok:.0%})", fontsize=9)
        ax.plot(0, 0, "k*", ms=8)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(
        f"{shape}: seen starts (blue), held-out starts (red dashed), demonstrations (grey)", fontsize=10
    )
    return save(fig, path)


def learning_curves(curves: list[dict[str, Any]], path: Path) -> Path | None:
    """Every learned run's evaluation SEA and success against environment steps, one line per run and
    one row of panels per environment (their SEAs are in different units: mm² against rad²). ``None``
    when no run has a curve (two evaluations or more): a run that learns nothing from the environment
    (behaviour cloning) has a single point at 0 samples, which is no curve."""
    runs_points: dict[tuple[str, str, str, int], int] = defaultdict(int)
    for c in curves:
        runs_points[(c.get("env_id", ""), c["agent"], str(c.get("shape")), int(c.get("seed", 0)))] += 1
    if not curves or max(runs_points.values()) < 2:
        return None
    env_ids = sorted({c["env_id"] for c in curves})
    fig, axes = plt.subplots(len(env_ids), 2, figsize=(11, 4 * len(env_ids)), squeeze=False)
    colors: dict[str, Any] = {}
    for (a1, a2), env_id in zip(axes, env_ids, strict=True):
        runs: dict[tuple[str, str, int], list[dict[str, Any]]] = defaultdict(list)
        for c in curves:
            if c["env_id"] == env_id:
                runs[(c["agent"], c["shape"], c["seed"])].append(c)
        for (agent, *_), pts in sorted(runs.items()):
            pts = sorted(pts, key=lambda c: c["env_steps"])
            color = colors.setdefault(agent, f"C{len(colors) % 10}")
            x = [c["env_steps"] for c in pts]
            a1.plot(x, [c["sea"] for c in pts], color=color, lw=0.8, alpha=0.7)
            a2.plot(x, [c["success"] for c in pts], color=color, lw=0.8, alpha=0.7)
        for agent in sorted({k[0] for k in runs}):
            a1.plot([], [], color=colors[agent], label=agent)
        a1.set_yscale("log")
        a1.set_title(env_id, fontsize=9)
        a1.set_ylabel("evaluation SEA (training starts)")
        a2.set_ylabel("evaluation success rate")
        a2.set_ylim(-0.05, 1.05)
        for ax in (a1, a2):
            ax.set_xlabel("environment steps")
        _steps_axis(a1, a2)
        a1.legend(fontsize=7)
    fig.suptitle("Learning curves of every learned run (evaluation on the training starts)")
    fig.tight_layout()
    return save(fig, path)


def _band(values: list[float], strata: list[str]) -> tuple[float, float, float]:
    return bootstrap_ci([[v] for v in values], np.median, strata, n=500)


def _finish_pair(a1: Any, a2: Any, sea_label: str, rate_label: str, rate_lim: tuple[float, float],
                 xlabel: str) -> None:  # fmt: skip
    """The two-panel layout of the headline and offsets figures: SEA (log) left, a rate right, the
    legend of the left panel at the figure's right edge."""
    a1.set_yscale("log")
    a1.set_ylabel(sea_label)
    a2.set_ylabel(rate_label)
    a2.set_ylim(*rate_lim)
    for ax in (a1, a2):
        ax.set_xlabel(xlabel)
    a1.figure.legend(*a1.get_legend_handles_labels(), loc="center right", fontsize=7)


def headline(
    rows: list[dict[str, Any]], curves: list[dict[str, Any]], env_id: str, path: Path
) -> Path | None:
    """SEA and success against environment samples on the test shapes: each learned agent's median
    over its runs with a bootstrap 95 % band, each DS agent a horizontal line (0 samples)."""
    shapes = {r["shape"] for r in rows if r["env_id"] == env_id} & set(TEST_SHAPES)
    shapes = shapes or {r["shape"] for r in rows if r["env_id"] == env_id}
    clean = [
        r for r in rows
        if r["env_id"] == env_id and r["condition"] == "clean" and r["split"] == "seen"
        and r["shape"] in shapes
    ]  # fmt: skip
    if not clean:
        return None
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(15, 4.5))
    ds = sorted({r["agent"] for r in clean if r["kind"] == "ds"})
    styles = ["-", "--", ":", "-."]
    for i, agent in enumerate(ds):
        rs = [r for r in clean if r["agent"] == agent]
        sea = np.nanmedian([r["sea"] if r["sea"] is not None else np.nan for r in rs])
        ok = np.mean([bool(r["success"]) for r in rs])
        kw = {"color": "0.2" if agent == REFERENCE_AGENT else "0.6", "ls": styles[i % 4], "lw": 1.2}
        a1.axhline(sea, **kw, label=f"{agent} (0 samples)")
        a2.axhline(ok, **kw)
    cs = [c for c in curves if c["env_id"] == env_id and c["shape"] in shapes]
    for j, agent in enumerate(sorted({c["agent"] for c in cs})):
        for ax, key in ((a1, "sea"), (a2, "success")):
            grid, runs = aligned_curves(cs, agent, key)
            keys = list(runs)
            bands = [_band([runs[r][i] for r in keys], [r[0] for r in keys]) for i in range(len(grid))]
            est, lo, hi = (np.array(v) for v in zip(*bands, strict=True))
            color = f"C{j}"
            if len(grid) and float(np.max(grid)) == 0.0:
                # a learned agent that costs no env sample (behaviour cloning): a coloured line, as the
                # DS agents, with its interval as a band across the axis
                label = f"{agent} (0 samples, {len(keys)} runs)" if key == "sea" else None
                ax.axhline(est[0], color=color, lw=1.8, label=label)
                ax.axhspan(lo[0], hi[0], color=color, alpha=0.15)
                continue
            label = f"{agent} ({len(keys)} runs)" if key == "sea" else None
            ax.plot(grid, est, color=color, lw=1.6, label=label)
            ax.fill_between(grid, lo, hi, color=color, alpha=0.2)
    if not any(float(c["env_steps"]) > 0 for c in cs):
        for ax in (a1, a2):
            ax.set_xlim(0, 1)  # no learning curve yet: lines only
    _finish_pair(a1, a2, "SEA, seen starts (median over runs)", "success, seen starts", (-0.05, 1.05),
                 "environment samples")  # fmt: skip
    _steps_axis(a1, a2)
    names = ", ".join(sorted(shapes))
    fig.suptitle(f"{env_id} ({names}): learned agents (median, 95 % band) against the DS agents (lines)")
    fig.tight_layout(rect=(0, 0, 0.86, 1))
    return save(fig, path)


def bars(rows: list[dict[str, Any]], env_id: str, path: Path) -> Path | None:
    """Bars per agent on the shapes every agent ran: SEA (seen / held-out), success, samples, time."""
    common = comparison_shapes([r for r in rows if r["env_id"] == env_id])
    table = agent_table(rows, env_id, "clean", common or None, intervals=False)
    if not table:
        return None
    names = [t["agent"] for t in table]
    x = np.arange(len(names))
    fig, axes = plt.subplots(1, 4, figsize=(16, 4))
    axes[0].bar(x - 0.2, [t["sea_seen"] for t in table], 0.4, label="seen")
    axes[0].bar(x + 0.2, [t["sea_held_out"] for t in table], 0.4, label="held-out")
    axes[0].set_yscale("log")
    axes[0].set_ylabel("median SEA")
    axes[0].legend(fontsize=8)
    axes[1].bar(x - 0.2, [t["success"] for t in table], 0.4, label="goal tolerance")
    axes[1].bar(x + 0.2, [t["success_loose"] for t in table], 0.4, label="5× tolerance")
    axes[1].set_ylabel("success rate")
    axes[1].set_ylim(0, 1.05)
    axes[1].legend(fontsize=8)
    axes[2].bar(x, [max(t["env_samples"], 1) for t in table])
    axes[2].set_yscale("log")
    axes[2].set_ylabel("training env samples (1 = none)")
    axes[3].bar(x, [max(t["train_seconds"], 1e-3) for t in table])
    axes[3].set_yscale("log")
    axes[3].set_ylabel("training wall-clock [s]")
    for ax in axes:
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=45, ha="right", fontsize=8)
    names_ = ", ".join(sorted(map(str, common))) if common else "all shapes"
    fig.suptitle(f"{env_id}, clean starts, on the shapes every agent ran ({names_})")
    fig.tight_layout()
    return save(fig, path)


def offsets_figure(rows: list[dict[str, Any]], env_id: str, path: Path) -> Path | None:
    """Generalisation: SEA and stall rate against the start offset (0-20 mm around the seen starts),
    per agent: medians / rates with their bootstrap 95 % intervals (``tables.offset_table``)."""
    from rds_gym.bench.tables import offset_table

    table = offset_table(rows, env_id)
    if not table:
        return None
    agents = list(dict.fromkeys(t["agent"] for t in table))
    kinds = {r["agent"]: r["kind"] for r in rows if r["env_id"] == env_id}
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(14, 4.8))
    markers = "osD^v<>ph*X"
    palette = plt.get_cmap("tab20")  # more agents than tab10 has colours
    for i, agent in enumerate(agents):
        ts = sorted((t for t in table if t["agent"] == agent), key=lambda t: t["offset_mm"])
        x = np.array([t["offset_mm"] for t in ts]) + 0.12 * (i - len(agents) / 2)  # dodge the error bars
        learned = kinds.get(agent) != "ds"
        kw = {"marker": markers[i % len(markers)], "ms": 4, "lw": 2.0 if learned else 1.0, "capsize": 2,
              "ls": "-" if learned else "--", "color": palette(i % 20), "label": agent}  # fmt: skip
        for ax, key in ((a1, "sea_ci"), (a2, "stall_rate_ci")):
            est, lo, hi = (np.array([t[key][j] for t in ts], dtype=float) for j in range(3))
            ax.errorbar(x, est, yerr=[est - lo, hi - est], **kw)
    _finish_pair(a1, a2, "SEA [mm²], median over episodes", "stall rate", (-0.02, 1.0),
                 "start offset from a seen demonstration's start [mm]")  # fmt: skip
    shapes = ", ".join(
        sorted({r["shape"] for r in rows if r["env_id"] == env_id and r["condition"] == "offset"})
    )
    fig.suptitle(f"{env_id} ({shapes}): start offsets, 20 seeded draws each (learned agents solid)")
    fig.tight_layout(rect=(0, 0, 0.85, 1))
    return save(fig, path)


def profiles_figure(rows: list[dict[str, Any]], env_id: str, path: Path) -> Path | None:
    """Performance profiles (rliable): per split, the fraction of an agent's episodes whose normalised
    score exceeds each threshold, with its 95 % stratified-bootstrap band; one colour and marker per
    agent, the reference agents dashed. ``None`` without the floor and the ceiling."""
    from rds_gym.agents.references import REFERENCE_AGENTS
    from rds_gym.bench import aggregate

    env_rows = [r for r in rows if r["env_id"] == env_id]
    per_split = {s: aggregate.score_matrices(env_rows, env_id, s) for s in aggregate.SPLITS}
    per_split = {s: m for s, m in per_split.items() if m}
    if not per_split:
        return None
    taus = np.linspace(-0.5, 1.1, 65)
    agents = sorted({a for m in per_split.values() for a in m})
    colours = plt.get_cmap("tab20")(np.linspace(0, 1, max(len(agents), 2)))
    markers = "osD^v<>pPXh*"
    fig, axes = plt.subplots(
        1, len(per_split), figsize=(5.2 * len(per_split), 4.2), sharey=True, squeeze=False
    )
    for ax, (split, matrices) in zip(axes[0], per_split.items(), strict=True):
        profiles, bands = aggregate.performance_profiles(matrices, taus)
        for i, agent in enumerate(agents):
            if agent not in profiles:
                continue
            ls = "--" if agent in REFERENCE_AGENTS else "-"
            ax.plot(taus, profiles[agent], ls, color=colours[i], marker=markers[i % len(markers)],
                    markevery=8, ms=4, lw=1.4, label=agent)  # fmt: skip
            ax.fill_between(taus, bands[agent][0], bands[agent][1], color=colours[i], alpha=0.15, lw=0)
        ax.set_title(f"{split} starts ({next(iter(matrices.values())).shape[1]} shapes)")
        ax.set_xlabel("normalised score τ (0 = base system, 1 = tracker)")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("fraction of episodes with score > τ")
    axes[0][-1].legend(fontsize=7, loc="lower left", ncol=2)
    fig.suptitle(f"{env_id}: performance profiles (higher is better)")
    return save(fig, path)


def write_all(
    records: list[dict[str, Any]],
    rows: list[dict[str, Any]],
    out: Path,
    curves: list[dict[str, Any]] | None = None,
) -> list[Path]:
    """Every figure of the bench into ``out``: paths on the test shapes, the headline (SEA and success
    against samples), learning curves, bars, SEA and stall rate against the start offset."""
    from rds_gym.bench.tables import curve_rows

    curves = curve_rows(records) if curves is None else curves
    written: list[Path | None] = []
    shapes = sorted({
        r["job"]["shape"] for r in records if r.get("status") == "ok" and is_lasa(r["job"]["env_id"])
    })  # fmt: skip
    for shape in [s for s in TEST_SHAPES if s in shapes] or shapes[:4]:
        written.append(paths_figure(records, shape, out / f"paths_{shape}.png"))
    written.append(learning_curves(curves, out / "learning_curves.png"))
    for env_id in sorted({r["env_id"] for r in rows}):
        name = env_id.split("/")[-1]
        written.append(headline(rows, curves, env_id, out / f"headline_{name}.png"))
        written.append(bars(rows, env_id, out / f"bars_{name}.png"))
        written.append(offsets_figure(rows, env_id, out / f"offsets_{name}.png"))
        written.append(profiles_figure(rows, env_id, out / f"profiles_{name}.png"))
    return [p for p in written if p is not None]
