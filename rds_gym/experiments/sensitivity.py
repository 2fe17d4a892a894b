"""What the accuracy table's numbers are worth: Table I under the protocol's free choices varied.

The accuracy protocol (:data:`rds_gym.experiments.accuracy.PROTOCOL`) fixes three choices the
paper leaves open; each is varied here, one at a time, for the RDS rows: the clock's ``t_f``, the
velocity convention (LASA's recorded velocities or finite differences of the kept positions) and
the sub-sampling offset (which 100 of the 1000 samples are kept). The band over these variants
shows how much of a row's median and Q90 is owed to them, for the full rollout and for the rollout
stopped at its first arrival within 1 mm of the goal.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from rds_gym import metrics
from rds_gym.data import lasa
from rds_gym.experiments import accuracy, accuracy_protocol
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown

COMMAND = "rds-gym reproduce sensitivity"
METHODS = ("Linear+RDS", "Linear+RDS-gated", "SEDS+RDS")
VARIANTS: tuple[tuple[str, dict], ...] = (
    ("protocol", {}),
    ("t_f = 1.0 × demo", {"t_f_factor": 1.0}),
    ("t_f = 1.5 × demo", {"t_f_factor": 1.5}),
    ("t_f = 2.0 × demo", {"t_f_factor": 2.0}),
    ("finite-difference velocities", {"velocities": "finite-difference"}),
    ("sub-sampling offset 3", {"offset": 3}),
    ("sub-sampling offset 6", {"offset": 6}),
)


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    figures: bool = True,
    methods_: tuple[str, ...] = METHODS,
    variants: tuple[tuple[str, dict], ...] = VARIANTS,
    workers: int | None = None,
) -> list[dict]:
    """Every variant × available method on ``shapes``: ``sensitivity.csv``, ``.md`` and ``.png``."""
    t0 = time.perf_counter()
    have, missing = accuracy.available_methods(methods_)
    jobs = [(m, s, accuracy_protocol.with_protocol(**ch)) for _, ch in variants for m in have for s in shapes]
    results = accuracy.run_jobs(jobs, workers=workers, label="sensitivity")
    per_variant = len(have) * len(shapes)
    rows = []
    for k, (label, _) in enumerate(variants):
        for res in results[k * per_variant : (k + 1) * per_variant]:
            rows += [{"variant": label, **r} for r in res.rows]
    write_csv(rows, out / "sensitivity.csv")
    text = _markdown(rows, have, missing, variants, time.perf_counter() - t0)
    write_markdown(text, out / "sensitivity.md", COMMAND)
    if figures:
        _figure(out / "sensitivity.png", rows, have, variants)
    return rows


def _stats(rows: list[dict], key: str) -> tuple[float, float, float]:
    return metrics.summary([r[key] for r in rows])


def _markdown(rows, have, missing, variants, elapsed) -> str:
    text = "# Sensitivity of Table I to the protocol's free choices\n\n"
    table, band = [], []
    for m in have:
        meds: dict[str, list[float]] = {"sea_mm2": [], "sea_arrival_mm2": []}
        q90s: dict[str, list[float]] = {"sea_mm2": [], "sea_arrival_mm2": []}
        for label, _ in variants:
            sel = [r for r in rows if r["method"] == m and r["variant"] == label]
            full, arr, vr = _stats(sel, "sea_mm2"), _stats(sel, "sea_arrival_mm2"), _stats(sel, "vrmse_mm_s")
            for key, s in (("sea_mm2", full), ("sea_arrival_mm2", arr)):
                meds[key].append(s[0])
                q90s[key].append(s[2])
            table.append(
                [m, label, f"{full[0]:.0f} / {full[2]:.0f}", f"{arr[0]:.0f} / {arr[2]:.0f}", f"{vr[0]:.1f}"]
            )
        band.append(
            [
                m,
                f"{min(meds['sea_mm2']):.0f} – {max(meds['sea_mm2']):.0f}",
                f"{min(q90s['sea_mm2']):.0f} – {max(q90s['sea_mm2']):.0f}",
                f"{min(meds['sea_arrival_mm2']):.0f} – {max(meds['sea_arrival_mm2']):.0f}",
                f"{min(q90s['sea_arrival_mm2']):.0f} – {max(q90s['sea_arrival_mm2']):.0f}",
            ]
        )
    text += "**Band over the variants** (min – max of each statistic):\n\n" + markdown_table(
        [
            "method",
            "SEA median, full rollout",
            "SEA Q90, full rollout",
            "SEA median, to 1st arrival",
            "SEA Q90, to 1st arrival",
        ],
        band,
    )
    text += "\n**Each variant** (one choice changed from the protocol of accuracy.md):\n\n" + markdown_table(
        [
            "method",
            "variant",
            "SEA [mm²] full (Me / Q90)",
            "SEA [mm²] to 1st arrival (Me / Q90)",
            "V_rmse [mm/s] median",
        ],
        table,
    )
    text += (
        "\nt_f is a multiple of the shape's longest training demonstration; finite-difference "
        "velocities are np.gradient of the 100 kept positions (they change the training targets and "
        "the V_rmse reference); the offset shifts the 100 kept sample indices by that many of LASA's "
        "1000 (about 10 apart), for the training data, the reference demonstration and the start. "
        "Everything else is the protocol of accuracy.md. The full rollout's tail moves with t_f "
        "because of the near-goal spurious equilibria (equilibria.md); the rollout stopped at the "
        "first arrival sees them only where a motion is caught before it first comes within 1 mm of "
        "the goal (it then arrives only after t_f). The velocity convention and the sub-sampling "
        "offset move the tail as much as t_f does: a Q90 of a few reproductions near the goal is "
        "worth no more than this band.\n"
    )
    if missing:
        text += f"\nNot registered when this ran: {', '.join(missing)}.\n"
    text += f"\nWall time {elapsed:.0f} s.\n"
    return text


def _figure(path: Path, rows, have, variants) -> None:
    from rds_gym.experiments.plots import plt, save

    labels = [v for v, _ in variants]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2), sharey=True)
    for ax, key, title in (
        (axes[0], "sea_mm2", "full rollout"),
        (axes[1], "sea_arrival_mm2", "stopped at 1st arrival (1 mm)"),
    ):
        for k, m in enumerate(have):
            st = [_stats([r for r in rows if r["method"] == m and r["variant"] == v], key) for v in labels]
            x = np.arange(len(labels)) + 0.12 * (k - (len(have) - 1) / 2)
            ax.plot(x, [s[0] for s in st], "o", color=f"C{k}", label=f"{m} median")
            ax.plot(x, [s[2] for s in st], "s", mfc="none", color=f"C{k}", label=f"{m} Q90")
        ax.set_xticks(np.arange(len(labels)))
        ax.set_xticklabels(labels, rotation=30, ha="right", fontsize=8)
        ax.set_yscale("log")
        ax.set_title(f"SEA, {title}")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("SEA [mm²]")
    axes[0].legend(fontsize=7)
    save(fig, path)
