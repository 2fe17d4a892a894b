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
GP-reading rows rest on the committed SEDS (``models/seds``), whose re-train band is Table I's (the
``SEDS`` rows here); they are not re-run (on 2 shared cores their re-run costs as much as the
committed run, about 50 min). :func:`median_bands` is the band of each row's medians, for the tables
that show it beside the row.
"""

from __future__ import annotations

import csv
import os
import time
from pathlib import Path

import numpy as np

from rds_gym import metrics, validation
from rds_gym.data import lasa
from rds_gym.experiments import accuracy, multimodel, table_i, table_iii
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.experiments.parallel import parallel_map

COMMAND = "OPENBLAS_CORETYPE=<kernel> rds-gym reproduce retrain"
ROWS = tuple(r.name for r in table_i.TABLE_ROWS)
READING_ROWS = tuple(r.name for r in table_i.READING_ROWS)
READINGS_RETRAINED = tuple(
    r.name for r in table_i.READING_ROWS if r.subsampling == "authors" and "committed SEDS" not in r.name
)
"""The rows ``--tables readings`` re-trains: those whose SEDS ``gp-readings`` itself trained (1:10:1000)."""
"""The rows re-trained: every row of Table I (those that cannot run here, the authors' rows without
``RDS_GYM_AUTHORS_DIR``, are left out). A row whose training has no optimiser (the authors' fixed GP,
the authors' shipped SEDS alone) is re-run too: that it does not move is a measurement, not an
assumption."""
RESCORED_BASE = "seds"
"""The rows re-scored from the committed models: those on the shape's shared SEDS (``models/seds``);
the other rows read no model, so a re-score would be their re-train again."""
TABLE_III_CASES = (1, 2, 3)
"""Table III's rows (table_iii.CASE_NAMES): every one rests on a learned CLF."""
KEYS = ("sea_mm2", "vrmse_mm_s")
MOVED = 0.01  # a shape "moved" when its mean SEA over the 3 reproductions changed by more than 1 %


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


TABLES = ("I", "III", "readings")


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


def _read(path: Path) -> list[dict]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def _per_shape(rows: list[dict], name: str) -> dict[str, float]:
    by: dict[str, list[float]] = {}
    for r in rows:
        if r["method"] == name:
            by.setdefault(r["shape"], []).append(float(r["sea_mm2"]))
    return {s: float(np.mean(v)) for s, v in by.items()}


def _committed_kernel(out: Path, kind: str = "seds") -> str:
    """The kernel the committed models (``models/<kind>``) were trained under (metadata), if recorded."""
    from rds_gym import persistence

    for path in sorted((out / "models" / kind).rglob("*.npz"))[:1]:
        meta = persistence.read_header(path).get("metadata", {})
        return str(meta.get("blas_kernel", "kernel not recorded"))
    return "kernel not recorded"


TABLE_LABELS = {"I": "Table I", "III": "Table III", "readings": "gp-readings' 1:10:1000 rows"}


def summary_markdown(
    out: Path, elapsed: float = float("nan"), tables: tuple[str, ...] = TABLES, label: str = ""
) -> str:
    """``retrain.md``: :func:`table1_markdown`, :func:`table3_markdown` and :func:`readings_markdown`,
    and the time of each last run: this one's (``elapsed``, if finite) and those the existing
    ``retrain.md`` records for other tables or kernels."""
    text = "# Tables I and III under a re-train: the band across BLAS kernels\n"
    text += table1_markdown(out) + table3_markdown(out) + readings_markdown(out)
    lines = []
    old = Path(out) / "retrain.md"
    if old.is_file():
        lines = [x for x in old.read_text().splitlines() if x.startswith("Last run (")]
    if np.isfinite(elapsed):
        which = " and ".join(TABLE_LABELS[t] for t in tables)
        head = f"Last run ({label or 'this kernel'}: {which}, re-trained"
        lines = [x for x in lines if not x.startswith(head)]
        lines.append(f"{head} and re-scored): {elapsed:.0f} s.")
    if lines:
        text += "\n" + "\n\n".join(lines) + "\n"
    return text


def _runs(out: Path, committed: str, run_dir: Path) -> dict[str, list[dict]]:
    runs: dict[str, list[dict]] = {}
    ref_path = out / committed
    if ref_path.is_file():
        runs[f"committed ({committed}, {_committed_kernel(out)})"] = _read(ref_path)
    for path in sorted(run_dir.glob("*.csv")):
        runs[path.stem] = _read(path)
    return runs


def _row_stats(runs: dict[str, list[dict]], name: str) -> dict[str, dict[str, tuple[float, float, float]]]:
    stats = {}
    for label, rows in runs.items():
        sel = [r for r in rows if r["method"] == name]
        if sel:
            stats[label] = {k: metrics.summary([float(r[k]) for r in sel]) for k in KEYS}
    return stats


def median_bands(out: Path) -> dict[str, dict[str, tuple[float, float, int]]]:
    """Per row of Table I (``accuracy.csv`` and ``retrain/*.csv``) and of ``gp_readings.csv`` (and
    ``retrain/readings/*.csv``): ``{key: (lowest median, highest median, runs)}`` over the committed run
    and every re-train / re-score found, for ``sea_mm2`` and ``vrmse_mm_s``."""
    out = Path(out)
    bands: dict[str, dict[str, tuple[float, float, int]]] = {}
    for committed, run_dir, names in (
        ("accuracy.csv", out / "retrain", ROWS),
        ("gp_readings.csv", out / "retrain" / "readings", READING_ROWS),
    ):
        runs = _runs(out, committed, run_dir)
        for name in names:
            stats = _row_stats(runs, name)
            if stats:
                medians = {k: [st[k][0] for st in stats.values()] for k in KEYS}
                bands[name] = {k: (min(v), max(v), len(v)) for k, v in medians.items()}
    return bands


def table1_markdown(out: Path) -> str:
    """The Table I part: ``accuracy.csv`` (the committed run) against every ``retrain/*.csv`` in ``out``."""
    text = "\n## Table I (every row re-fitted)\n\n"
    return (
        text
        + _table_markdown(_runs(out, "accuracy.csv", out / "retrain"), ROWS)
        + (
            "\nRuns: `<kernel>` re-trains every row (SEDS, the GP hyper-parameters, the DMP's weights) under "
            "that OpenBLAS kernel; `<kernel>-rescored` loads the committed SEDS models (models/seds) and "
            "re-fits only the GP, for the rows on that SEDS. "
            "Everything else is the protocol of accuracy.md.\n"
        )
    )


def readings_markdown(out: Path) -> str:
    """The part of ``retrain.md`` for ``gp_readings.md``'s rows: ``gp_readings.csv`` (committed)
    against every ``retrain/readings/*.csv``."""
    runs = _runs(out, "gp_readings.csv", out / "retrain" / "readings")
    if len(runs) < 2:
        return ""
    text = "\n## Table I's GP readings and the authors' sub-sampling (gp_readings.md's rows)\n\n"
    return (
        text
        + _table_markdown(runs, READING_ROWS)
        + (
            "\nRuns: `<kernel>` (`--tables readings`) re-trains the rows on the authors' 1:10:1000 (their "
            "SEDS trained on those samples plus the last, and the GP) under that OpenBLAS kernel; the "
            "committed run loads the committed SEDS models (models/seds_1to10). The GP-reading rows rest "
            "on the committed SEDS (models/seds), whose band is Table I's above; they are not re-run.\n"
        )
    )


def _table_markdown(runs: dict[str, list[dict]], names: tuple[str, ...]) -> str:
    if not runs:
        return "No run found.\n"
    ref_label = next((k for k in runs if k.startswith("committed")), "")
    ref = runs.get(ref_label)
    table, bands = [], []
    for name in names:
        stats = _row_stats(runs, name)
        for label, st in stats.items():
            moved = ""
            if ref is not None and label != ref_label:
                a, b = _per_shape(ref, name), _per_shape(runs[label], name)
                common = sorted(set(a) & set(b))
                n = sum(abs(b[s] - a[s]) > MOVED * max(abs(a[s]), 1e-12) for s in common)
                moved = f"{n} / {len(common)}"
            sea, vr = st["sea_mm2"], st["vrmse_mm_s"]
            table.append(
                [name, label, " / ".join(f"{v:.0f}" for v in sea), " / ".join(f"{v:.2f}" for v in vr), moved]
            )
        if len(stats) > 1:
            cells = [name]
            for k, digits in (("sea_mm2", 0), ("vrmse_mm_s", 2)):
                for q in range(3):
                    vals = [st[k][q] for st in stats.values()]
                    cells.append(f"{min(vals):.{digits}f}–{max(vals):.{digits}f}")
            bands.append(cells)
    text = markdown_table(
        [
            "row",
            "run",
            "SEA [mm²] Me / Q10 / Q90",
            "V_rmse [mm/s] Me / Q10 / Q90",
            f"shapes whose SEA moved > {100 * MOVED:g} % vs committed",
        ],
        table,
    )
    if bands:
        text += "\n**The band** (min–max over the runs above, the committed one included):\n\n"
        text += markdown_table(
            ["row", "SEA Me", "SEA Q10", "SEA Q90", "V_rmse Me", "V_rmse Q10", "V_rmse Q90"], bands
        )
    return text


def _per_reproduction(rows: list[dict], case: int) -> dict[tuple[str, str], float]:
    return {
        (str(r["motion_set"]), str(r["motion"])): float(r["sea_mm2"])
        for r in rows
        if int(r["case"]) == case
        and str(r.get("record", "reproduction")) == "reproduction"
        and str(r.get("primary", "True")) == "True"
    }


def table3_markdown(out: Path) -> str:
    """The Table III part of ``retrain.md``: committed ``multimodel.csv`` against ``retrain/table3/*.csv``."""
    runs: dict[str, dict[int, dict[tuple[str, str], float]]] = {}
    ref_path = out / "multimodel.csv"
    if ref_path.is_file():
        rows = _read(ref_path)
        runs[f"committed (multimodel.csv, {_committed_kernel(out, 'clf')})"] = {
            c: _per_reproduction(rows, c) for c in TABLE_III_CASES
        }
    for path in sorted((out / "retrain" / "table3").glob("*.csv")):
        rows = _read(path)
        runs[path.stem] = {c: _per_reproduction(rows, c) for c in TABLE_III_CASES}
    text = "\n## Table III (CLF-DM's CLF re-learned)\n\n"
    if not runs:
        return text + "No run found.\n"
    ref_label = next((k for k in runs if k.startswith("committed")), "")
    table, bands = [], []
    for case in TABLE_III_CASES:
        name = f"{case}: {table_iii.CASE_NAMES[case]}"
        stats = {}
        for label, by_case in runs.items():
            vals = by_case[case]
            if not vals:
                continue
            stats[label] = metrics.summary(list(vals.values()))
            moved = ""
            if ref_label in runs and label != ref_label:
                a, b = runs[ref_label][case], vals
                common = sorted(set(a) & set(b))
                n = sum(abs(b[k] - a[k]) > MOVED * max(abs(a[k]), 1e-12) for k in common)
                moved = f"{n} / {len(common)}"
            table.append([name, label, " / ".join(f"{v:.1f}" for v in stats[label]), moved])
        if len(stats) > 1:
            bands.append(
                [name]
                + [
                    f"{min(st[q] for st in stats.values()):.1f}–{max(st[q] for st in stats.values()):.1f}"
                    for q in range(3)
                ]  # fmt: skip
            )
    text += markdown_table(
        ["case", "run", "SEA [mm²] Me / Q10 / Q90", f"reproductions whose SEA moved > {100 * MOVED:g} %"],
        table,
    )
    if bands:
        text += "\n**The band** (min–max over the runs above, the committed one included):\n\n"
        text += markdown_table(["case", "SEA Me", "SEA Q10", "SEA Q90"], bands)
    text += (
        "\nRuns: `<kernel>` re-learns every CLF (4 sets: the initial one and case 2's re-trainings) under "
        "that OpenBLAS kernel; `<kernel>-rescored` loads the committed CLFs (models/clf) and re-fits only "
        "the GPs (fixed hyper-parameters) and case 3's RDS. Protocol of multimodel.md, c̄ = "
        f"{table_iii.C_BAR:g} mm/s only.\n"
    )
    return text
