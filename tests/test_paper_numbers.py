"""The committed paper numbers are checkable: re-scored from the committed models they are the CSVs'
numbers, and the README quotes the paper and the CSVs as they are.

* Table I (``results/paper/accuracy.csv``): a few (row, shape) pairs re-scored from the committed SEDS
  models (``results/paper/models/seds``) equal the CSV to its printed precision (6 significant digits,
  plus 1e-6 relative for another BLAS kernel's rounding).
* Table III (``results/paper/multimodel.csv``): one set re-scored from its committed CLFs.
* Equilibria (``results/paper/equilibria.csv``): the survey of one shape equals its row.
* README: every number it attributes to the paper equals the paper's tables in the code
  (:data:`rds_gym.experiments.table_i.PAPER_TABLE_I`,
  :data:`rds_gym.experiments.multimodel_report.PAPER_TABLE_III`, ``PAPER_KEPT``,
  :data:`rds_gym.experiments.highdim.PAPER_POINTS_KEPT`),
  and its kept fractions of Table III are those of ``multimodel.csv``.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np
import pytest

from rds_gym.experiments import accuracy, equilibria, highdim, multimodel, multimodel_report, table_i

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results" / "paper"
MODELS = RESULTS / "models"
README = ROOT / "README.md"
PAGES = (README, ROOT / "docs" / "paper.md")
"""The user-facing pages that quote the paper: the README and the docs site's paper page."""


def _csv(name: str) -> list[dict[str, str]]:
    with (RESULTS / name).open() as fh:
        return list(csv.DictReader(fh))


def _as_printed(value: float, printed: str) -> None:
    """``value`` is the CSV's ``printed`` number (``%.6g``) up to its last digit, 1e-6 relative slack."""
    p = float(printed)
    if math.isnan(p):
        assert math.isnan(value), f"{value} != {printed}"
        return
    half_digit = 0.5 * 10 ** (math.floor(math.log10(abs(p))) - 5) if p else 0.0
    assert abs(value - p) <= half_digit + 1e-6 * abs(p), f"{value!r} is not the committed {printed}"


# -- re-scoring from the committed models ---------------------------------------------------------------
RESCORED = (
    ("Line", ("SEDS", "SEDS+RDS, authors' GP", "Linear+RDS, authors' GP")),
    ("Angle", ("SEDS", "SEDS+RDS, ML")),
)
SCORES = (
    "sea_mm2", "sea_arrival_mm2", "shape_error_mm2", "vrmse_mm_s", "vrmse_heldout_mm_s", "final_error_mm",
)  # fmt: skip


@pytest.mark.numerics
@pytest.mark.parametrize(("shape", "rows"), RESCORED)
def test_table_i_rows_rescored_from_the_committed_models_are_the_committed_rows(shape, rows):
    committed = {(r["method"], int(r["demo"])): r for r in _csv("accuracy.csv") if r["shape"] == shape}
    results, _ = accuracy.shape_rows(shape, tuple(table_i.row_spec(r) for r in rows), models=MODELS)
    n = 0
    for res in results:
        for row in res.rows:
            ref = committed[(row["method"], row["demo"])]
            for key in SCORES:
                _as_printed(row[key], ref[key])
            n += 1
    assert n == 3 * len(rows)


@pytest.mark.numerics
def test_table_iii_set_rescored_from_the_committed_clfs_is_the_committed_set():
    name = "Multi_Models_2"
    res = multimodel.run_set(name, clfs=multimodel.load_clfs(MODELS, name), c_bar_sensitivity=())
    committed = {
        (int(r["case"]), int(r["motion"])): r
        for r in _csv("multimodel.csv")
        if r["record"] == "reproduction" and r["motion_set"] == name and r["primary"] == "True"
    }
    got = [r for r in res.rows if r["record"] == "reproduction" and r["primary"]]
    assert {(r["case"], r["motion"]) for r in got} == set(committed)
    for r in got:
        ref = committed[(r["case"], r["motion"])]
        for key in ("sea_mm2", "sea_full_mm2", "shape_error_mm2", "final_error_mm"):
            _as_printed(r[key], ref[key])
    kept = [r for r in res.rows if r["record"] == "update" and r["case"] == 3 and r["primary"]]
    ref_kept = [
        r for r in _csv("multimodel.csv")
        if r["record"] == "update" and r["motion_set"] == name and r["case"] == "3" and r["primary"] == "True"
    ]  # fmt: skip
    assert [(r["points_kept"], r["points_offered"]) for r in kept] == [
        (int(r["points_kept"]), int(r["points_offered"])) for r in ref_kept
    ]


@pytest.mark.numerics
def test_equilibria_survey_of_one_shape_is_its_committed_row():
    shape, method = "Angle", "Linear+RDS"
    ref = next(r for r in _csv("equilibria.csv") if r["shape"] == shape and r["method"] == method)
    row, _, _ = equilibria.survey_shape(shape, method)
    for key, printed in ref.items():
        value = row[key]
        if isinstance(value, bool) or isinstance(value, str):
            assert str(value) == printed, key
        elif isinstance(value, int | np.integer):
            assert int(value) == int(printed), key
        else:
            _as_printed(float(value), printed)


# -- the README's paper numbers -------------------------------------------------------------------------
def _readme() -> str:
    return "\n\n".join(page.read_text() for page in PAGES)


def _triple(text: str) -> tuple[float, ...]:
    return tuple(float(x.replace(" ", "")) for x in text.split("/"))


def _table(text: str, header_start: str) -> list[list[str]]:
    """The Markdown table of ``text`` whose header row starts with ``header_start``: its rows' cells."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return rows


def _paper_triples() -> set[tuple[float, ...]]:
    out = set()
    for sea, vr in table_i.PAPER_TABLE_I.values():
        out |= {tuple(map(float, sea)), tuple(map(float, vr))}
    for _, _, sea, _ in multimodel_report.PAPER_TABLE_III.values():
        out.add(tuple(map(float, sea)))
    return out


def test_readme_table_i_paper_columns_are_the_papers_table():
    rows = _table(_readme(), "| Row | SEA [mm²] full rollout")
    header, body = rows[0], rows[2:]
    i_sea, i_vr = header.index("paper SEA"), header.index("paper V_rmse")
    quoted = 0
    for cells in body:
        if cells[i_sea] in ("–", ""):
            continue
        sea, vr = table_i.PAPER_TABLE_I[cells[0]]
        assert _triple(cells[i_sea]) == tuple(map(float, sea)), cells[0]
        assert _triple(cells[i_vr]) == tuple(map(float, vr)), cells[0]
        quoted += 1
    assert quoted == len(table_i.PAPER_TABLE_I)


def test_readme_table_iii_paper_columns_are_the_papers_table():
    rows = _table(_readme(), "| case | SEA [mm²] (Me / Q10 / Q90)")
    header, body = rows[0], rows[2:]
    i_sea, i_time = header.index("paper SEA"), header.index("paper time [s]")
    quoted = 0
    for cells in body:
        if not cells[i_sea]:
            continue
        case = int(cells[0].split()[0])
        _, _, sea, (mean, std) = multimodel_report.PAPER_TABLE_III[case]
        assert _triple(cells[i_sea]) == tuple(map(float, sea))
        assert cells[i_time] == f"{mean:g} ± {std:g}"
        quoted += 1
    assert quoted == 3


def test_every_number_the_readme_attributes_to_the_paper_is_the_papers():
    text = " ".join(_readme().split())  # sentences wrap across lines
    triples = _paper_triples()
    num = r"\d[\d ]*(?:\.\d+)?"
    found = re.findall(rf"paper(?:'s)?(?: SEA| V_rmse)? ({num} / {num} / {num})", text)
    assert len(found) >= 3
    for t in found:
        assert _triple(t) in triples, t
    # "(paper 81 / 27 / 251, 2.0 mm/s)": a Table I SEA triple and its row's V_rmse median
    for sea, vr in re.findall(rf"paper ({num} / {num} / {num}), ({num}) mm/s", text):
        row = next(r for r, (s, _) in table_i.PAPER_TABLE_I.items() if tuple(map(float, s)) == _triple(sea))
        assert float(vr) == table_i.PAPER_TABLE_I[row][1][0]
    # single medians: "the paper's 366"
    for m in re.findall(r"paper's (\d+)(?! ?[/×%\d])(?: mm²)?[ ,;—)]", text):
        medians = {float(s[0]) for s, _ in table_i.PAPER_TABLE_I.values()}
        assert float(m) in medians, m
    lo, hi = multimodel_report.PAPER_KEPT
    for a, b in re.findall(r"kept fraction \((\d+)–(\d+) %\)", text):
        assert (int(a), int(b)) == (lo, hi)
    t2, t3 = multimodel_report.PAPER_TABLE_III[2][3][0], multimodel_report.PAPER_TABLE_III[3][3][0]
    for a, b in re.findall(r"\((\d[\d.]*) s vs (\d[\d.]*) s\)", text):
        assert (float(a), float(b)) == (t2, t3)
    for ratio in re.findall(r"paper's own times give case 3 a \**(\d+)×", text):
        assert int(ratio) == round(t2 / t3)
    for kept in re.findall(r"\(paper: (\d+)\)", text):
        assert int(kept) == highdim.PAPER_POINTS_KEPT


def _kept_range(rows: list[dict[str, str]], c_bar: float) -> tuple[int, int]:
    """min-max % of the new motions' points case 3 keeps at ``c_bar`` (one value per increment)."""
    kept = [
        100 * int(r["points_kept"]) / int(r["points_offered"])
        for r in rows
        if r["record"] == "update" and r["case"] == "3" and r["c_bar_mm_s"]
        and float(r["c_bar_mm_s"]) == c_bar and r.get("rule", "paper") in ("", "paper")
    ]  # fmt: skip
    assert kept, c_bar
    return round(min(kept)), round(max(kept))


def test_readme_kept_fractions_are_those_of_multimodel_csv():
    rows = _csv("multimodel.csv")
    text = _readme()
    table = _table(text, "| case | SEA [mm²] (Me / Q10 / Q90)")
    i_kept = table[0].index("points kept")
    checked = 0
    for cells in table[2:]:
        m = re.search(r"c̄ = (\d+(?:\.\d+)?) mm/s", cells[0])
        if m is None or cells[i_kept] in ("–", ""):
            continue
        lo, hi = (int(x) for x in re.findall(r"\d+", cells[i_kept]))
        assert (lo, hi) == _kept_range(rows, float(m.group(1))), cells[0]
        checked += 1
    assert checked >= 3
    flat = " ".join(text.split())
    for c, lo, hi in re.findall(r"at (\d+) mm/s RDS keeps (\d+)–(\d+) %", flat):
        assert (int(lo), int(hi)) == _kept_range(rows, float(c))
