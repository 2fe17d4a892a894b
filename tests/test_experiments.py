import csv

import numpy as np
import pytest

from rds_gym import cli
from rds_gym.experiments import accuracy, highdim, spurious


def test_accuracy_on_two_shapes_writes_table(tmp_path):
    rows = accuracy.run(tmp_path, shapes=("Worm", "Line"), figures=True)
    assert len(rows) == 6
    with (tmp_path / "accuracy.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert {"method", "shape", "demo", "sea_mm2", "vrmse_mm_s"} <= set(table[0])
    assert {r["method"] for r in table} == {"Linear+RDS"}
    # the two easiest LASA shapes are reproduced far better than the paper's median
    assert np.median([float(r["sea_mm2"]) for r in table]) < 124
    assert max(float(r["final_error_mm"]) for r in table) < 0.1
    md = (tmp_path / "accuracy.md").read_text()
    assert "Linear+RDS (paper) | 124 / 25 / 604" in md
    assert (tmp_path / "accuracy_linear_rds.png").stat().st_size > 10_000


def test_accuracy_protocol():
    demos = accuracy.training_demos("Angle")
    assert len(demos) == 3 and all(d.n_samples == 90 for d in demos)
    refs = accuracy.reference_demos("Angle")
    np.testing.assert_array_equal(refs[0].pos[:90], demos[0].pos)


def test_table_I_linear_rds_meets_paper(tmp_path):
    rows = accuracy.run(tmp_path, figures=False)
    sea = [r["sea_mm2"] for r in rows]
    vr = [r["vrmse_mm_s"] for r in rows]
    assert len(rows) == 78
    assert np.median(sea) <= 124 and np.quantile(sea, 0.9) <= 604
    assert np.median(vr) <= 5.2


def test_highdim(tmp_path):
    rows = highdim.run(tmp_path, c_bars=(1.0, 0.0), figures=False)
    paper, dense = rows
    assert 15 <= paper["points_kept"] <= 40  # paper: 26 of 100
    assert dense["points_kept"] == 100
    assert dense["tracking_error_rms_deg"] < 1.0
    assert all(r["converged"] and r["final_error_deg"] < 0.01 for r in rows)


def test_spurious(tmp_path):
    res = spurious.run(tmp_path, figures=False)
    assert res["stall_detected"]
    assert abs(res["stall_x"] - 0.6) < 0.1 and abs(res["stall_y"] - 0.6) < 0.1
    assert res["stall_end_s"] <= spurious.T_F + 0.05
    assert res["convergence_time_s"] > spurious.T_F
    assert res["converged"]


def test_cli_rejects_unknown_shape(capsys):
    with pytest.raises(SystemExit):
        cli.main(["reproduce", "accuracy", "--shapes", "Gshape"])
    assert "unknown LASA shape" in capsys.readouterr().err


def test_cli_runs_spurious(tmp_path, capsys):
    assert cli.main(["reproduce", "spurious", "--out", str(tmp_path), "--no-figures"]) == 0
    assert "Spurious attractor" in capsys.readouterr().out
    assert (tmp_path / "spurious.csv").exists()


def test_sparsity_threshold_trades_points_for_accuracy(tmp_path):
    from rds_gym.experiments import sparsity

    rows = sparsity.run(tmp_path, shapes=("Worm",), c_bars=(0.0, 5.0, 40.0), figures=False)
    kept = {r["c_bar_mm_s"]: r["points_kept"] for r in rows}
    assert kept[0.0] == 270 and kept[0.0] > kept[5.0] > kept[40.0] > 0
    assert (tmp_path / "sparsity.md").exists()


def test_cli_replay_writes_a_frame(tmp_path, capsys):
    out = tmp_path / "frame.png"
    assert cli.main(["replay", "rds_gym/JointReshape-v0", "--out", str(out)]) == 0
    assert "success True" in capsys.readouterr().out
    assert out.stat().st_size > 5_000
