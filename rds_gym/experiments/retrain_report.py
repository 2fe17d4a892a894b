"""The report of ``rds-gym reproduce retrain``: ``retrain.md`` from the run files found (the committed
``accuracy.csv``, ``multimodel.csv`` and ``gp_readings.csv`` against ``retrain/*.csv``,
``retrain/table3/*.csv`` and ``retrain/readings/*.csv``), and :func:`median_bands`, the band of each
row's medians that ``gp_readings.md`` shows beside its rows. The runs themselves:
:mod:`rds_gym.experiments.retrain`.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from rds_gym import metrics
from rds_gym.experiments import table_i, table_iii
from rds_gym.experiments.io import markdown_table

COMMAND = "OPENBLAS_CORETYPE=<kernel> rds-gym reproduce retrain"
ROWS = tuple(r.name for r in table_i.TABLE_ROWS)
"""The rows re-trained: every row of Table I (those that cannot run here, the authors' rows without
``RDS_GYM_AUTHORS_DIR``, are left out). A row whose training has no optimiser (the authors' fixed GP,
the authors' shipped SEDS alone) is re-run too: that it does not move is a measurement, not an
assumption."""
READING_ROWS = tuple(r.name for r in table_i.READING_ROWS)
TABLE_III_CASES = (1, 2, 3)
"""Table III's rows (table_iii.CASE_NAMES): every one rests on a learned CLF."""
KEYS = ("sea_mm2", "vrmse_mm_s")
MOVED = 0.01  # a shape "moved" when its mean SEA over the 3 reproductions changed by more than 1 %
TABLES = ("I", "III", "readings")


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
