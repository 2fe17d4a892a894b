"""Summaries of a bench: every episode as CSV, the headline tables as Markdown, and figures."""

from __future__ import annotations

import csv
import io
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym.persistence import atomic_write_bytes

__all__ = ["episode_rows", "agent_table", "write_summary"]

EPISODE_FIELDS = (
    "agent", "kind", "env_id", "shape", "seed", "condition", "split", "demo", "success", "success_loose",
    "final_distance", "time_to_goal", "sea", "sea_floor", "shape_error", "steps", "return",
    "env_samples", "train_seconds",
)  # fmt: skip


def episode_rows(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One flat row per evaluated episode of the successful records."""
    rows = []
    for rec in records:
        if rec.get("status") != "ok":
            continue
        job = rec["job"]
        for ep in rec["episodes"]:
            rows.append({
                "agent": job["agent"], "kind": rec["kind"], "env_id": job["env_id"], "shape": job["shape"],
                "seed": job["seed"], "env_samples": rec["env_samples"], "train_seconds": rec["train_seconds"],
                **{k: ep[k] for k in EPISODE_FIELDS if k in ep},
            })  # fmt: skip
    return rows


def _median(values: list[float]) -> float:
    arr = np.asarray([v for v in values if v == v], dtype=float)
    return float(np.median(arr)) if arr.size else float("nan")


def _mean(values: list[Any]) -> float:
    return float(np.mean(np.asarray(values, dtype=float))) if values else float("nan")


def agent_table(
    rows: list[dict[str, Any]], env_id: str, condition: str = "clean", shapes: set | None = None
) -> list[dict[str, Any]]:
    """Per agent on ``env_id`` under ``condition`` (on ``shapes``, default all): SEA (seen / held-out),
    success, samples, training time."""
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        if r["env_id"] == env_id and r["condition"] == condition and (shapes is None or r["shape"] in shapes):
            groups[r["agent"]].append(r)
    table = []
    for agent, rs in groups.items():
        seen = [r for r in rs if r["split"] == "seen"]
        held = [r for r in rs if r["split"] == "held-out"]
        runs = {(r["shape"], r["seed"]): r for r in rs}
        table.append({
            "agent": agent,
            "kind": rs[0]["kind"],
            "shapes": len({r["shape"] for r in rs}),
            "runs": len(runs),
            "episodes": len(rs),
            "sea_seen": _median([r["sea"] for r in seen]),
            "sea_held_out": _median([r["sea"] for r in held]),
            "shape_error_seen": _median([r["shape_error"] for r in seen]),
            "shape_error_held_out": _median([r["shape_error"] for r in held]),
            "sea_floor": _median([r["sea_floor"] for r in rs]),
            "success": _mean([r["success"] for r in rs]),
            "success_loose": _mean([r["success_loose"] for r in rs]),
            "final_distance": _median([r["final_distance"] for r in rs]),
            "env_samples": _mean([r["env_samples"] for r in runs.values()]),
            "train_seconds": _mean([r["train_seconds"] for r in runs.values()]),
        })  # fmt: skip
    return sorted(table, key=lambda t: (t["kind"] != "ds", t["agent"]))


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        if v != v:
            return "–"
        return f"{v:.3g}" if abs(v) < 1e4 else f"{v:.3e}"
    return str(v)


def _md_table(rows: list[dict[str, Any]], columns: list[tuple[str, str]]) -> str:
    head = "| " + " | ".join(title for _, title in columns) + " |"
    sep = "|" + "|".join("---" for _ in columns) + "|"
    body = ["| " + " | ".join(_fmt(r[key]) for key, _ in columns) + " |" for r in rows]
    return "\n".join([head, sep, *body])


COLUMNS = [
    ("agent", "agent"), ("shapes", "shapes"), ("runs", "runs"),
    ("sea_seen", "SEA seen"), ("sea_held_out", "SEA held-out"),
    ("shape_error_seen", "shape err. seen"), ("shape_error_held_out", "shape err. held-out"),
    ("sea_floor", "SEA floor"), ("success", "success"), ("success_loose", "success (5× tol.)"),
    ("final_distance", "final dist."), ("env_samples", "env samples"), ("train_seconds", "train [s]"),
]  # fmt: skip


def ratio_table(
    rows: list[dict[str, Any]], env_id: str, reference: str = "Linear+RDS"
) -> list[dict[str, Any]]:
    """Per shape PPO trained on: the reference DS agent's median SEA / success against the best PPO."""
    by = defaultdict(list)
    for r in rows:
        if r["env_id"] == env_id and r["condition"] == "clean":
            by[(r["shape"], r["agent"])].append(r)
    shapes = sorted({s for s, a in by if a in ("ppo", "bc-ppo", "residual-ppo")}, key=str)
    out = []
    for shape in shapes:
        ref = by.get((shape, reference))
        ppo = {a: rs for (s, a), rs in by.items() if s == shape and a in ("ppo", "bc-ppo", "residual-ppo")}
        if not ref or not ppo:
            continue
        best = min(ppo, key=lambda a: _median([r["sea"] for r in ppo[a]]))
        ref_sea = _median([r["sea"] for r in ref])
        best_sea = _median([r["sea"] for r in ppo[best]])
        out.append({
            "shape": shape, "best_ppo": best, "ref_sea": ref_sea, "ppo_sea": best_sea,
            "sea_ratio": ref_sea / best_sea if best_sea else float("nan"),
            "ref_success": _mean([r["success"] for r in ref]),
            "ppo_success": _mean([r["success"] for r in ppo[best]]),
            "ppo_samples": _mean([r["env_samples"] for r in ppo[best]]),
        })  # fmt: skip
    return out


ROBUSTNESS = [
    ("agent", "agent"), ("condition", "condition"), ("episodes", "episodes"), ("success", "success"),
    ("success_loose", "success (5× tol.)"), ("sea", "SEA (all starts)"), ("final_distance", "final dist."),
]  # fmt: skip
RATIOS = [
    ("shape", "shape"), ("best_ppo", "best PPO"), ("ref_sea", "RDS SEA"), ("ppo_sea", "PPO SEA"),
    ("sea_ratio", "SEA ratio RDS/PPO"), ("ref_success", "RDS success"), ("ppo_success", "PPO success"),
    ("ppo_samples", "PPO env samples"),
]  # fmt: skip


def robustness_table(rows: list[dict[str, Any]], env_id: str, shapes: set | None) -> list[dict[str, Any]]:
    """Per agent and condition: success rates, median SEA and final distance over every start."""
    out = []
    for cond in sorted({r["condition"] for r in rows}, key=lambda c: (c != "clean", c)):
        for t in agent_table(rows, env_id, cond, shapes):
            rs = [
                r for r in rows
                if r["env_id"] == env_id and r["condition"] == cond and r["agent"] == t["agent"]
                and (shapes is None or r["shape"] in shapes)
            ]  # fmt: skip
            out.append({**t, "condition": cond, "sea": _median([r["sea"] for r in rs])})
    return sorted(
        out, key=lambda t: (t["kind"] != "ds", t["agent"], t["condition"] != "clean", t["condition"])
    )


def _env_sections(rows: list[dict[str, Any]], env_id: str) -> list[str]:
    units = "rad²" if "JointReshape" in env_id else "mm²"
    env_rows = [r for r in rows if r["env_id"] == env_id]
    by_agent: dict[str, set] = defaultdict(set)
    for r in env_rows:
        by_agent[r["agent"]].add(r["shape"])
    common = set.intersection(*by_agent.values()) if by_agent else set()
    shapes = sorted({r["shape"] for r in env_rows}, key=str)
    lines: list[str] = []
    if len(shapes) > len(common) and common:
        names = ", ".join(sorted(map(str, common)))
        lines += ["", f"## {env_id}: every agent on the shapes all of them ran ({names}), clean starts", ""]
        lines += [f"SEA and shape error in {units}, medians over episodes.", ""]
        lines += [_md_table(agent_table(rows, env_id, "clean", common), COLUMNS)]
    title = f"{len(shapes)} shapes" if shapes != [None] else "its one reference"
    lines += ["", f"## {env_id}: every agent on {title}, clean starts", ""]
    lines += [f"SEA and shape error in {units}, medians over episodes.", ""]
    lines += [_md_table(agent_table(rows, env_id, "clean"), COLUMNS)]
    scope = common if common else None
    lines += ["", f"## {env_id}: robustness (noisy starts, push, hold)", ""]
    lines += [_md_table(robustness_table(rows, env_id, scope), ROBUSTNESS)]
    ratios = ratio_table(rows, env_id)
    if ratios:
        lines += ["", f"## {env_id}: Linear+RDS against the best PPO variant per shape (clean starts)", ""]
        lines += [_md_table(ratios, RATIOS)]
    return lines


def write_summary(records: list[dict[str, Any]], out: str | Path, command: str, figures: bool = True) -> Path:
    """Write ``episodes.csv``, ``summary.md`` (and figures) for the records; returns the Markdown path."""
    out = Path(out)
    rows = episode_rows(records)
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(EPISODE_FIELDS), extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    atomic_write_bytes(out / "episodes.csv", buf.getvalue().encode())
    lines = [
        "# Bench: demonstration-reshaped DS agents against PPO baselines",
        "",
        f"Produced by `{command}` (every number below is computed from `episodes.csv`).",
        "",
        "Protocol: every agent learns from the first 3 demonstrations of a shape; evaluation from the starts",
        "of all demonstrations (seen = the 3 training ones, held-out = the rest), deterministic actions, the",
        "plain environment. SEA: the paper's swept error area against that start's 100-sample",
        "demonstration (path re-sampling), medians; its floor is what a perfect tracing scores;",
        "shape error: both paths re-sampled by arc length (0 for a perfect tracing). Success: within the",
        "env's goal tolerance (LASA 1 mm, joints 0.01 rad) / within 5× it.",
    ]
    for env_id in sorted({r["env_id"] for r in rows}):
        lines += _env_sections(rows, env_id)
    failed = [r for r in records if r.get("status") != "ok"]
    if failed:
        lines += ["", "## Failed runs", ""]
        lines += [f"- `{r['job_id']}`: {r.get('error', '?')}" for r in failed]
    md = out / "summary.md"
    atomic_write_bytes(md, ("\n".join(lines) + "\n").encode())
    if figures and rows:
        from rds_gym.bench import figures as figs

        figs.write_all(records, rows, out)
    return md
