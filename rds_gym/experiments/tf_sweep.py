"""Sensitivity of the accuracy test to the clock's ``t_f`` (paper Sec. V-D discusses both extremes).

Too small a ``t_f`` switches ``u`` off before the demonstrated path is covered; too large a one lets
``u`` keep the motion circling in the data-free region near the goal. ``t_f`` is swept as a fraction
of each shape's longest demonstration; the accuracy test uses ``accuracy.T_F_FRACTION``.
"""

from __future__ import annotations

from pathlib import Path

from rds_gym.data import lasa
from rds_gym.experiments import accuracy
from rds_gym.experiments.io import markdown_table, triple, write_csv, write_markdown

COMMAND = "rds-gym reproduce tf-sweep"
FRACTIONS = (0.8, 0.85, 0.9, 0.92, 0.95, 1.0, 1.2, 1.5)


def run(out: Path, shapes: tuple[str, ...] = lasa.SINGLE_NAMES, fractions=FRACTIONS, figures: bool = True):
    rows = []
    for frac in fractions:
        for shape in shapes:
            for r in accuracy.reproduce_shape(shape, t_f_fraction=frac).rows:
                rows.append({"t_f_fraction": frac, **r})
    write_csv(rows, out / "tf_sweep.csv")
    table = []
    for frac in fractions:
        sel = [r for r in rows if r["t_f_fraction"] == frac]
        mark = " (used)" if frac == accuracy.T_F_FRACTION else ""
        table.append([f"{frac:g}{mark}", triple([r["sea_mm2"] for r in sel], 0)])
    text = "# Linear+RDS accuracy vs the clock's t_f\n\n" + markdown_table(
        ["t_f / longest demonstration duration", "SEA [mm²] (Me / Q10 / Q90)"], table
    )
    text += (
        f"\nPaper (Table I, Linear+RDS): {' / '.join(map(str, accuracy.PAPER_TABLE_I['Linear+RDS'][0]))}.\n"
    )
    write_markdown(text, out / "tf_sweep.md", COMMAND)
    if figures:
        from rds_gym.experiments.plots import plt, save
        from rds_gym.metrics import summary

        stats = [summary([r["sea_mm2"] for r in rows if r["t_f_fraction"] == f]) for f in fractions]
        fig, ax = plt.subplots(figsize=(6.5, 3.8))
        ax.plot(fractions, [s[0] for s in stats], "o-", label="median")
        ax.plot(fractions, [s[2] for s in stats], "s--", label="Q90")
        ax.axhline(124, color="tab:blue", ls=":", lw=1, label="paper median")
        ax.axhline(604, color="tab:orange", ls=":", lw=1, label="paper Q90")
        ax.set_xlabel("t_f / longest demonstration duration")
        ax.set_ylabel("SEA [mm²]")
        ax.set_yscale("log")
        ax.legend(fontsize=8)
        ax.set_title("Linear DS + RDS on LASA: sensitivity to t_f")
        save(fig, out / "tf_sweep.png")
    return rows
