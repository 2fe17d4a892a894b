"""Bench figures: the paths each agent drew, PPO learning curves, and bars per agent."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from rds_gym.bench.summary import agent_table  # noqa: E402
from rds_gym.experiments.plots import save  # noqa: E402

__all__ = ["paths_figure", "learning_curves", "bars", "write_all"]


def paths_figure(records: list[dict[str, Any]], shape: str, path: Path, seed: int = 0) -> Path | None:
    """One panel per agent: its clean-start paths (seen solid, held-out dashed) over the demonstrations."""
    from rds_gym.data import lasa

    recs = [
        r for r in records
        if r.get("status") == "ok" and r["job"]["shape"] == shape and "LasaDraw" in r["job"]["env_id"]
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


def learning_curves(records: list[dict[str, Any]], path: Path) -> Path | None:
    """PPO evaluation SEA and success against environment steps, one line per run."""
    recs = [r for r in records if r.get("status") == "ok" and r["kind"] == "ppo" and r.get("curve")]
    if not recs:
        return None
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
    colors: dict[str, Any] = {}
    for rec in recs:
        curve = rec["curve"]
        steps = [c.get("env_steps", c.get("timesteps")) for c in curve]
        key = rec["job"]["agent"]
        color = colors.setdefault(key, f"C{len(colors)}")
        label = f"{key} {rec['job']['shape']} s{rec['job']['seed']}"
        if "sea" in curve[0]:
            a1.plot(steps, [c["sea"] for c in curve], color=color, lw=1, label=label)
        if "success" in curve[0]:
            a2.plot(steps, [c["success"] for c in curve], color=color, lw=1)
    a1.set_yscale("log")
    a1.set_xlabel("environment steps")
    a1.set_ylabel("evaluation SEA [mm²]")
    a2.set_xlabel("environment steps")
    a2.set_ylabel("evaluation success rate")
    if a1.get_legend_handles_labels()[0]:
        a1.legend(fontsize=6, ncol=2)
    fig.suptitle("PPO learning curves (evaluation on the training starts)")
    return save(fig, path)


def bars(rows: list[dict[str, Any]], env_id: str, path: Path) -> Path | None:
    """Bars per agent on the shapes every agent ran: SEA (seen / held-out), success, samples, time."""
    shapes_by_agent: dict[str, set] = defaultdict(set)
    for r in rows:
        if r["env_id"] == env_id:
            shapes_by_agent[r["agent"]].add(r["shape"])
    common = set.intersection(*shapes_by_agent.values()) if shapes_by_agent else set()
    table = agent_table(rows, env_id, "clean", common or None)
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


def write_all(records: list[dict[str, Any]], rows: list[dict[str, Any]], out: Path) -> list[Path]:
    """Every figure of the bench into ``out``."""
    written: list[Path] = []
    shapes = defaultdict(set)
    for r in records:
        if r.get("status") == "ok" and "LasaDraw" in r["job"]["env_id"]:
            shapes[r["job"]["shape"]].add(r["job"]["agent"])
    ppo_shapes = sorted(s for s, agents in shapes.items() if agents & {"ppo", "bc-ppo", "residual-ppo"})
    for shape in ppo_shapes or sorted(shapes)[:4]:
        p = paths_figure(records, shape, out / f"paths_{shape}.png")
        if p:
            written.append(p)
    p = learning_curves(records, out / "ppo_learning_curves.png")
    if p:
        written.append(p)
    for env_id in sorted({r["env_id"] for r in rows}):
        p = bars(rows, env_id, out / f"bars_{env_id.split('/')[-1]}.png")
        if p:
            written.append(p)
    return written
