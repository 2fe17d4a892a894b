"""The teaching track's summary: ``summary.md``, ``sessions.csv``, ``evaluations.csv`` and the figures,
written from the session records under ``OUT/runs/`` (whatever there are: a resumed grid's too).

Per environment: one row per learner (medians, rates, intervals over seeds × shapes,
:func:`learner_table`), the line that answers which learner reaches the target with the least teacher
time (:func:`least_teacher_time`), the evaluation score and stall rate against the teacher's seconds,
and per LASA shape the teaching episodes' paths with the teacher's segments in another colour.
"""

from __future__ import annotations

import csv
import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym.teach.session import NOT_REACHED, TARGET_SCORE

__all__ = [
    "EVAL_FIELDS", "SESSION_FIELDS", "learner_table", "least_teacher_time", "load_records", "session_row",
    "upper_median", "write_summary",
]  # fmt: skip


def load_records(root: Path) -> list[dict[str, Any]]:
    from rds_gym import validation

    out = []
    for path in sorted((Path(root) / "runs").glob("*/*/*.json")):
        out.append(validation.read_json_file(path, "teaching record", max_bytes=64 * 1024 * 1024))
    return out


SESSION_FIELDS = (
    "env_id", "shape", "learner", "seed", "episodes", "teacher_seconds", "interventions", "update_seconds",
    "env_samples", "fit_env_samples", "fit_seconds", "initial_score", "final_score", "final_success",
    "final_stall_rate", "unstable_evaluations", "update_errors", "seconds_to_target",
)  # fmt: skip
EVAL_FIELDS = (
    "env_id", "shape", "learner", "seed", "after_episodes", "teacher_seconds", "interventions",
    "update_seconds", "env_samples", "dataset_size", "score", "success", "stall_rate", "diverge_rate",
    "stable",
)  # fmt: skip


def session_row(rec: dict[str, Any]) -> dict[str, Any]:
    evs = rec["evaluations"]
    return {
        "env_id": rec["env_id"], "shape": rec["shape"], "learner": rec["learner"], "seed": rec["seed"],
        "episodes": rec["plan"]["episodes"], "teacher_seconds": rec["teacher_seconds"],
        "interventions": rec["interventions"], "update_seconds": rec["update_seconds"],
        "env_samples": rec["env_samples"], "fit_env_samples": rec.get("fit_env_samples", 0),
        "fit_seconds": rec["fit_seconds"],
        "initial_score": evs[0]["score"], "final_score": evs[-1]["score"],
        "final_success": evs[-1]["success"],
        "final_stall_rate": evs[-1]["stall_rate"], "unstable_evaluations": rec["unstable_evaluations"],
        "update_errors": rec["update_errors"],
        "seconds_to_target": "" if rec["seconds_to_target"] is None else rec["seconds_to_target"],
    }  # fmt: skip


def _write_csv(path: Path, fields: Sequence[str], rows: list[dict[str, Any]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(fields))
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items() if k in fields})


def _fmt_ci(est: float, lo: float, hi: float, digits: int = 2) -> str:
    if not math.isfinite(est):
        return "—"
    return f"{est:.{digits}f} [{lo:.{digits}f}, {hi:.{digits}f}]"


def _seconds(v: float) -> str:
    return "not reached" if v >= NOT_REACHED else f"{v:.2f}"


def upper_median(values: Any) -> float:
    """The upper median: one of the sessions' own values (of an even number, the higher middle one), so
    that a median over sessions half of which never reach the target is "not reached", not a mean of
    a time and :data:`NOT_REACHED`."""
    return float(np.quantile(np.asarray(values, dtype=float), 0.5, method="higher"))


def learner_table(records: list[dict[str, Any]], env_id: str) -> list[dict[str, Any]]:
    """Per learner on ``env_id``: the summary's row (medians, rates, intervals over seeds × shapes)."""
    from rds_gym.bench.aggregate import interval_estimates
    from rds_gym.bench.protocol import bootstrap_ci

    by: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        if r["env_id"] == env_id:
            by[r["learner"]].append(r)
    rows = []
    for name, recs in by.items():
        shapes = sorted({r["shape"] for r in recs})
        per_shape = {s: sorted((r for r in recs if r["shape"] == s), key=lambda r: r["seed"]) for s in shapes}
        final = None
        if len({len(v) for v in per_shape.values()}) == 1:
            m = np.array([[r["evaluations"][-1]["score"] for r in per_shape[s]] for s in shapes]).T
            final = interval_estimates({name: m})[name]
        to_target = [
            NOT_REACHED if r["seconds_to_target"] is None else float(r["seconds_to_target"]) for r in recs
        ]
        est, lo, hi = bootstrap_ci([[v] for v in to_target], upper_median, strata=[r["shape"] for r in recs])
        rows.append(
            {
                "learner": name,
                "sessions": len(recs),
                "shapes": len(shapes),
                "teacher_s": float(np.median([r["teacher_seconds"] for r in recs])),
                "interventions": float(np.mean([r["interventions"] for r in recs])),
                "update_s": float(np.mean([r["update_seconds"] for r in recs])),
                "env_samples": float(np.mean([r["env_samples"] for r in recs])),
                "fit_env_samples": float(np.mean([r.get("fit_env_samples", 0) for r in recs])),
                "initial": float(np.mean([r["evaluations"][0]["score"] for r in recs])),
                "final_mean": float(np.mean([r["evaluations"][-1]["score"] for r in recs])),
                "final_iqm": final,
                "success": float(np.mean([r["evaluations"][-1]["success"] for r in recs])),
                "stall": float(np.mean([r["evaluations"][-1]["stall_rate"] for r in recs])),
                "unstable": int(sum(r["unstable_evaluations"] for r in recs)),
                "evaluations": int(sum(len(r["evaluations"]) - 1 for r in recs)),
                "reached": sum(1 for r in recs if r["seconds_to_target"] is not None),
                "to_target": (est, lo, hi),
            }
        )
    rows.sort(key=_order)
    return rows


def _order(row: dict[str, Any]) -> tuple[float, float]:
    """Table order: least teacher time to the target first, then the higher final score."""
    est, _, _ = row["to_target"]
    return (float(est), -float(row["final_mean"]))


def write_summary(
    root: Path, command: str | None = None, grid_learners: Mapping[str, Sequence[str]] | None = None
) -> Path:
    """``summary.md``, the CSVs and the figures from every record under ``root/runs`` (``grid_learners``:
    per environment, the learners of the grid the records are of; those it lacks are named)."""
    root = Path(root)
    records = load_records(root)
    _write_csv(root / "sessions.csv", SESSION_FIELDS, [session_row(r) for r in records])
    evals = []
    for r in records:
        for ev in r["evaluations"]:
            evals.append({**{k: r[k] for k in ("env_id", "shape", "learner", "seed")}, **ev})
    _write_csv(root / "evaluations.csv", EVAL_FIELDS, evals)
    lines = ["# Teaching: what the teacher pays", ""]
    cmds = sorted(({r.get("command") or "" for r in records} | {command or ""}) - {""})
    lines += [
        "Regenerate: `rds-gym teach` (the default grid; it skips every session already recorded under "
        "`runs/`), then `rds-gym teach --summary-only` rewrites this file, the CSVs and the figures."
        + (f" The sessions here were run by: {'; '.join(f'`{c}`' for c in cmds)}." if cmds else ""),
        "",
        "A simulated teacher (`rds_gym.teach.teacher`: δ = 5 mm / 0.05 rad, 0.2 s reaction, hand noise "
        "10 % of the demonstration's speed, hands back after 0.5 s within δ/2 or at the goal) watches each "
        "learner "
        "from held-out and offset starts and takes over where the arm strays or stalls; the learner updates "
        "after each episode on the teacher's segments by its own path (incremental DS: `add_demonstration` "
        "and its c̄ rule; SEDS, DMP: refit; bc: HG-DAgger; sac-demo: the teacher's steps into its "
        "demonstration buffer, its own into its replay, then more SAC steps). Evaluations run without the "
        "teacher on other starts. Score: each evaluation episode's SEA normalised between the unreshaped "
        "base DS (0) and the "
        f"tracker (1), as the skill track; the target ({TARGET_SCORE}) counts only at an evaluation in which "
        "no start stalls or diverges. Intervals: 95 % bootstrap over sessions (seeds × shapes, stratified by "
        "shape); a session that never reaches the target enters the median as not reached.",
        "",
    ]
    plans = sorted({(r["plan"]["episodes"], r["plan"]["eval_every"]) for r in records})
    if plans:
        lines += [
            "Sessions: "
            + ", ".join(f"K = {k} teaching episodes, an evaluation every {e}" for k, e in plans)
            + " (and one before teaching).",
            "",
        ]
    lines += _scope(records, grid_learners or {})
    lines += least_teacher_time(records)
    figures = _figures(root, records)
    for env_id in sorted({r["env_id"] for r in records}):
        rows = learner_table(records, env_id)
        lines += [f"## {env_id}", ""]
        lines += [
            "| learner | sessions | teacher s to target (median [95 % CI]) | reached | teacher s (median) | "
            "interventions / session | update s / session | env samples / session (updates) | "
            "env samples / session (fit) | score before | "
            "final score (mean) | final score IQM [95 % CI] | success | stall rate | unstable evaluations |",
            "|" + " --- |" * 15,
        ]
        for r in rows:
            est, lo, hi = r["to_target"]
            tt = "—" if not math.isfinite(est) else f"{_seconds(est)} [{_seconds(lo)}, {_seconds(hi)}]"
            iqm = r["final_iqm"]
            iqm_s = "—" if iqm is None else _fmt_ci(iqm["iqm"], iqm["iqm_low"], iqm["iqm_high"])
            cells = [
                r["learner"], f"{r['sessions']} ({r['shapes']} shape(s))", tt,
                f"{r['reached']}/{r['sessions']}", f"{r['teacher_s']:.2f}", f"{r['interventions']:.1f}",
                f"{r['update_s']:.2f}", f"{r['env_samples']:.0f}", f"{r['fit_env_samples']:.0f}",
                f"{r['initial']:.2f}",
                f"{r['final_mean']:.2f}", iqm_s, f"{r['success']:.0%}", f"{r['stall']:.0%}",
                f"{r['unstable']}/{r['evaluations']}",
            ]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
        for fig in figures.get(env_id, []):
            lines.append(f"![{fig.stem}]({fig.relative_to(root).as_posix()})")
        lines.append("")
    lines += [
        "Columns: *teacher s to target*: cumulative seconds the teacher was in control before the first "
        "stable evaluation scoring at least the target (the upper median over sessions, so it is a time "
        "only if more than half of them reach the target); *update s*: the learner's update wall clock "
        "summed over the session; *env samples / session (updates)*: environment steps the updates took, "
        "mean over sessions (the teaching episodes themselves are not counted: every learner runs the same "
        "K); *env samples / session (fit)*: environment steps of the learner's fit before teaching "
        "(sac-demo: its demonstration rollouts and SAC learning; 0 for a fit that steps none); *unstable "
        "evaluations*: evaluations "
        "after teaching began in which some start stalled or diverged (of all such evaluations).",
        "",
    ]
    out = root / "summary.md"
    out.write_text("\n".join(lines))
    return out


def least_teacher_time(records: list[dict[str, Any]]) -> list[str]:
    """The summary's answer, per environment, from its own tables: which learner reaches the target
    with the least teacher time (the least median of *teacher s to target*, then the most sessions
    reaching it), by how much against the next, and what the RL learners spent in environment samples
    (per session, fit and updates) for what they reached."""
    from rds_gym.teach.learners import RL_LEARNERS

    out = ["## Least teacher time to the target", ""]
    for env_id in sorted({r["env_id"] for r in records}):
        rows = learner_table(records, env_id)
        reaching = [r for r in rows if r["reached"] > 0]
        ranked = sorted(reaching, key=lambda r: (float(r["to_target"][0]), -r["reached"]))
        if not ranked:
            text = f"{env_id}: no learner reaches the target ({TARGET_SCORE}) in any session."
        else:
            best = ranked[0]
            est, lo, hi = best["to_target"]
            text = (
                f"{env_id}: {best['learner']} reaches the target with the least teacher time: median "
                f"{_seconds(est)} s [{_seconds(lo)}, {_seconds(hi)}] over its sessions, reached in "
                f"{best['reached']}/{best['sessions']} (score before teaching {best['initial']:.2f})."
            )
            if len(ranked) > 1:
                nxt = ranked[1]
                n_est = float(nxt["to_target"][0])
                gap = "" if n_est >= NOT_REACHED else f", {n_est - float(est):.2f} s more"
                unit = " s" if n_est < NOT_REACHED else ""
                text += (
                    f" The next, {nxt['learner']}: median {_seconds(n_est)}{unit}, "
                    f"reached in {nxt['reached']}/{nxt['sessions']}{gap}."
                )
            others = [r["learner"] for r in rows if r["reached"] == 0]
            if others:
                text += f" Never reached: {', '.join(others)}."
        for name in RL_LEARNERS:
            recs = [r for r in records if r["env_id"] == env_id and r["learner"] == name]
            if not recs:
                continue
            fit = float(np.mean([r.get("fit_env_samples", 0) for r in recs]))
            upd = float(np.mean([r["env_samples"] for r in recs]))
            reached = sum(1 for r in recs if r["seconds_to_target"] is not None)
            text += (
                f" The RL learner {name} spent {fit:.0f} environment samples fitting and {upd:.0f} in its "
                f"updates per session (mean over {len(recs)}), and reached the target in "
                f"{reached}/{len(recs)}."
            )
        out += [f"- {text}", ""]
    return out


def _scope(records: list[dict[str, Any]], grid_learners: Mapping[str, Sequence[str]]) -> list[str]:
    """What this summary covers per environment, and which learners of the default grid it lacks."""
    out = []
    for env_id in sorted({r["env_id"] for r in records}):
        recs = [r for r in records if r["env_id"] == env_id]
        names = sorted({r["learner"] for r in recs})
        shapes = sorted({r["shape"] for r in recs})
        seeds = sorted({r["seed"] for r in recs})
        missing = [n for n in grid_learners.get(env_id, ()) if n not in names]
        text = (
            f"{env_id}: {len(recs)} sessions — learners {', '.join(names)}; shapes {', '.join(shapes)}; "
            f"seeds {', '.join(map(str, seeds))}."
        )
        if missing:
            text += (
                f" Not run here: {', '.join(missing)} (the grid was cut to fit its time on two shared cores; "
                "`rds-gym teach` runs them, skipping what is recorded)."
            )
        out += [text, ""]
    return out


def _figures(root: Path, records: list[dict[str, Any]]) -> dict[str, list[Path]]:
    from rds_gym.bench.figures import agent_styles, outside_legend
    from rds_gym.envs import is_lasa
    from rds_gym.plotting import plt, save
    from rds_gym.teach.learners import INCREMENTAL_DS, REFIT_DS

    out: dict[str, list[Path]] = defaultdict(list)
    names = sorted({r["learner"] for r in records})
    # One colour and marker per learner across both environments; the line style of its kind (DS dashed).
    styles = agent_styles({n: "ds" if n in (*INCREMENTAL_DS, *REFIT_DS) else "learned" for n in names})
    for env_id in sorted({r["env_id"] for r in records}):
        recs = [r for r in records if r["env_id"] == env_id]
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.8), layout="constrained")
        handles, labels = [], []
        for name in sorted({r["learner"] for r in recs}):
            mine = [r for r in recs if r["learner"] == name]
            n_eval = min(len(r["evaluations"]) for r in mine)
            x = [np.mean([r["evaluations"][i]["teacher_seconds"] for r in mine]) for i in range(n_eval)]
            y = [np.mean([r["evaluations"][i]["score"] for r in mine]) for i in range(n_eval)]
            s = [np.mean([r["evaluations"][i]["stall_rate"] for r in mine]) for i in range(n_eval)]
            (line,) = a1.plot(x, y, **styles[name], ms=5, label=name)
            a2.plot(x, s, **styles[name], ms=5)
            handles.append(line)
            labels.append(name)
        a1.axhline(TARGET_SCORE, color="k", ls=":", lw=1)
        a1.set_xlabel("cumulative teacher seconds (mean over sessions)")
        a1.set_ylabel("evaluation SEA, normalised (0 base DS, 1 tracker)")
        a2.set_xlabel("cumulative teacher seconds (mean over sessions)")
        a2.set_ylabel("evaluation stall rate")
        outside_legend(
            fig, handles, labels, title="learner (mean over its sessions; dashed: the DS learners)"
        )
        fig.suptitle(f"{env_id}: evaluation without the teacher against the teacher's time", fontsize=10)
        short = env_id.split("/")[-1]
        out[env_id].append(save(fig, root / f"score_vs_teacher_{short}.png"))
        if is_lasa(env_id):
            for shape in sorted({r["shape"] for r in recs}):
                p = _paths_figure(root, [r for r in recs if r["shape"] == shape], shape)
                if p is not None:
                    out[env_id].append(p)
    return out


def _paths_figure(root: Path, recs: list[dict[str, Any]], shape: str) -> Path | None:
    from rds_gym.data import lasa
    from rds_gym.plotting import plt, save

    seed = min(r["seed"] for r in recs)
    recs = sorted((r for r in recs if r["seed"] == seed), key=lambda r: r["learner"])
    if not recs:
        return None
    demos = lasa.load(shape).demos
    cols = min(len(recs), 4)
    rows = int(np.ceil(len(recs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.3 * cols, 3.3 * rows), squeeze=False)
    for ax, rec in zip(axes.flat, recs, strict=False):
        for d in demos:
            ax.plot(d.pos[:, 0], d.pos[:, 1], color="0.75", lw=1.0, ls=":")
        for ep in rec["episodes"]:
            p = np.asarray(ep["path"])
            m = np.asarray(ep["teacher"], dtype=bool)
            ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=0.9)
            tp = np.where(m[:, None], p, np.nan)
            ax.plot(tp[:, 0], tp[:, 1], color="tab:red", lw=2.0)
        ax.set_title(f"{rec['learner']}: teacher {rec['teacher_seconds']:.1f} s", fontsize=9)
        ax.plot(0, 0, "k*", ms=8)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[len(recs) :]:
        ax.axis("off")
    fig.suptitle(
        f"{shape}, seed {seed}: teaching episodes, arm under the learner (blue), under the teacher (red); "
        "demonstrations grey",
        fontsize=9,
    )
    return save(fig, root / f"paths_{shape}.png")
