"""The multi-model experiment (paper Sec. V-B, Table III, Fig. 3): rds_gym.experiments.multimodel."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from rds_gym.data import Demonstration, lasa
from rds_gym.experiments import multimodel, multimodel_report, table_iii


def test_distinct_motions_of_the_lasa_sets():
    # by eye (results/paper/multimodel.png): Multi_Models_1 holds 3 motions, the others 2
    expected = {
        "Multi_Models_1": [[0, 1, 2], [3, 4], [5, 6]],
        "Multi_Models_2": [[0, 1, 2, 3], [4, 5, 6]],
        "Multi_Models_3": [[0, 1, 2, 3], [4, 5, 6]],
        "Multi_Models_4": [[0, 1, 2, 3], [4, 5, 6]],
    }
    for name, groups in expected.items():
        assert multimodel.distinct_motions(lasa.load(name).demos) == groups
    demos, idx = multimodel.first_demonstrations("Multi_Models_1")
    assert idx == [0, 3, 5] and all(d.n_samples == 100 for d in demos)


def test_distinct_motions_rule():
    def demo(start):
        pos = np.linspace(start, [0.0, 0.0], 20)
        return Demonstration.from_positions(pos, 0.1)

    demos = [demo([10, 0]), demo([0, 10]), demo([10.5, 0.5]), demo([-10, 0]), demo([0.4, 10])]
    assert multimodel.distinct_motions(demos) == [[0, 2], [1, 4], [3]]
    # single linkage: a chain of close starts is one motion
    chain = [demo([10 + 2 * i, 0]) for i in range(4)] + [demo([-10, 0])]
    assert multimodel.distinct_motions(chain) == [[0, 1, 2, 3], [4]]
    with pytest.raises(ValueError, match="at least one"):
        multimodel.distinct_motions([])
    with pytest.raises(ValueError, match="fraction"):
        multimodel.distinct_motions(demos, fraction=0.0)


def test_run_on_one_set_writes_its_files(tmp_path):
    rows = multimodel.run(tmp_path, names=("Multi_Models_2",), c_bar_sensitivity=(1.0,), n_restarts=1)
    with (tmp_path / "multimodel.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert len(table) == len(rows)
    reps = [r for r in rows if r["record"] == "reproduction" and r["primary"]]
    upd = [r for r in rows if r["record"] == "update" and r["primary"]]
    assert sorted(r["case"] for r in reps) == [1, 1, 2, 2, 3, 3]
    assert sorted(r["case"] for r in upd) == [1, 2, 3]
    assert all(r["converged"] and r["final_error_mm"] < table_iii.TOL for r in reps)
    # measured on this set: SEA 5-10 mm² in all cases (floor 2.6 and 5.1 mm²), 20 mm² for case 3's
    # second motion; bands of about x2 around those
    sea = {(r["case"], r["motion"]): r["sea_mm2"] for r in reps}
    assert 2.0 < sea[(2, 0)] < 20.0 and 2.0 < sea[(2, 1)] < 12.0
    assert all(r["sea_mm2"] >= 0.5 * r["sea_floor_mm2"] for r in reps)
    t = {r["case"]: r["update_time_s"] for r in upd}
    assert t[2] > 10 * t[3]  # re-training the CLF costs far more than RDS's partial_fit
    case3 = next(r for r in upd if r["case"] == 3)
    assert 0 < case3["points_kept"] < case3["points_offered"] == 100
    sens = [r for r in rows if r["record"] == "update" and not r["primary"]]
    assert [r["c_bar_mm_s"] for r in sens] == [1.0]
    assert sens[0]["points_kept"] > case3["points_kept"]  # a smaller threshold keeps more points
    md = (tmp_path / "multimodel.md").read_text()
    assert f"`{multimodel.COMMAND}`" in md
    assert "GPR + SEDSII (paper) | Yes | 1.54 / 1.08 / 2.50 | 3.6 ± 2.6" in md
    assert "GPR + SEDSII + RDS (paper) | No | 1.56 / 1.05 / 2.71 | 0.018 ± 0.013" in md
    assert (tmp_path / "multimodel.png").stat().st_size > 20_000


def test_the_learned_clfs_are_saved_and_rescoring_from_them_needs_no_training(tmp_path, monkeypatch):
    from rds_gym import persistence
    from rds_gym.ds import wsaqf_learning
    from rds_gym.ds.wsaqf import WSAQF

    trained = tmp_path / "trained"
    rows = multimodel.run(
        trained, figures=False, names=("Multi_Models_2",), c_bar_sensitivity=(), n_restarts=1
    )
    files = sorted(p.name for p in (trained / "models" / "clf" / "Multi_Models_2").iterdir())
    assert files == ["motions_1.npz", "motions_2.npz"]  # the initial CLF and case 2's re-training
    meta = persistence.read_header(multimodel.clf_model_path(trained / "models", "Multi_Models_2", 2))
    assert meta["metadata"]["motions"] == 2 and meta["metadata"]["set"] == "Multi_Models_2"
    loaded = persistence.load(multimodel.clf_model_path(trained / "models", "Multi_Models_2", 1), WSAQF)
    assert loaded.fit_report_ is not None and loaded.fit_report_.converged

    def no_training(*args, **kwargs):
        raise AssertionError("a CLF was learned while re-scoring")

    monkeypatch.setattr("rds_gym.ds.clfdm.learn_wsaqf", no_training)
    monkeypatch.setattr(wsaqf_learning, "minimize", no_training)
    again = multimodel.run(
        tmp_path / "rescored", figures=False, names=("Multi_Models_2",), c_bar_sensitivity=(),
        models=trained / "models",
    )  # fmt: skip
    sea = [r["sea_mm2"] for r in rows if r["record"] == "reproduction"]
    assert sea == [r["sea_mm2"] for r in again if r["record"] == "reproduction"]  # same machine: same bits
    md = (tmp_path / "rescored" / "multimodel.md").read_text()
    assert "--models" in md and "Re-scored" in md
    assert not (tmp_path / "rescored" / "models").exists()
    with pytest.raises(FileNotFoundError, match="motions_1.npz"):
        multimodel.run(tmp_path / "x", figures=False, names=("Multi_Models_1",), models=trained / "models")


def test_units_check_rejects_metres():
    demos, _ = multimodel.first_demonstrations("Multi_Models_4")
    res = table_iii.SetResult("Multi_Models_4", demos, [0, 4], [], {}, [], [])
    mm, m = multimodel.units_check([res])
    # Table II's GP fits the motion in mm (V_rmse well below the ~20 mm/s speeds), not in metres
    assert mm < 3.0 and m > 5.0


def test_run_rejects_bad_input(tmp_path):
    with pytest.raises(ValueError, match="names"):
        multimodel.run(tmp_path, names=("Angle",))
    with pytest.raises(ValueError, match="at least one"):
        multimodel.run(tmp_path, names=())
    with pytest.raises(ValueError, match="c_bar_sensitivity"):
        multimodel.run(tmp_path, names=("Multi_Models_2",), c_bar_sensitivity=(-1.0,))
    with pytest.raises(TypeError, match="c_bar_sensitivity"):
        multimodel.run(tmp_path, names=("Multi_Models_2",), c_bar_sensitivity=("1",))
    assert not (tmp_path / "multimodel.csv").exists()


@pytest.mark.slow
def test_table_III(tmp_path):
    rows = multimodel.run(tmp_path, figures=False)
    s = {c: multimodel_report.case_summary([_Rows(rows)], c) for c in (1, 2, 3)}
    assert all(s[c]["n"] == 9 and s[c]["converged"] == 9 for c in (1, 2, 3))
    # measured (results/paper/multimodel.md): medians 8.6 / 8.5 / 15.0 mm², Q90 72 / 38 / 24 mm²
    # (a Sandybridge re-training: case 3 median 13.1 mm², retrain.md)
    assert 4 < s[2]["sea"][0] < 17 and 4 < s[1]["sea"][0] < 17 and 6 < s[3]["sea"][0] < 26
    assert s[1]["sea"][2] > s[2]["sea"][2]  # the initial CLF distorts the later motions (paper too)
    # measured ~400x; the target is 100x
    assert s[2]["time"][0] > 100 * s[3]["time"][0]
    kept = s[3]["kept"]
    assert 0.02 < min(kept) and max(kept) < 0.4  # measured 5-22 % at c̄ = 10 mm/s


class _Rows:
    def __init__(self, rows):
        self.rows = rows


def test_first_point_rules_of_an_empty_rds():
    from rds_gym.data import Demonstration
    from rds_gym.ds import LinearDS
    from rds_gym.generators.rds import RDS

    t = np.linspace(0.0, 1.0, 20)
    pos = np.c_[t, t]
    demo = Demonstration(pos=pos, vel=-3.0 * pos + 0.5, t=t)  # |xdot - f(x)| = 0.71 everywhere
    by_threshold = RDS(LinearDS(3.0, dim=2), c_bar=1.0).partial_fit(demo)
    assert by_threshold.n_kept_ == 0 and by_threshold.gp_ is None  # Eq. (cost) with u_hat = 0
    always = RDS(LinearDS(3.0, dim=2), c_bar=1.0).partial_fit(demo, first_point="always")
    assert always.n_kept_ == 1  # the authors' MATLAB: the first point of an empty GP is kept
    with pytest.raises(ValueError, match="first_point"):
        RDS(LinearDS(3.0, dim=2)).partial_fit(demo, first_point="never")


@pytest.mark.numerics
def test_rule_readings_on_one_set_reproduce_the_committed_readings(tmp_path):
    import csv
    from pathlib import Path

    from rds_gym.experiments import multimodel_rules

    models = Path(__file__).resolve().parents[1] / "results" / "paper" / "models"
    rows = multimodel_rules.run(tmp_path, names=("Multi_Models_2",), models=models)
    with (models.parent / "multimodel.csv").open() as fh:
        committed = list(csv.DictReader(fh))
    assert multimodel_rules.committed_reading_matches(rows, committed)
    inc, per_set = multimodel_rules.kept_readings(rows, 3, "threshold", 10.0)
    # 13 of the second motion's 100 points; with the first motion's 100: 113 / 200
    assert inc == [13.0] and per_set == {"Multi_Models_2": 56.5}
    assert "with the first motion" in (tmp_path / "multimodel_rules.md").read_text()
