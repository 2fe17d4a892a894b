"""The incremental claim (paper Sec. III-C): points kept and SEA as functions of the threshold c̄.

For each LASA shape (Table I protocol, same ``t_f`` and scoring as the accuracy test), the
hyper-parameters are first found by maximum marginal likelihood on the training set, then kept
fixed while the 3 demonstrations are offered one after another to ``partial_fit`` with the
sparsity rule of Eq. (cost).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rds_gym import metrics
from rds_gym.data import lasa
from rds_gym.ds import LinearDS
from rds_gym.experiments.accuracy import (
    LINEAR_GAIN,
    clock_time,
    reference_demos,
    reproduce_from_starts,
    training_demos,
)
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.rds import RDS

COMMAND = "rds-gym reproduce sparsity"
C_BARS = (0.0, 2.0, 5.0, 10.0, 20.0, 40.0)  # mm/s


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    c_bars: tuple[float, ...] = C_BARS,
    figures: bool = True,
) -> list[dict]:
    rows = []
    for shape in shapes:
        demos, refs, t_f = training_demos(shape), reference_demos(shape), clock_time(shape)
        base = LinearDS(LINEAR_GAIN, dim=2)
        hp = RDS(base, optimize_hyperparameters=True, random_state=0).fit(demos).gp_.get_params()
        hp.pop("jitter", None)
        for c_bar in c_bars:
            model = RDS(base, c_bar=c_bar, t_f=t_f, **hp)
            kept = 0
            for demo in demos:  # one demonstration at a time: incremental learning
                kept += model.partial_fit(demo).n_kept_
            xs = reproduce_from_starts(model, demos)
            sea = [metrics.swept_error_area(x, r.pos) for x, r in zip(xs, refs, strict=True)]
            offered = sum(d.n_samples for d in demos)
            for i, sea_i in enumerate(sea):
                rows.append(
                    {
                        "shape": shape,
                        "demo": i,
                        "c_bar_mm_s": c_bar,
                        "points_kept": kept,
                        "points_offered": offered,
                        "sea_mm2": sea_i,
                    }
                )
    write_csv(rows, out / "sparsity.csv")
    table = []
    for c in c_bars:
        sel = [r for r in rows if r["c_bar_mm_s"] == c]
        frac = [r["points_kept"] / r["points_offered"] for r in sel if r["demo"] == 0]
        sea = [r["sea_mm2"] for r in sel]
        table.append(
            [
                f"{c:g}",
                f"{100 * np.median(frac):.0f} %",
                f"{np.median(sea):.0f}",
                f"{np.quantile(sea, 0.9):.0f}",
            ]
        )
    text = "# Sparsity threshold c̄ vs points kept and SEA (Linear DS + RDS, LASA)\n\n" + markdown_table(
        ["c̄ [mm/s]", "points kept (median over shapes)", "SEA median [mm²]", "SEA Q90 [mm²]"], table
    )
    write_markdown(text, out / "sparsity.md", COMMAND)
    if figures:
        _figure(out / "sparsity.png", rows, c_bars)
    return rows


def _figure(path: Path, rows: list[dict], c_bars) -> None:
    from rds_gym.experiments.plots import plt, save

    frac = [
        np.median(
            [r["points_kept"] / r["points_offered"] for r in rows if r["c_bar_mm_s"] == c and r["demo"] == 0]
        )
        for c in c_bars
    ]
    sea = [np.median([r["sea_mm2"] for r in rows if r["c_bar_mm_s"] == c]) for c in c_bars]
    fig, ax1 = plt.subplots(figsize=(6.5, 3.8))
    ax1.plot(c_bars, 100 * np.asarray(frac), "o-", color="tab:blue")
    ax1.set_xlabel("c̄ [mm/s]")
    ax1.set_ylabel("points kept [%]", color="tab:blue")
    ax2 = ax1.twinx()
    ax2.plot(c_bars, sea, "s--", color="tab:red")
    ax2.set_ylabel("median SEA [mm²]", color="tab:red")
    ax1.set_title("Incremental learning: sparsity vs accuracy (26 LASA shapes)")
    save(fig, path)
