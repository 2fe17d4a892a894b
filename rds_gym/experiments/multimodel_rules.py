"""Table III under the readings of its update rules that the paper leaves open (issue 34).

Each reading is fixed here, from the paper's text and the authors' MATLAB code, before it is scored;
none is chosen by its SEA or by its kept fraction. The CLFs are those of ``rds-gym reproduce
multimodel`` (``--models results/paper/models``: the committed ones, no CLF training), so only the
rules below differ from ``multimodel.md``.

Case 1 (initial CLF, ``f_orig`` updated), two readings of "f_orig is incrementally updated as
proposed in Sec. III-C":

* ``every point``: each new motion's 100 points are added to ``f_orig``'s GP (``multimodel.md``);
* ``sparse``: the Sec. III-C rule, Eq. (cost), on ``f_orig``'s GP with the paper's c̄ = 0.01 m/s
  (10 mm/s): a point is added only if the GP's mean misses its velocity by more than c̄.

Case 3 (initial CLF + RDS), two rules for the first point offered to RDS's *empty* GP:

* ``threshold``: Eq. (cost) with the empty GP's prediction 0, i.e. kept only if its target
  ``|xdot - f(x)| > c̄`` (``multimodel.md``);
* ``always``: the authors' MATLAB: the first point of an empty GP is always kept;

each at c̄ = 3, 5 and 10 mm/s (10: the paper's 0.01 m/s; 3 and 5 as in ``multimodel.md``).

The fraction of points kept, two readings of the paper's "uses from 45 % to 65 % of the points to
encode the motion":

* ``new motions``: the points RDS (case 3) or the sparse GP (case 1) keeps of each new motion's 100,
  one value per increment (``multimodel.md``'s reading);
* ``with the first motion``: per set, counting the first motion's 100 points too (they are all in
  ``f_orig``'s GP, which encodes the motion together with RDS): ``(100 + kept) / (100 + offered)``.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import metrics, validation
from rds_gym.data import lasa
from rds_gym.ds.clfdm import CLFDM
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.experiments.multimodel import _reproduce, first_demonstrations, load_clfs
from rds_gym.experiments.multimodel_report import PAPER_KEPT, PAPER_TABLE_III
from rds_gym.experiments.table_iii import C_BAR, GP_PARAMS, N_COMPONENTS, T_F
from rds_gym.generators.clfdm_rds import CLFDMRDS

COMMAND = "rds-gym reproduce multimodel-rules --models results/paper/models"
C_BARS = (3.0, 5.0, C_BAR)  # mm/s
CASE1_READINGS = ("every point", "sparse")
FIRST_POINT_RULES = ("threshold", "always")


def variants() -> list[tuple[int, str, float | None]]:
    """``(case, rule, c̄)`` of every reading, in the order of the report."""
    out: list[tuple[int, str, float | None]] = [(1, "every point", None), (1, "sparse", C_BAR)]
    out += [(3, rule, c) for c in C_BARS for rule in FIRST_POINT_RULES]
    return out


def run_set(name: str, clfs: dict | None = None, n_restarts: int = 3) -> list[dict]:
    """Every reading of :func:`variants` on one set; rows for ``multimodel_rules.csv``."""
    demos, indices = first_demonstrations(name)
    clf_params: dict[str, Any] = {**GP_PARAMS, "n_components": N_COMPONENTS, "n_restarts": n_restarts}
    initial = CLFDM(**clf_params).fit(demos[0], clf=None if clfs is None else clfs[1])
    n_first = demos[0].n_samples
    rows = []
    for case, rule, c in variants():
        kept: list[tuple[int, int]] = []
        model: Any
        if case == 1:
            model = copy.deepcopy(initial)
            model.gpds_.c_bar = 0.0 if rule == "every point" else float(c)  # type: ignore[arg-type]
            for demo in demos[1:]:
                model.partial_fit(demo)
                kept.append((model.gpds_.n_kept_, model.gpds_.n_offered_))
        else:
            model = CLFDMRDS.on_base(copy.deepcopy(initial), {**GP_PARAMS, "t_f": T_F, "c_bar": c})
            for demo in demos[1:]:
                model.partial_fit(demo, first_point=rule)
                kept.append((model.n_kept_, model.n_offered_))
        paths, converged = _reproduce(model, demos)
        common = {"motion_set": name, "case": case, "rule": rule, "c_bar_mm_s": c}
        for j, (demo, path) in enumerate(zip(demos, paths, strict=True)):
            rows.append(
                {
                    **common,
                    "record": "reproduction",
                    "motion": j,
                    "demo_index": indices[j],
                    "sea_mm2": metrics.swept_error_area(path, demo.pos),
                    "converged": bool(converged[j]),
                    "points_kept": None,
                    "points_offered": None,
                    "first_motion_points": None,
                }
            )
        for k, (n_kept, n_offered) in enumerate(kept):
            rows.append(
                {
                    **common,
                    "record": "update",
                    "motion": k + 1,
                    "demo_index": indices[k + 1],
                    "sea_mm2": None,
                    "converged": None,
                    "points_kept": n_kept,
                    "points_offered": n_offered,
                    "first_motion_points": n_first,
                }
            )
    return rows


def _sel(rows: Sequence[dict], record: str, case: int, rule: str, c: float | None) -> list[dict]:
    return [r for r in rows if r["record"] == record and r["case"] == case and r["rule"] == rule
            and r["c_bar_mm_s"] == c]  # fmt: skip


def kept_readings(rows: Sequence[dict], case: int, rule: str, c: float | None) -> tuple[list[float], dict]:
    """The two readings of the kept fraction (%): per increment (new motions), per set (with the first)."""
    upd = _sel(rows, "update", case, rule, c)
    per_increment = [100 * r["points_kept"] / r["points_offered"] for r in upd]
    per_set = {}
    for name in dict.fromkeys(r["motion_set"] for r in upd):
        mine = [r for r in upd if r["motion_set"] == name]
        first = mine[0]["first_motion_points"]
        kept = first + sum(r["points_kept"] for r in mine)
        offered = first + sum(r["points_offered"] for r in mine)
        per_set[name] = 100 * kept / offered
    return per_increment, per_set


def _in_paper(values: Sequence[float]) -> str:
    lo, hi = PAPER_KEPT
    inside = sum(lo <= v <= hi for v in values)
    return f"{inside} of {len(values)}"


def summary_markdown(rows: Sequence[dict], names: Sequence[str], models: Path | None, elapsed: float) -> str:
    doc = (__doc__ or "").split("\n\n", 1)[1]
    text = "# Table III under the open readings of its update rules\n\n" + doc.strip() + "\n\n"
    table = []
    for case, rule, c in variants():
        rep = _sel(rows, "reproduction", case, rule, c)
        med, q10, q90 = metrics.summary([r["sea_mm2"] for r in rep])
        inc, per_set = kept_readings(rows, case, rule, c)
        label = f"{case} {rule}" + ("" if c is None else f", c̄ = {c:g} mm/s")
        if case == 1 and rule == "every point":
            inc_txt, set_txt, ins = "100 % (every point)", "100 %", "–"
        else:
            band = f"{PAPER_KEPT[0]}–{PAPER_KEPT[1]} %"
            inc_txt = f"{min(inc):.0f}–{max(inc):.0f} % ({_in_paper(inc)} increments in {band})"
            set_txt = " / ".join(f"{v:.0f}" for v in per_set.values()) + " %"
            ins = _in_paper(list(per_set.values()))
        table.append([label, f"{med:.1f} / {q10:.1f} / {q90:.1f}", inc_txt, set_txt, ins,
                      f"{sum(bool(r['converged']) for r in rep)}/{len(rep)}"])  # fmt: skip
    text += markdown_table(
        [
            "case, rule",
            "SEA [mm²] (Me / Q10 / Q90)",
            "kept: new motions (per increment)",
            f"kept: with the first motion ({', '.join(n.replace('Multi_Models_', 'MM') for n in names)})",
            f"sets in the paper's {PAPER_KEPT[0]}–{PAPER_KEPT[1]} %",
            "converged",
        ],
        table,
    )
    p = {c: PAPER_TABLE_III[c][2] for c in (1, 3)}
    text += (
        f"\nPaper: case 1 {' / '.join(f'{v:g}' for v in p[1])} mm², case 3 "
        f"{' / '.join(f'{v:g}' for v in p[3])} mm², {PAPER_KEPT[0]}–{PAPER_KEPT[1]} % of the points "
        f"kept. {len(names)} set(s); CLFs "
        + (f"loaded from {models}/clf (the committed ones)" if models is not None else "learned here")
        + f"; wall time {elapsed:.0f} s.\n"
    )
    return text


def run(
    out: Path,
    figures: bool = True,
    names: Sequence[str] = lasa.MULTI_NAMES,
    models: Path | None = None,
) -> list[dict]:
    """Every reading on ``names``: ``multimodel_rules.csv`` and ``.md`` in ``out`` (no figure)."""
    del figures
    names = tuple(validation.choice("names", n, list(lasa.MULTI_NAMES)) for n in names)
    models = None if models is None else Path(models)
    t0 = time.perf_counter()
    rows = []
    for name in names:
        rows += run_set(name, None if models is None else load_clfs(models, name))
    elapsed = time.perf_counter() - t0
    write_csv(rows, Path(out) / "multimodel_rules.csv")
    text = summary_markdown(rows, names, models, elapsed)
    write_markdown(text, Path(out) / "multimodel_rules.md", COMMAND if models else COMMAND.split(" --")[0])
    return rows


def committed_reading_matches(rows: Sequence[dict], committed: Sequence[dict]) -> bool:
    """Whether the ``every point`` / ``threshold`` readings reproduce ``multimodel.csv``'s SEA (a check)."""
    ok = True
    for case, rule, c in ((1, "every point", None), (3, "threshold", C_BAR)):
        mine = {
            (r["motion_set"], r["motion"]): r["sea_mm2"] for r in _sel(rows, "reproduction", case, rule, c)
        }
        for r in committed:
            if r["record"] == "reproduction" and int(r["case"]) == case and r["primary"] == "True":
                key = (r["motion_set"], int(r["motion"]))
                if key in mine:
                    ok &= bool(np.isclose(mine[key], float(r["sea_mm2"]), rtol=1e-5))
    return ok
