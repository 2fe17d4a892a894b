"""The SEA-scale study (``rds_gym.experiments.sea_scale``): the authors' ``getIncludedArea`` port and
the convex-hull SEA against hand-computed values; the committed ``sea_scale.csv`` agrees with
``multimodel.csv`` and ``accuracy.csv`` (the same reproductions)."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from rds_gym import metrics
from rds_gym.experiments import sea_scale

RESULTS = Path(__file__).resolve().parents[1] / "results" / "paper"


def _csv(name: str) -> list[dict[str, str]]:
    with (RESULTS / name).open() as fh:
        return list(csv.DictReader(fh))


def test_included_area_of_a_parallel_copy_is_n_times_the_offset():
    demo = np.column_stack([np.arange(11.0), np.zeros(11)])  # 11 points, 1 mm apart
    xs = np.arange(0, 10.0 + 1e-9, 0.125)  # exact binary steps: 8 per demonstrated segment
    rep = np.column_stack([np.r_[xs, [10.0] * 5], np.full(xs.size + 5, 0.5)])
    assert sea_scale.included_area(rep, demo) == pytest.approx(11 * 0.5)


def test_included_area_stops_three_points_before_the_reproductions_end():
    demo = np.array([[0.0, 0.0], [10.0, 0.0]])
    rep = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])  # T = 5
    # the MATLAB walk stops where (lastInd + i) < T - 2 fails: 1-based index 3, i.e. (2, 0)
    assert sea_scale.included_area(rep, demo) == pytest.approx(8.0)


def test_convex_hull_sea_equals_the_split_sea_for_convex_tetragons_and_differs_otherwise():
    demo = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    rep = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 1.0]])  # two unit squares
    assert sea_scale.sea_convex_hull(rep, demo) == pytest.approx(2.0)
    assert metrics.swept_error_area(rep, demo) == pytest.approx(2.0)
    # one non-convex tetragon a=(0,1) b=(1,0.2) c=(2,0) d=(0,0): hull = triangle (0,0),(2,0),(0,1)
    a, b, c, d = (0.0, 1.0), (1.0, 0.2), (2.0, 0.0), (0.0, 0.0)
    assert sea_scale._hull_area(np.array([a, b, c, d])) == pytest.approx(1.0)
    # the split along a--c (outside this polygon) adds triangle abc (0.3) to acd (1.0)
    assert metrics.tetragon_area(a, b, c, d) == pytest.approx(1.3)


def test_scale_row_normalisations_follow_from_the_sea():
    demo = np.column_stack([np.linspace(0, 9, 10), np.zeros(10)])
    rep = demo + [0.0, 2.0]
    r = sea_scale.scale_row(rep, demo)
    assert r["sea_mm2"] == pytest.approx(18.0)
    assert r["sea_per_step_mm2"] == pytest.approx(2.0) and r["sea_per_sample_mm2"] == pytest.approx(1.8)
    assert r["sea_per_length_mm"] == pytest.approx(2.0) and r["sea_cm2"] == pytest.approx(0.18)


def test_committed_sea_scale_rows_are_the_committed_multimodel_and_accuracy_rows():
    rows = _csv("sea_scale.csv")
    mm = {
        (r["motion_set"], int(r["case"]), int(r["motion"])): float(r["sea_mm2"])
        for r in _csv("multimodel.csv")
        if r["record"] == "reproduction" and r["primary"] == "True"
    }
    acc = {(r["method"], r["shape"], int(r["demo"])): float(r["sea_mm2"]) for r in _csv("accuracy.csv")}
    n3 = n1 = 0
    for r in rows:
        key_n = int(r["motion_or_demo"])
        if r["table"] == "III":
            ref = mm[(r["set_or_shape"], int(r["row"].split()[1]), key_n)]
            n3 += 1
        else:
            ref = acc[(r["row"], r["set_or_shape"], key_n)]
            n1 += 1
        # the same reproductions re-scored from the committed models; measured: 178 of 183 within 5e-6
        # relative, the largest differences 3.0e-5 (Multi_Models_3, case 1, motion 1: 267.868 re-scored,
        # here and in multimodel_rules.csv, against multimodel.csv's 267.876, written by the run that
        # trained the CLFs) and 1.0e-5 (Linear+RDS, ML on Trapezoid)
        assert math.isclose(float(r["sea_mm2"]), ref, rel_tol=1e-4), r
    assert n3 == 27 and n1 == 2 * 26 * 3
