"""How far a re-train moves Tables I and III: the trained rows re-fitted under another BLAS kernel.

SEDS (L-BFGS-B over a non-convex objective, 3 restarts, the best kept) and the GP's likelihood
optimisation are seeded, single-threaded in the experiments and stop on fixed tolerances, so one
machine repeats itself bit for bit; another machine's BLAS rounds differently, an optimiser path
forks, and a shape can land in another local optimum. This experiment measures that band instead of
guessing it: run it once per OpenBLAS kernel (numpy's OpenBLAS picks it from ``OPENBLAS_CORETYPE``)::

    OPENBLAS_CORETYPE=Haswell     rds-gym reproduce retrain
    OPENBLAS_CORETYPE=Sandybridge rds-gym reproduce retrain

Each run re-trains the rows of :data:`ROWS` on the 26 shapes (``retrain/<kernel>.csv``), and re-scores
the rows on the shape's SEDS from the committed models (``models/seds``, written by ``rds-gym reproduce
accuracy``) without training (``retrain/<kernel>-rescored.csv``). Table III's three cases
(:mod:`multimodel`, the CLF of CLF-DM learned by L-BFGS-B with restarts) are re-run the same way: re-trained
(``retrain/table3/<kernel>.csv``) and re-scored from the committed CLFs (``models/clf``, written by
``rds-gym reproduce multimodel``; ``retrain/table3/<kernel>-rescored.csv``), without the c̄ sensitivity
variants. ``retrain.md`` compares every run found with the committed ``accuracy.csv`` and
``multimodel.csv``: per row the median / Q10 / Q90 of each run, the band (min–max over runs, the
committed one included) and how many shapes (Table III: reproductions) moved by more than 1 %.
``--tables I`` or ``--tables III`` re-runs one table only (the other's files stay as they are).
``--tables readings`` re-trains the rows of ``gp_readings.md`` on the authors' sub-sampling ``1:10:1000``
(:data:`READINGS_RETRAINED`: their SEDS trained under the kernel on those samples), against the committed
``gp_readings.csv`` (``retrain/readings/<kernel>.csv``; nothing is saved as a model). ``gp_readings.md``'s
GP-reading rows rest on the committed SEDS (``models/seds``), whose re-train band is Table I's (the ``SEDS``
rows here); they are not re-run (on 2 shared cores their re-run costs as much as the committed run, about 50
min). :func:`~rds_gym.experiments.retrain_report.median_bands` is the band of each row's medians, for the
tables that show it beside the row; ``retrain.md`` is rendered by :mod:`rds_gym.experiments.retrain_report`.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from rds_gym import validation
from rds_gym.data import lasa
from rds_gym.experiments import accuracy, multimodel, table_i
from rds_gym.experiments.io import write_csv, write_markdown
from rds_gym.experiments.parallel import parallel_map
from rds_gym.experiments.retrain_report import COMMAND, ROWS, TABLES, summary_markdown

READINGS_RETRAINED = tuple(
    r.name for r in table_i.READING_ROWS if r.subsampling == "authors" and "committed SEDS" not in r.name
)
"""The rows ``--tables readings`` re-trains: those whose SEDS ``gp-readings`` itself trained (1:10:1000)."""
RESCORED_BASE = "seds"
"""The rows re-scored from the committed models: those on the shape's shared SEDS (``models/seds``);
the other rows read no model, so a re-score would be their re-train again."""


def kernel_label() -> str:
    """The BLAS kernel this process runs under, as OpenBLAS reports it (``OPENBLAS_CORETYPE`` if it
    reports nothing, else ``default``)."""
    from rds_gym.experiments.io import blas_kernel

    raw = blas_kernel() or os.environ.get("OPENBLAS_CORETYPE", "").strip()
    return "".join(c for c in raw if c.isalnum()) or "default"


def _slim(rows: list[dict]) -> list[dict]:
    keep = ("method", "shape", "demo", "sea_mm2", "sea_arrival_mm2", "vrmse_mm_s", "length_mm", "arrived")
    return [{**{k: r[k] for k in keep}, "rollout_dt_s": r.get("rollout_dt_s", "")} for r in rows]


def table3_rows(args: tuple[str, Path | None]) -> list[dict]:
    """Table III's reproductions on one set (cases 1–3, primary c̄), CLFs learned, or loaded from the
    models directory when one is given."""
    name, models = args
    clfs = None if models is None else multimodel.load_clfs(models, name)
    res = multimodel.run_set(name, c_bar_sensitivity=(), clfs=clfs)
    keep = ("case", "motion_set", "motion", "demo_index", "sea_mm2", "converged")
    return [{k: r[k] for k in keep} for r in res.rows if r["record"] == "reproduction" and r["primary"]]


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    figures: bool = True,
    workers: int | None = None,
    tables: tuple[str, ...] = TABLES,
    summary_only: bool = False,
) -> list[dict]:
    """Re-train and re-score :data:`ROWS` (Table I) and Table III's cases under this process's kernel
    (``tables``: only those; the files of the others are left as they are); write ``retrain.md`` from
    all runs found. ``summary_only``: no run, only ``retrain.md`` re-rendered from the files found."""
    for t in tables:
        validation.choice("tables", t, list(TABLES))
    if summary_only:
        write_markdown(summary_markdown(out), out / "retrain.md", COMMAND)
        return []
    label = kernel_label()
    rows_spec = tuple(r for r in (table_i.row_spec(n) for n in ROWS) if accuracy.row_available(r))
    t0 = time.perf_counter()
    models = out / "models"
    rows: list[dict] = []
    if "I" in tables:
        rows = _table1(out, shapes, rows_spec, models, label, workers)
    if "III" in tables:
        rows += _table3(out, models, label, workers)
    if "readings" in tables:
        rows += _readings(out, shapes, label, workers)
    elapsed = time.perf_counter() - t0
    write_markdown(summary_markdown(out, elapsed, tables, label), out / "retrain.md", COMMAND)
    return rows


def _table1(
    out: Path, shapes: tuple[str, ...], rows_spec: tuple, models: Path, label: str, workers: int | None
) -> list[dict]:
    trained = parallel_map(
        accuracy._shape_job, [(s, rows_spec, accuracy.PROTOCOL, None) for s in shapes], workers, "retrain"
    )
    rows = [r for res, _ in trained for sr in res for r in sr.rows]
    write_csv(_slim(rows), out / "retrain" / f"{label}.csv")
    if all(accuracy.seds_model_path(models, s).is_file() for s in shapes):
        on_seds = tuple(r for r in rows_spec if r.base == RESCORED_BASE)
        jobs = [(s, on_seds, accuracy.PROTOCOL, models) for s in shapes]
        rescored = parallel_map(accuracy._shape_job, jobs, workers, "rescore")
        write_csv(
            _slim([r for res, _ in rescored for sr in res for r in sr.rows]),
            out / "retrain" / f"{label}-rescored.csv",
        )
    return rows


def _table3(out: Path, models: Path, label: str, workers: int | None) -> list[dict]:
    sets = tuple(lasa.MULTI_NAMES)
    t3 = parallel_map(table3_rows, [(n, None) for n in sets], workers, "retrain table3")
    rows = [r for rs in t3 for r in rs]
    write_csv(rows, out / "retrain" / "table3" / f"{label}.csv")
    if all(multimodel.clf_model_path(models, n, 1).is_file() for n in sets):
        t3 = parallel_map(table3_rows, [(n, models) for n in sets], workers, "rescore table3")
        write_csv([r for rs in t3 for r in rs], out / "retrain" / "table3" / f"{label}-rescored.csv")
    return rows


def _readings(out: Path, shapes: tuple[str, ...], label: str, workers: int | None) -> list[dict]:
    from rds_gym.experiments import gp_readings

    rows_spec = tuple(table_i.row_spec(n) for n in READINGS_RETRAINED)
    jobs = [(s, rows_spec, None, out) for s in shapes]
    parts = parallel_map(gp_readings.shape_job, jobs, workers, "retrain readings")
    rows = [r for rs in parts for r in rs]
    write_csv(_slim(rows), out / "retrain" / "readings" / f"{label}.csv")
    if (out / "gp_readings.csv").is_file():
        gp_readings.rewrite_report(out)  # its band column
    return rows
