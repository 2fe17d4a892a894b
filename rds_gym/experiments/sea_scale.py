"""Table III's SEA scale, and how much the SEA code itself moves Table I:
``rds-gym reproduce sea-scale`` -> ``sea_scale.{csv,md}`` (committed models, nothing retrained).

The paper's Table III gives SEA medians of 1.54-1.69 "mm²" for the multi-model motions, ours
(``multimodel.md``) are about 5x that, while the same metric reproduces the paper's Table I in mm²
without any normalisation. The candidate normalisations, and the rule that one of them "explains" the
paper's numbers, were fixed here before any of them was computed:

* ``SEA [mm²]`` -- the paper's SEA (``metrics.swept_error_area``: the reproduction re-sampled along its
  path to the demonstration's ``T_d = 100`` samples), as ``multimodel.md``;
* ``SEA / (T_d - 1) [mm²]`` -- the per-sample mean of the swept area (one tetragon per step);
* ``SEA / T_d [mm²]`` -- the area divided by the number of samples N;
* ``SEA / L [mm]`` -- divided by the demonstration's path length (the mean width of the error band);
* ``SEA [cm²]`` -- the same area in cm² (÷ 100; for ``T_d = 100`` numerically equal to ``SEA / T_d``);
* ``included area [mm]`` -- the authors' ``Lib/getIncludedArea.m`` (``matteosaveriano/RDS``): walking the
  reproduction (at its own integration steps) by the demonstration's arc lengths, the sum of the
  distances between each demonstrated point and the reproduction point reached (a length, not an area);
* ``included area / N [mm]`` -- the same divided by the demonstration's N points (the mean distance).

Two more, added after ``multimodel.md`` had already shown their medians (so not blind; they complete
the table): ``SEA − floor [mm²]``, the SEA less the SEA a perfect reproduction scores (the
1000-sample demonstration against its 100-sample version, ``sea_floor_mm2`` of ``multimodel.csv``),
and the floor-free ``shape error [mm²]`` (both paths re-sampled along their arc length).

A normalisation explains the paper's Table III if the medians of all three cases are within 10 % of
the paper's (1.69, 1.54, 1.56). The cases are ``multimodel.md``'s (the committed CLFs; case 3 at the
paper's c̄ = 10 mm/s).

Table I, the SEA code: the rows ``Linear+RDS, ML`` and ``SEDS+RDS, ML`` (the paper's maximum
likelihood; committed SEDS) re-scored with (a) each tetragon's area taken as the area of its convex
hull (instead of the two triangles of the split along a diagonal, which differ only for non-convex or
self-crossing tetragons), and (b) the reproduction scored against the 1000-sample demonstration (the
reproduction re-sampled to 1000 points) instead of its 100-sample version.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rds_gym import metrics
from rds_gym.data import lasa

COMMAND = "rds-gym reproduce sea-scale"
DEFAULT_MODELS = Path("results/paper/models")
TOLERANCE = 0.10
TABLE_I_ROWS = ("Linear+RDS, ML", "SEDS+RDS, ML")
NORMALISATIONS = (
    ("sea_mm2", "SEA [mm²]"),
    ("sea_per_step_mm2", "SEA / (T_d − 1) [mm²]"),
    ("sea_per_sample_mm2", "SEA / T_d [mm²]"),
    ("sea_per_length_mm", "SEA / path length [mm]"),
    ("sea_cm2", "SEA [cm²]"),
    ("included_area_mm", "authors' getIncludedArea [mm]"),
    ("included_area_per_sample_mm", "getIncludedArea / N [mm]"),
    ("sea_above_floor_mm2", "SEA − a perfect reproduction's SEA [mm²] ¹"),
    ("shape_error_mm2", "shape error, floor-free [mm²] ¹"),
)


def included_area(reproduction: np.ndarray, demonstration: np.ndarray) -> float:
    """The authors' ``getIncludedArea(xReal, xDemo)`` (``Lib/getIncludedArea.m``), 0-based.

    ``reproduction`` ``(T, d)`` at its own steps, ``demonstration`` ``(N, d)``. Starting from the
    common start, for each next demonstrated point the walk along the reproduction advances until it
    is at least that demonstration segment's length from the last point reached (never beyond index
    ``T - 3``, as the MATLAB's ``(lastInd+i) < T-2`` with 1-based indices); the distances between the
    demonstrated points and the points reached are summed (mm).
    """
    x_real = np.asarray(reproduction, dtype=float)
    x_demo = np.asarray(demonstration, dtype=float)
    T, N = x_real.shape[0], x_demo.shape[0]
    area = float(np.linalg.norm(x_demo[0] - x_real[0]))
    last = 0  # MATLAB lastInd = 1
    for k in range(1, N):
        arc = float(np.linalg.norm(x_demo[k] - x_demo[k - 1]))
        i = 1
        # MATLAB: while (lastInd+i) < T-2 && norm(xReal(:,lastInd+i) - xReal(:,lastInd)) < arcLen
        while (last + 1 + i) < T - 2 and np.linalg.norm(x_real[last + i] - x_real[last]) < arc:
            i += 1
        last = min(last + i, T - 1)
        area += float(np.linalg.norm(x_demo[k] - x_real[last]))
    return area


def _hull_area(pts: np.ndarray) -> float:
    """Area of the convex hull of a few 2-D points (monotone chain, then the shoelace formula)."""
    p = sorted(map(tuple, pts))

    def cross(o: tuple, a: tuple, b: tuple) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple] = []
    for q in p:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    upper: list[tuple] = []
    for q in reversed(p):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    hull = np.array(lower[:-1] + upper[:-1])
    if len(hull) < 3:
        return 0.0
    x, y = hull[:, 0], hull[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def sea_convex_hull(reproduction: np.ndarray, demonstration: np.ndarray) -> float:
    """SEA with each tetragon's area taken as its convex hull's (2-D; the reproduction re-sampled
    along its path to the demonstration's samples, as :func:`rds_gym.metrics.swept_error_area`)."""
    xd = np.asarray(demonstration, dtype=float)
    xe = metrics.resample_path(np.asarray(reproduction, dtype=float), xd.shape[0])
    if xd.shape[1] != 2:
        raise ValueError(f"the convex-hull SEA is 2-D only, got d={xd.shape[1]}")
    return float(
        sum(_hull_area(np.stack([xe[t], xe[t + 1], xd[t + 1], xd[t]])) for t in range(xd.shape[0] - 1))
    )


def scale_row(path: np.ndarray, demo: np.ndarray) -> dict[str, float]:
    """Every normalisation of :data:`NORMALISATIONS` of one reproduction against its demonstration."""
    sea = metrics.swept_error_area(path, demo)
    n = demo.shape[0]
    length = float(np.sum(np.linalg.norm(np.diff(demo, axis=0), axis=1)))
    inc = included_area(path, demo)
    return {
        "sea_mm2": sea,
        "sea_per_step_mm2": sea / (n - 1),
        "sea_per_sample_mm2": sea / n,
        "sea_per_length_mm": sea / length,
        "sea_cm2": sea / 100.0,
        "included_area_mm": inc,
        "included_area_per_sample_mm": inc / n,
    }


def table_iii_rows(name: str, models: Path) -> list[dict]:
    """The three cases of ``multimodel.md`` on set ``name`` (committed CLFs), every normalisation."""
    from rds_gym.experiments import multimodel

    res = multimodel.run_set(name, clfs=multimodel.load_clfs(models, name), c_bar_sensitivity=())
    mm = {(r["case"], r["motion"]): r for r in res.rows if r["record"] == "reproduction" and r["primary"]}
    rows = []
    for case in (1, 2, 3):
        for j, (demo, path) in enumerate(zip(res.demos, res.cases[case].paths, strict=True)):
            ref = mm[(case, j)]
            rows.append({"table": "III", "row": f"case {case}", "set_or_shape": name, "motion_or_demo": j,
                         **scale_row(path, demo.pos),
                         "sea_above_floor_mm2": float(ref["sea_mm2"]) - float(ref["sea_floor_mm2"]),
                         "shape_error_mm2": float(ref["shape_error_mm2"])})  # fmt: skip
    return rows


def table_i_rows(shape: str, models: Path) -> list[dict]:
    """Table I's ML rows on ``shape`` (committed SEDS): the SEA, its convex-hull variant and the SEA
    against the 1000-sample demonstration."""
    from rds_gym.experiments import accuracy, table_i

    results, _ = accuracy.shape_rows(shape, tuple(table_i.row_spec(r) for r in TABLE_I_ROWS), models=models)
    refs = accuracy.reference_demos(shape)
    full = lasa.load(shape).demos[: accuracy.PROTOCOL.n_demos]
    rows = []
    for res in results:
        for j, (path, ref, whole) in enumerate(zip(res.paths, refs, full, strict=True)):
            rows.append({
                "table": "I", "row": res.method, "set_or_shape": shape, "motion_or_demo": j,
                "sea_mm2": metrics.swept_error_area(path, ref.pos),
                "sea_convex_hull_mm2": sea_convex_hull(path, ref.pos),
                "sea_full_demo_mm2": metrics.swept_error_area(path, whole.pos),
            })  # fmt: skip
    return rows


def _job(args: tuple[str, str, Path]) -> list[dict]:
    kind, name, models = args
    return table_iii_rows(name, models) if kind == "III" else table_i_rows(name, models)


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    figures: bool = True,
    models: Path | None = None,
    workers: int | None = None,
) -> list[dict]:
    """``sea_scale.csv`` / ``.md`` in ``out`` from the committed models (``models``, default
    :data:`DEFAULT_MODELS`): Table III's four sets, Table I's ML rows on ``shapes``. (No figures.)"""
    from rds_gym.experiments.io import write_csv, write_markdown
    from rds_gym.experiments.parallel import parallel_map, wall_time

    models = DEFAULT_MODELS if models is None else Path(models)
    if not (models / "clf").is_dir() or not (models / "seds").is_dir():
        raise FileNotFoundError(f"no committed CLF / SEDS models under {models} (need clf/ and seds/)")
    jobs = [("III", n, models) for n in lasa.MULTI_NAMES] + [("I", s, models) for s in shapes]
    t0 = time.perf_counter()
    parts = parallel_map(_job, jobs, workers=workers, label="sea-scale")
    elapsed = time.perf_counter() - t0
    keys = ["table", "row", "set_or_shape", "motion_or_demo", *(k for k, _ in NORMALISATIONS),
            "sea_convex_hull_mm2", "sea_full_demo_mm2"]  # fmt: skip
    rows = [{k: r.get(k, "") for k in keys} for p in parts for r in p]
    write_csv(rows, Path(out) / "sea_scale.csv")
    text = report(rows, len(shapes), wall_time(elapsed, workers))
    write_markdown(
        text,
        Path(out) / "sea_scale.md",
        COMMAND + ("" if models == DEFAULT_MODELS else f" --models {models}"),
    )
    return rows


def _num(rows: Sequence[dict], key: str) -> list[float]:
    return [float(r[key]) for r in rows]


def report(rows: Sequence[dict], n_shapes: int, cost: str) -> str:
    """``sea_scale.md`` from :func:`run`'s rows."""
    from rds_gym.experiments.io import markdown_table
    from rds_gym.experiments.multimodel_report import PAPER_TABLE_III

    paper = {c: PAPER_TABLE_III[c][2][0] for c in (1, 2, 3)}
    t3 = [r for r in rows if r["table"] == "III"]
    table, explains = [], []
    for key, label in NORMALISATIONS:
        cells, ok = [label], True
        for c in (1, 2, 3):
            me, q10, q90 = metrics.summary(_num([r for r in t3 if r["row"] == f"case {c}"], key))
            rel = me / paper[c] - 1
            ok &= abs(rel) <= TOLERANCE
            cells.append(f"{me:.3g} / {q10:.3g} / {q90:.3g} ({100 * rel:+.0f} %)")
        cells.append("yes" if ok else "no")
        if ok:
            explains.append(label)
        table.append(cells)
    table.append(
        ["paper (Table III)", *(" / ".join(f"{v:g}" for v in PAPER_TABLE_III[c][2]) for c in (1, 2, 3)), ""]
    )
    verdict = (
        f"The normalisation(s) {', '.join(explains)} bring all three medians within 10 % of the paper's."
        if explains
        else "None of these normalisations brings all three medians within 10 % of the paper's: the scale of "
        "the paper's Table III stays unexplained."
    )
    t1 = [r for r in rows if r["table"] == "I"]
    t1_table = []
    for name in TABLE_I_ROWS:
        sel = [r for r in t1 if r["row"] == name]
        if not sel:
            continue
        base = np.array(_num(sel, "sea_mm2"))
        cells = [name, " / ".join(f"{v:.0f}" for v in metrics.summary(base))]
        for key in ("sea_convex_hull_mm2", "sea_full_demo_mm2"):
            v = np.array(_num(sel, key))
            med = metrics.summary(v)
            per = np.abs(v / base - 1)
            shift = 100 * (med[0] / metrics.summary(base)[0] - 1)
            cells.append(
                f"{' / '.join(f'{x:.0f}' for x in med)} (median {shift:+.1f} %; per reproduction: median "
                f"absolute change {100 * np.median(per):.1f} %, largest {100 * per.max():.1f} %)"
            )
        t1_table.append(cells)
    lines = [
        "# The SEA's scale: Table III's normalisation, and Table I's SEA code",
        "",
        "## Table III (multi-model motions): candidate normalisations",
        "",
        "The three cases of `multimodel.md` (committed CLFs, case 3 at c̄ = 10 mm/s), 9 motions over the "
        "4 sets, each against its 100-sample demonstration. Cells: Me / Q10 / Q90 (median vs the paper's).",
        "",
        markdown_table(
            [
                "normalisation",
                "case 1 (initial CLF)",
                "case 2 (CLF re-trained)",
                "case 3 (+ RDS)",
                "all three medians within 10 %",
            ],
            table,
        ),  # fmt: skip
        "",
        "¹ Added after `multimodel.md` had shown their medians (not blind).",
        "",
        verdict + " The rule (fixed before computing): all three case medians within 10 % of 1.69 / 1.54 / "
        "1.56. Table I's SEA matches the paper's in mm² without any normalisation (`accuracy.md`), so a "
        "normalisation that held for Table III alone would also leave the two tables inconsistent.",
        "",
        "## Table I: what the SEA code changes",
        "",
        f"The ML rows on {n_shapes} shapes (committed SEDS, 3 reproductions each), the SEA of `accuracy.md` "
        "(tetragons split along a diagonal, against the 100-sample demonstration) beside each tetragon's "
        "convex-hull area, and the SEA against the 1000-sample demonstration (Me / Q10 / Q90, mm²).",
        "",
        markdown_table(
            ["row", "SEA (accuracy.md)", "convex-hull tetragons", "against the 1000-sample demonstration"],
            t1_table,
        ),  # fmt: skip
        "",
        f"{cost}.",
    ]
    return "\n".join(lines) + "\n"
