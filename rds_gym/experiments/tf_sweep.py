"""Sensitivity of the accuracy test to the clock's ``t_f`` (paper Sec. V-D discusses both extremes).

Too small a ``t_f`` switches ``u`` off before the demonstrated path is covered; too large a one lets
the motion, once it has reached the goal, be pulled to a near-goal spurious equilibrium and wait
there until ``t_f`` (``rds-gym reproduce equilibria``). ``t_f`` is swept as a multiple of each shape's
longest training demonstration; the accuracy protocol uses ``rds_gym.catalogue.T_F_FACTOR`` (1.2, the
paper's "larger than the demonstration time"), never a value chosen from this sweep.
"""

from __future__ import annotations

from pathlib import Path

from rds_gym import metrics
from rds_gym.data import lasa
from rds_gym.experiments import accuracy, accuracy_protocol, table_i
from rds_gym.experiments.io import markdown_table, triple, write_csv, write_markdown

COMMAND = "rds-gym reproduce tf-sweep"
FACTORS = (0.8, 0.9, 1.0, 1.1, 1.2, 1.5, 2.0)
METHODS = ("Linear+RDS", "Linear+RDS-gated")


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    factors: tuple[float, ...] = FACTORS,
    figures: bool = True,
    methods_: tuple[str, ...] = METHODS,
    workers: int | None = None,
) -> list[dict]:
    """The sweep for the available ``methods_``: ``tf_sweep.csv``, ``.md`` and ``.png``."""
    have, _ = accuracy.available_methods(methods_)
    jobs = [
        (m, s, accuracy_protocol.with_protocol(t_f_factor=f)) for f in factors for m in have for s in shapes
    ]
    results = accuracy.run_jobs(jobs, workers=workers, label="tf-sweep")
    rows = [
        {"t_f_factor": job[2].t_f_factor, **r}
        for job, res in zip(jobs, results, strict=True)
        for r in res.rows
    ]
    write_csv(rows, out / "tf_sweep.csv")
    table = []
    for m in have:
        for f in factors:
            sel = [r for r in rows if r["t_f_factor"] == f and r["method"] == m]
            mark = " (protocol)" if f == accuracy.PROTOCOL.t_f_factor else ""
            table.append(
                [m, f"{f:g}{mark}", triple([r["sea_mm2"] for r in sel], 0),
                 triple([r["sea_arrival_mm2"] for r in sel], 0),
                 f"{sum(bool(r['arrived']) for r in sel)} / {len(sel)}"]
            )  # fmt: skip
    text = "# RDS accuracy vs the clock's t_f\n\n" + markdown_table(
        [
            "method",
            "t_f / longest training demonstration",
            "SEA [mm²] full rollout (Me / Q10 / Q90)",
            "SEA [mm²] to 1st arrival (Me / Q10 / Q90)",
            "arrived within 1 mm",
        ],
        table,
    )
    paper = " / ".join(map(str, table_i.PAPER_TABLE_I["Linear+RDS"][0]))
    text += (
        f"\nPaper (Table I, Linear+RDS): {paper}. Everything but t_f is the protocol of accuracy.md. "
        "Below about 1 × the demonstration, u is switched off before some reproductions have covered "
        "the path; above it, the full-rollout tail grows with t_f (motions that reached the goal are "
        "pulled to a near-goal spurious equilibrium until t_f), while the SEA up to the first "
        "arrival moves much less: only for the motions caught by such an equilibrium before they ever "
        "come within 1 mm of the goal, which then arrive only after t_f. The gated variant has no "
        "equilibrium near the goal: its tail does not grow with t_f.\n"
    )
    write_markdown(text, out / "tf_sweep.md", COMMAND)
    if figures:
        _figure(out / "tf_sweep.png", rows, have, factors)
    return rows


def _figure(path: Path, rows: list[dict], have: tuple[str, ...], factors: tuple[float, ...]) -> None:
    from rds_gym.experiments.plots import plt, save

    fig, ax = plt.subplots(figsize=(7, 4))
    for k, m in enumerate(have):
        for key, ls, what in (("sea_mm2", "-", "full"), ("sea_arrival_mm2", ":", "to 1st arrival")):
            st = [metrics.summary([r[key] for r in rows if r["t_f_factor"] == f and r["method"] == m])
                  for f in factors]  # fmt: skip
            ax.plot(factors, [s[0] for s in st], "o" + ls, color=f"C{k}", label=f"{m} median, {what}")
            ax.plot(
                factors, [s[2] for s in st], "s" + ls, mfc="none", color=f"C{k}", label=f"{m} Q90, {what}"
            )
    ax.axhline(124, color="k", ls="--", lw=0.8, label="paper Linear+RDS median / Q90")
    ax.axhline(604, color="k", ls="--", lw=0.8)
    ax.axvline(accuracy.PROTOCOL.t_f_factor, color="0.5", lw=0.8)
    ax.set_xlabel("t_f / longest training demonstration")
    ax.set_ylabel("SEA [mm²]")
    ax.set_yscale("log")
    ax.legend(fontsize=6, ncol=2)
    ax.set_title("RDS on LASA: sensitivity to t_f")
    save(fig, path)
