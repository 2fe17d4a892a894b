"""Bench figures: the paths each agent drew, learning curves, the headline, bars per agent, the start
offsets and the performance profiles.

Every figure of a run draws each agent in one style (:func:`agent_styles`: its own colour **and** its own
marker, the line style telling its kind: learned solid, DS dashed, reference dotted), with the SEA's
units on its axis (:func:`sea_unit`: mm² on LasaDraw, rad² on JointReshape), legends outside the panels
(constrained layout), and a title made from what the run holds. Agents that train on no environment
sample (the DS methods, the reference agents, behaviour cloning) are drawn in their own panel, never at a
fake position on a log axis of samples.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rds_gym.bench.tables import agent_table, aligned_curves, comparison_shapes  # noqa: E402
from rds_gym.envs import is_lasa  # noqa: E402
from rds_gym.plotting import save  # noqa: E402
from rds_gym.protocol import TEST_SHAPES, bootstrap_ci  # noqa: E402

__all__ = [
    "agent_styles",
    "kinds_of",
    "paths_figure",
    "learning_curves",
    "headline",
    "bars",
    "offsets_figure",
    "profiles_figure",
    "sea_unit",
    "write_all",
    "steps_label",
]

KIND_ORDER = {"reference": 0, "ds": 1, "learned": 2}
"""The order agents are styled and listed in: the floors and the ceiling, the DS methods, the learned."""

LINE_STYLES = {"learned": "-", "ds": "--", "reference": ":"}
"""A kind's line style (its agents' colours and markers are their own)."""

KIND_WORDS = {
    "learned": "learned agents solid",
    "ds": "DS agents dashed",
    "reference": "reference agents dotted",
}

MARKERS = ("o", "s", "D", "^", "v", "<", ">", "p", "P", "X", "h", "*", "d", "8", "H", "x", "+", "1", "2", "3")
"""One marker per agent (filled ones first)."""


def _palette(n: int) -> list[Any]:
    """``n`` distinct colours: tab10, then tab20's light tones, then evenly spaced hues."""
    tab10 = list(plt.get_cmap("tab10").colors)  # type: ignore[attr-defined]
    light = list(plt.get_cmap("tab20").colors)[1::2]  # type: ignore[attr-defined]
    colours = tab10 + light
    if n > len(colours):
        colours += list(plt.get_cmap("turbo")(np.linspace(0.05, 0.95, n - len(colours))))
    return colours[:n]


COLOUR_PRIORITY = {"learned": 0, "ds": 1, "reference": 2}
"""Who gets the strong colours first: the learned agents' curves, then the DS agents, then the
reference agents (each agent keeps a marker of its own whatever its colour)."""


def agent_styles(kinds: dict[str, str]) -> dict[str, dict[str, Any]]:
    """``{agent: {"color", "marker", "ls"}}`` for ``kinds`` (agent → kind): a colour and a marker of
    its own for every agent (handed out in :data:`COLOUR_PRIORITY`, then by name), the line style of
    its kind."""
    agents = sorted(kinds, key=lambda a: (COLOUR_PRIORITY.get(kinds[a], len(COLOUR_PRIORITY)), a))
    colours = _palette(len(agents))
    return {
        a: {"color": colours[i], "marker": MARKERS[i % len(MARKERS)], "ls": LINE_STYLES.get(kinds[a], "-")}
        for i, a in enumerate(agents)
    }


def kinds_of(rows: Iterable[dict[str, Any]]) -> dict[str, str]:
    """Agent → kind of ``rows`` (episode rows): their ``kind``, else the kind the bench computes the
    agent with (:func:`rds_gym.bench.runner.kind_of`)."""
    from rds_gym.bench.runner import kind_of

    return {r["agent"]: r.get("kind") or kind_of(r["agent"]) for r in rows}


def _styles_of(rows: Iterable[dict[str, Any]], styles: dict[str, dict[str, Any]] | None) -> dict[str, dict]:
    return styles if styles is not None else agent_styles(kinds_of(rows))


def sea_unit(env_id: str) -> str:
    """The SEA's unit on ``env_id``: rad² in joint space (JointReshape), mm² on LASA shapes."""
    return "rad²" if "JointReshape" in env_id else "mm²"


def _kinds_words(kinds: Iterable[str]) -> str:
    """ "learned agents solid, DS agents dashed" for the kinds present (in that order)."""
    present = set(kinds)
    return ", ".join(KIND_WORDS[k] for k in ("learned", "ds", "reference") if k in present)


def _count(n: int, noun: str) -> str:
    """``"1 agent"``, ``"3 agents"``."""
    return f"{n} {noun}{'s' * (n != 1)}"


def _where(env_id: str, shapes: Iterable[Any]) -> str:
    """``env_id (Angle, Sshape)``, or ``env_id`` alone for a task without shapes (JointReshape)."""
    names = sorted(str(s) for s in shapes if s not in (None, "-"))
    return f"{env_id} ({', '.join(names)})" if names else env_id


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


def _log_axis(ax: Any, which: str = "y", wide: bool | None = None) -> None:
    """A log axis labelled in plain numbers at 1, 2 and 5 of each decade (each decade only on a span of
    more than 300×), its minor ticks unlabelled (the default's minor labels collide on a short span).
    Called after the data are drawn."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis = ax.yaxis if which == "y" else ax.xaxis
    (ax.set_yscale if which == "y" else ax.set_xscale)("log")
    if wide is None:  # more than 300x between the smallest and the largest value: the decades alone
        lo, hi = axis.get_data_interval()
        wide = bool(lo > 0 and np.isfinite(hi / lo) and hi / lo > 300)
    axis.set_major_locator(LogLocator(base=10, subs=(1.0,) if wide else (1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda v, _pos: f"{v:g}"))
    axis.set_minor_formatter(NullFormatter())


def outside_legend(fig: Any, handles: list[Any], labels: list[str], title: str | None = None) -> None:
    """The figure's one legend, below every panel in as many columns as the width holds (constrained
    layout makes room for it: it covers neither a panel nor the title)."""
    if handles:
        longest = max(len(str(label)) for label in labels)
        ncol = max(1, min(len(labels), int(fig.get_figwidth() / (0.6 + 0.065 * longest))))
        fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=7, title=title,
                   title_fontsize=7)  # fmt: skip


def _suptitle(fig: Any, text: str) -> None:
    """The figure's title, each line wrapped to the figure's width."""
    import textwrap

    width = max(40, int(fig.get_figwidth() * 11))
    fig.suptitle("\n".join(textwrap.fill(line, width) for line in text.split("\n")), fontsize=10)


def paths_figure(records: list[dict[str, Any]], shape: str, path: Path, seed: int = 0) -> Path | None:
    """One panel per agent: its clean-start paths (seen solid, held-out dashed) over the demonstrations,
    on the same axes in mm."""
    from matplotlib.lines import Line2D

    from rds_gym.data import lasa

    recs = [
        r for r in records
        if r.get("status") == "ok" and r["job"]["shape"] == shape and is_lasa(r["job"]["env_id"])
        and r["job"]["seed"] == seed
    ]  # fmt: skip
    if not recs:
        return None
    recs.sort(key=lambda r: (KIND_ORDER.get(r["kind"], len(KIND_ORDER)), r["job"]["agent"]))
    demos = lasa.load(shape).demos
    n = len(recs)
    cols = min(n, 4)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(
        rows, cols, figsize=(3.0 * cols + 1.6, 3.0 * rows + 0.6), squeeze=False, sharex=True, sharey=True,
        layout="constrained",
    )  # fmt: skip
    for ax, rec in zip(axes.flat, recs, strict=False):
        for d in demos:
            ax.plot(d.pos[:, 0], d.pos[:, 1], color="0.7", lw=1.0, ls=":")
        for ep in rec["episodes"]:
            if ep["condition"] != "clean" or "path" not in ep:
                continue
            p = np.asarray(ep["path"])
            seen = ep["split"] == "seen"
            ax.plot(
                p[:, 0], p[:, 1], color="tab:blue" if seen else "tab:red", lw=1.2, ls="-" if seen else "--"
            )
        ok = np.mean([ep["success"] for ep in rec["episodes"] if ep["condition"] == "clean"])
        ax.set_title(f"{rec['job']['agent']} ({rec['kind']}; success {ok:.0%})", fontsize=9)
        ax.plot(0, 0, "k*", ms=8)
        ax.set_aspect("equal", adjustable="box")
        ax.tick_params(labelsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("x [mm]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [mm]")
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    for ax in list(axes.flat)[max(n - cols, 0) : (rows - 1) * cols]:  # above an empty slot: its x axis
        ax.tick_params(labelbottom=True)
        ax.set_xlabel("x [mm]")
    key = [
        Line2D([], [], color="tab:blue", lw=1.2, label="seen starts (trained on)"),
        Line2D([], [], color="tab:red", lw=1.2, ls="--", label="held-out starts"),
        Line2D([], [], color="0.7", lw=1.0, ls=":", label="demonstrations"),
        Line2D([], [], color="k", marker="*", ls="", ms=8, label="goal"),
    ]
    outside_legend(fig, key, [str(h.get_label()) for h in key])
    _suptitle(fig, f"{shape}: each agent's paths from the clean starts (seed {seed})")
    return save(fig, path)


def learning_curves(
    curves: list[dict[str, Any]], path: Path, styles: dict[str, dict[str, Any]] | None = None
) -> Path | None:
    """Every learned run's evaluation SEA and success against environment steps, one line per run and
    one row of panels per environment (their SEAs are in different units: mm² against rad²). ``None``
    when no run has a curve (two evaluations or more): a run that learns nothing from the environment
    (behaviour cloning) has a single point at 0 samples, which is no curve."""
    runs_points: dict[tuple[str, str, str, int], int] = defaultdict(int)
    for c in curves:
        runs_points[(c.get("env_id", ""), c["agent"], str(c.get("shape")), int(c.get("seed", 0)))] += 1
    if not curves or max(runs_points.values()) < 2:
        return None
    styles = styles if styles is not None else agent_styles({c["agent"]: "learned" for c in curves})
    env_ids = sorted({c["env_id"] for c in curves})
    fig, axes = plt.subplots(
        len(env_ids), 2, figsize=(12, 4 * len(env_ids)), squeeze=False, layout="constrained"
    )
    shown: dict[str, Any] = {}
    for (a1, a2), env_id in zip(axes, env_ids, strict=True):
        runs: dict[tuple[str, str, int], list[dict[str, Any]]] = defaultdict(list)
        for c in curves:
            if c["env_id"] == env_id:
                runs[(c["agent"], c["shape"], c["seed"])].append(c)
        for (agent, *_), pts in sorted(runs.items()):
            pts = sorted(pts, key=lambda c: c["env_steps"])
            st = styles.get(agent) or agent_styles({agent: "learned"})[agent]
            x = [c["env_steps"] for c in pts]
            kw = {"color": st["color"], "marker": st["marker"], "ms": 3, "markevery": max(1, len(x) // 6),
                  "lw": 0.8, "alpha": 0.7}  # fmt: skip
            a1.plot(x, [c["sea"] for c in pts], **kw)
            a2.plot(x, [c["success"] for c in pts], **kw)
            if agent not in shown:
                (shown[agent],) = a1.plot([], [], color=st["color"], marker=st["marker"], label=agent)
        _log_axis(a1)
        a1.set_title(env_id, fontsize=9)
        a1.set_ylabel(f"evaluation SEA [{sea_unit(env_id)}], training starts")
        a2.set_ylabel("evaluation success rate [fraction]")
        a2.set_ylim(-0.05, 1.05)
        for ax in (a1, a2):
            ax.set_xlabel("environment samples")
        _steps_axis(a1, a2)
    outside_legend(fig, list(shown.values()), list(shown))
    _suptitle(
        fig, "Learning curves of every learned run (one line per run; evaluated on the training starts)"
    )
    return save(fig, path)


def _band(values: list[float], strata: list[str]) -> tuple[float, float, float]:
    return bootstrap_ci([[v] for v in values], np.median, strata, n=500)


def _median_ci(rows: list[dict[str, Any]], key: str) -> tuple[float, float, float]:
    """Median of ``key`` over ``rows`` (episodes) and its bootstrap 95 % interval, the runs resampled
    within each shape (:func:`~rds_gym.bench.protocol.bootstrap_ci`)."""
    runs: dict[tuple[str, int], list[float]] = defaultdict(list)
    for r in rows:
        v = r.get(key)
        runs[(r["shape"], r["seed"])].append(np.nan if v is None else float(v))
    keys = list(runs)
    return bootstrap_ci([runs[k] for k in keys], np.median, [k[0] for k in keys], n=500)


def _mean_ci(rows: list[dict[str, Any]], key: str) -> tuple[float, float, float]:
    runs: dict[tuple[str, int], list[float]] = defaultdict(list)
    for r in rows:
        runs[(r["shape"], r["seed"])].append(float(bool(r.get(key))))
    keys = list(runs)
    return bootstrap_ci([runs[k] for k in keys], np.mean, [k[0] for k in keys], n=500)


def headline(
    rows: list[dict[str, Any]],
    curves: list[dict[str, Any]],
    env_id: str,
    path: Path,
    styles: dict[str, dict[str, Any]] | None = None,
) -> Path | None:
    """SEA and success on the seen starts of the shapes every agent ran: the agents that train on no
    environment sample (DS, reference, behaviour cloning) in their own panel, one marker each (median,
    95 % interval); the learned agents' curves against their environment samples beside it, sharing its
    SEA axis (median over runs, 95 % band)."""
    env_rows = [r for r in rows if r["env_id"] == env_id]
    shapes = comparison_shapes(env_rows) or {r["shape"] for r in env_rows}
    clean = [
        r for r in env_rows if r["condition"] == "clean" and r["split"] == "seen" and r["shape"] in shapes
    ]  # fmt: skip
    if not clean:
        return None
    styles = _styles_of(env_rows, styles)
    kinds = kinds_of(clean)
    cs = [c for c in curves if c["env_id"] == env_id and c["shape"] in shapes]
    learning = sorted(
        {c["agent"] for c in cs if float(c["env_steps"]) > 0},
        key=lambda a: (KIND_ORDER.get(kinds.get(a, ""), 9), a),
    )
    samples = defaultdict(list)
    for r in clean:
        samples[r["agent"]].append(r["env_samples"])
    none = [a for a in sorted(kinds, key=lambda a: (KIND_ORDER.get(kinds[a], 9), a)) if max(samples[a]) == 0]
    # an agent that trained on samples but has no curve: one marker at its samples, beside the curves
    single = [a for a in kinds if a not in none and a not in learning]
    panels = [p for p, used in (("none", bool(none)), ("learned", bool(learning or single))) if used]
    widths = [max(2.2, 0.32 * len(none)) if p == "none" else 7.5 for p in panels]
    fig, axes = plt.subplots(
        2, len(panels), figsize=(sum(widths) + 2.8, 7.2), squeeze=False, sharey="row",
        width_ratios=widths, layout="constrained",
    )  # fmt: skip
    handles: dict[str, Any] = {}
    unit = sea_unit(env_id)
    for col, panel in enumerate(panels):
        a1, a2 = axes[0][col], axes[1][col]
        if panel == "none":
            for i, agent in enumerate(none):
                st = styles[agent]
                rs = [r for r in clean if r["agent"] == agent]
                for ax, (est, lo, hi) in ((a1, _median_ci(rs, "sea")), (a2, _mean_ci(rs, "success"))):
                    h = ax.errorbar([i], [est], yerr=[[est - lo], [hi - est]], color=st["color"],
                                    marker=st["marker"], ms=7, capsize=3, ls="none",
                                    label=f"{agent} ({kinds[agent]})")  # fmt: skip
                    handles.setdefault(agent, h)
            a2.set_xticks(range(len(none)), none, rotation=90, fontsize=7)
            a1.tick_params(axis="x", labelbottom=False)
            for ax in (a1, a2):
                ax.set_xlim(-0.6, len(none) - 0.4)
            a2.set_xlabel("trained on 0 environment samples")
            a1.set_title("agents that train on no environment sample", fontsize=9)
        else:
            for j, agent in enumerate(learning):
                st = styles[agent]
                for ax, key in ((a1, "sea"), (a2, "success")):
                    grid, runs = aligned_curves(cs, agent, key)
                    keys = list(runs)
                    bands = [
                        _band([runs[r][i] for r in keys], [r[0] for r in keys]) for i in range(len(grid))
                    ]
                    mid, low, high = (np.array(v) for v in zip(*bands, strict=True))
                    # markers at staggered points: two agents on one line still show both
                    every = (j % 4, 4)
                    label = f"{agent} ({kinds.get(agent, 'learned')}, {_count(len(keys), 'run')})"
                    (h,) = ax.plot(grid, mid, color=st["color"], ls=st["ls"], marker=st["marker"], ms=5,
                                   markevery=every, lw=1.6, alpha=0.9, zorder=3 + j, label=label)  # fmt: skip
                    ax.fill_between(grid, low, high, color=st["color"], alpha=0.12, lw=0)
                    handles.setdefault(agent, h)
            for agent in single:
                st = styles[agent]
                rs = [r for r in clean if r["agent"] == agent]
                x = float(np.median(samples[agent]))
                for ax, (est, lo, hi) in ((a1, _median_ci(rs, "sea")), (a2, _mean_ci(rs, "success"))):
                    h = ax.errorbar([x], [est], yerr=[[est - lo], [hi - est]], color=st["color"],
                                    marker=st["marker"], ms=7, capsize=3, ls="none",
                                    label=f"{agent} ({kinds[agent]})")  # fmt: skip
                    handles.setdefault(agent, h)
            a2.set_xlabel("environment samples (training)")
            _steps_axis(a1, a2)
            a1.set_title("learned agents against their environment samples", fontsize=9)
        a2.set_ylim(-0.05, 1.05)
        for ax in (a1, a2):
            ax.grid(alpha=0.3)
    _log_axis(axes[0][0])
    axes[0][0].set_ylabel(f"SEA [{unit}], seen starts (median)")
    axes[1][0].set_ylabel("success rate, seen starts [fraction]")
    outside_legend(fig, list(handles.values()), [h.get_label() for h in handles.values()])
    parts = []
    if none:
        parts.append(f"{_count(len(none), 'agent')} trained on no environment sample (median, 95 % interval)")
    if learning or single:
        n = _count(len(learning) + len(single), "learned agent")
        parts.append(f"{n} against samples (median, 95 % band over runs)")
    _suptitle(fig, f"{_where(env_id, shapes)}, seen starts:\n" + ";\n".join(parts))
    return save(fig, path)


def _bar_note(ax: Any, y: float, text: str) -> None:
    """A value a log axis cannot show (0 samples, 0 s) written at the axis' left edge."""
    ax.annotate(text, (0, y), xycoords=("axes fraction", "data"), xytext=(3, 0), textcoords="offset points",
                va="center", fontsize=7, color="0.3")  # fmt: skip


def bars(rows: list[dict[str, Any]], env_id: str, path: Path) -> Path | None:
    """One row per agent on the shapes every agent ran: SEA (seen / held-out), success, training
    environment samples and training time. A log axis has no 0: an agent that trains on no sample (or
    in no measurable time) says so in words at the axis' edge."""
    common = comparison_shapes([r for r in rows if r["env_id"] == env_id])
    table = agent_table(rows, env_id, "clean", common or None, intervals=False)
    if not table:
        return None
    kinds = kinds_of(r for r in rows if r["env_id"] == env_id)
    table.sort(key=lambda t: (KIND_ORDER.get(kinds.get(t["agent"], ""), 9), t["agent"]), reverse=True)
    names = [f"{t['agent']} ({kinds.get(t['agent'], '?')})" for t in table]
    y = np.arange(len(names))
    fig, axes = plt.subplots(
        1, 4, figsize=(16, 1.2 + 0.32 * len(names)), sharey=True, layout="constrained"
    )  # fmt: skip
    unit = sea_unit(env_id)
    axes[0].barh(y + 0.2, [t["sea_seen"] for t in table], 0.4, label="seen starts")
    axes[0].barh(y - 0.2, [t["sea_held_out"] for t in table], 0.4, label="held-out starts")
    _log_axis(axes[0], "x")
    axes[0].set_xlabel(f"median SEA [{unit}] (lower is better)")
    axes[0].legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2)
    axes[1].barh(y + 0.2, [t["success"] for t in table], 0.4, label="goal tolerance")
    axes[1].barh(y - 0.2, [t["success_loose"] for t in table], 0.4, label="5× tolerance")
    axes[1].set_xlabel("success rate [fraction]")
    axes[1].set_xlim(0, 1.05)
    axes[1].legend(fontsize=7, loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2)
    samples = np.array([float(t["env_samples"]) for t in table])
    trained = samples > 0  # a zero on a linear axis from 0 is a zero: no bar, and the word
    axes[2].barh(y[trained], samples[trained], 0.6, color="tab:gray")
    axes[2].set_xlim(left=0)
    _steps_axis(axes[2])
    if not trained.any():  # no scale to show: every row says 0 in words
        axes[2].set_xticks([])
    for yi in y[~trained]:
        _bar_note(axes[2], float(yi), "0 (none)")
    axes[2].set_xlabel("training environment samples")
    seconds = np.array([float(t["train_seconds"]) for t in table])
    timed = seconds >= 1e-3
    if timed.any():  # seconds span 1 ms to hours: a log axis, and the word where it has no place
        axes[3].barh(y[timed], seconds[timed], 0.6, color="tab:gray")
        _log_axis(axes[3], "x", wide=float(seconds[timed].max() / seconds[timed].min()) > 300)
        axes[3].set_xlim(left=float(seconds[timed].min()) / 3)
    for yi in y[~timed]:
        _bar_note(axes[3], float(yi), "< 1 ms" if seconds[int(yi)] > 0 else "0 s")
    axes[3].set_xlabel("training wall-clock [s]")
    axes[0].set_yticks(y, names, fontsize=8)
    for ax in axes:
        ax.grid(axis="x", alpha=0.3)
    where = _where(env_id, common) if common else f"{env_id} (all shapes)"
    _suptitle(fig, f"{where}: {_count(len(table), 'agent')}, clean starts, on the shapes every agent ran")
    return save(fig, path)


def offsets_figure(
    rows: list[dict[str, Any]], env_id: str, path: Path, styles: dict[str, dict[str, Any]] | None = None
) -> Path | None:
    """Generalisation: SEA and stall rate against the start offset (0-20 mm around the seen starts),
    per agent: medians / rates with their bootstrap 95 % intervals (``tables.offset_table``)."""
    from rds_gym.bench.tables import offset_table

    table = offset_table(rows, env_id)
    if not table:
        return None
    env_rows = [r for r in rows if r["env_id"] == env_id]
    kinds = kinds_of(env_rows)
    styles = _styles_of(env_rows, styles)
    agents = sorted(
        dict.fromkeys(t["agent"] for t in table), key=lambda a: (KIND_ORDER.get(kinds.get(a, ""), 9), a)
    )
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(15, 5), layout="constrained")
    handles: dict[str, Any] = {}
    for i, agent in enumerate(agents):
        ts = sorted((t for t in table if t["agent"] == agent), key=lambda t: t["offset_mm"])
        x = np.array([t["offset_mm"] for t in ts]) + 0.12 * (i - len(agents) / 2)  # dodge the error bars
        st = styles[agent]
        learned = kinds.get(agent) == "learned"
        kw = {"marker": st["marker"], "ms": 5, "lw": 2.0 if learned else 1.2, "capsize": 2, "ls": st["ls"],
              "color": st["color"], "label": agent, "zorder": 3 + i}  # fmt: skip
        for ax, key in ((a1, "sea_ci"), (a2, "stall_rate_ci")):
            est, lo, hi = (np.array([t[key][j] for t in ts], dtype=float) for j in range(3))
            h = ax.errorbar(x, est, yerr=[est - lo, hi - est], **kw)
            handles.setdefault(agent, h)
    _log_axis(a1)
    a1.set_ylabel(f"SEA [{sea_unit(env_id)}], median over episodes")
    a2.set_ylabel("stall rate [fraction of episodes]")
    a2.set_ylim(-0.02, 1.02)
    for ax in (a1, a2):
        ax.set_xlabel("start offset from a seen demonstration's start [mm]")
        ax.grid(alpha=0.3)
    outside_legend(
        fig, list(handles.values()), list(handles), title=_kinds_words(kinds.get(a, "") for a in agents)
    )
    offsets = [r for r in env_rows if r["condition"] == "offset"]
    shapes = ", ".join(sorted({r["shape"] for r in offsets}))
    draws = 1 + max((int(r.get("draw", 0)) for r in offsets if r.get("offset_mm")), default=0)
    _suptitle(
        fig, f"{env_id} ({shapes}): SEA and stall rate from offset starts, {draws} seeded "
        f"draw{'s' * (draws > 1)} per offset and seen start; {len(agents)} agents",
    )  # fmt: skip
    return save(fig, path)


def profiles_figure(
    rows: list[dict[str, Any]], env_id: str, path: Path, styles: dict[str, dict[str, Any]] | None = None
) -> Path | None:
    """Performance profiles (rliable): per split, the fraction of an agent's episodes whose normalised
    score exceeds each threshold, with its 95 % stratified-bootstrap band; one colour and marker per
    agent, the reference agents dotted. ``None`` without the floor and the ceiling."""
    from rds_gym.bench import aggregate

    env_rows = [r for r in rows if r["env_id"] == env_id]
    per_split = {s: aggregate.score_matrices(env_rows, env_id, s) for s in aggregate.SPLITS}
    per_split = {s: m for s, m in per_split.items() if m}
    if not per_split:
        return None
    kinds = kinds_of(env_rows)
    styles = _styles_of(env_rows, styles)
    taus = np.linspace(-0.5, 1.1, 65)
    agents = sorted(
        {a for m in per_split.values() for a in m}, key=lambda a: (KIND_ORDER.get(kinds.get(a, ""), 9), a)
    )
    fig, axes = plt.subplots(
        1, len(per_split), figsize=(5.2 * len(per_split) + 1.8, 4.4), sharey=True, squeeze=False,
        layout="constrained",
    )  # fmt: skip
    handles: dict[str, Any] = {}
    for ax, (split, matrices) in zip(axes[0], per_split.items(), strict=True):
        profiles, bands = aggregate.performance_profiles(matrices, taus)
        for i, agent in enumerate(agents):
            if agent not in profiles:
                continue
            st = styles.get(agent) or agent_styles({agent: kinds.get(agent, "ds")})[agent]
            (h,) = ax.plot(taus, profiles[agent], ls=st["ls"], color=st["color"], marker=st["marker"],
                           markevery=(i % 8, 8), ms=4, lw=1.4, label=agent, zorder=3 + i)  # fmt: skip
            ax.fill_between(taus, bands[agent][0], bands[agent][1], color=st["color"], alpha=0.12, lw=0)
            handles.setdefault(agent, h)
        ax.set_title(f"{split} starts ({next(iter(matrices.values())).shape[1]} shapes)", fontsize=9)
        ax.set_xlabel("normalised score τ [dimensionless]")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("fraction of episodes with score > τ")
    outside_legend(
        fig, list(handles.values()), list(handles), title=_kinds_words(kinds.get(a, "") for a in handles)
    )
    _suptitle(
        fig, f"{env_id}: performance profiles of {len(handles)} agents (higher is better; an episode's score "
        "τ: 0 = the base system's SEA, 1 = the scripted tracker's, per shape)",
    )  # fmt: skip
    return save(fig, path)


def write_all(
    records: list[dict[str, Any]],
    rows: list[dict[str, Any]],
    out: Path,
    curves: list[dict[str, Any]] | None = None,
) -> list[Path]:
    """Every figure of the bench into ``out``: paths on the test shapes, the headline (SEA and success
    against samples), learning curves, bars, SEA and stall rate against the start offset, the
    performance profiles; every agent in one style throughout (:func:`agent_styles`)."""
    from rds_gym.bench.tables import curve_rows

    curves = curve_rows(records) if curves is None else curves
    styles = agent_styles(kinds_of(rows))
    written: list[Path | None] = []
    shapes = sorted({
        r["job"]["shape"] for r in records if r.get("status") == "ok" and is_lasa(r["job"]["env_id"])
    })  # fmt: skip
    for shape in [s for s in TEST_SHAPES if s in shapes] or shapes[:4]:
        written.append(paths_figure(records, shape, out / f"paths_{shape}.png"))
    written.append(learning_curves(curves, out / "learning_curves.png", styles))
    for env_id in sorted({r["env_id"] for r in rows}):
        name = env_id.split("/")[-1]
        written.append(headline(rows, curves, env_id, out / f"headline_{name}.png", styles))
        written.append(bars(rows, env_id, out / f"bars_{name}.png"))
        written.append(offsets_figure(rows, env_id, out / f"offsets_{name}.png", styles))
        written.append(profiles_figure(rows, env_id, out / f"profiles_{name}.png", styles))
    return [p for p in written if p is not None]
