"""The paper's experiments: protocol, Table I (bands around the measured numbers), the other experiments.

Bands are two-sided around what rds-gym measured (results/paper/*.md), so a change that makes the
results much better or much worse is noticed; the paper's numbers are only compared where a test
says so. The default run takes a 4-shape subset; the full 26-shape table is ``@pytest.mark.slow``.
"""

import csv
import re

import numpy as np
import pytest

from rds_gym import catalogue, cli, metrics
from rds_gym.data import lasa
from rds_gym.experiments import (
    accuracy,
    accuracy_protocol,
    accuracy_report,
    equilibria,
    gp_fits,
    highdim,
    parallel,
    sensitivity,
    sparsity,
    spurious,
    table_i,
    tf_sweep,
)
from rds_gym.generators.integrate import rollout

SUBSET = ("GShape", "Worm", "Leaf_2", "Line")


def _band(value, lo, hi):
    assert lo <= value <= hi, f"{value:.4g} outside the band [{lo}, {hi}]"


# -- protocol -------------------------------------------------------------------------------------------
def test_protocol_data():
    demos = accuracy.training_demos("Angle")
    refs = accuracy.reference_demos("Angle")
    assert len(demos) == 3 and all(d.n_samples == 90 for d in demos)
    np.testing.assert_array_equal(refs[0].pos[:90], demos[0].pos)
    # offset 0 keeps the same samples as Demonstration.subsample (the paper's 100 of 1000)
    np.testing.assert_array_equal(refs[1].pos, lasa.load("Angle").demos[1].subsample(100).pos)
    np.testing.assert_array_equal(refs[1].pos[-1], lasa.load("Angle").demos[1].pos[-1])  # ends at the goal
    held = accuracy.heldout_demos("Angle")
    assert len(held) == 4 and all(d.n_samples == 90 for d in held)
    assert not np.array_equal(held[0].pos, demos[0].pos)


def test_protocol_variants_change_what_they_say():
    base = accuracy.reference_demos("Line")[0]
    fd = accuracy.reference_demos("Line", accuracy_protocol.with_protocol(velocities="finite-difference"))[0]
    np.testing.assert_array_equal(fd.pos, base.pos)
    np.testing.assert_allclose(fd.vel, np.gradient(base.pos, base.t, axis=0))
    shifted = accuracy.reference_demos("Line", accuracy_protocol.with_protocol(offset=3))[0]
    full = lasa.load("Line").demos[0]
    np.testing.assert_array_equal(shifted.pos[0], full.pos[3])
    np.testing.assert_array_equal(shifted.pos[-1], full.pos[-1])
    with pytest.raises(ValueError, match="velocities"):
        accuracy_protocol.with_protocol(velocities="measured")
    with pytest.raises(ValueError, match="t_f_factor"):
        accuracy_protocol.with_protocol(t_f_factor=0.0)


def test_t_f_rule_follows_the_paper_and_the_registry():
    demos = accuracy.training_demos("GShape")
    refs = accuracy.reference_demos("GShape")
    model = accuracy.fit_learner("Linear+RDS", demos)
    assert model.t_f == pytest.approx(catalogue.T_F_FACTOR * max(d.duration for d in demos))
    assert model.t_f == pytest.approx(catalogue.get_method("Linear+RDS").params(demos)["t_f"])
    assert all(model.t_f > r.duration for r in refs)  # "larger than the demonstration time"
    text = accuracy.protocol_text()
    assert "t_f = 1.2 ×" in text and "within 1 mm" in text and "t_f = 0.92" not in text
    assert "not what the authors" in text and "1:10:1000" in text  # the differences, stated


def test_each_start_is_rolled_out_on_its_own():
    res = accuracy.reproduce_shape("Worm")
    model = accuracy.fit_learner("Linear+RDS", accuracy.training_demos("Worm"))
    for i, demo in enumerate(res.demos):
        alone = rollout(model, demo.pos[0], dt=0.01, duration=model.off_time + 30.0, tol=0.1)
        np.testing.assert_allclose(res.paths[i], alone.x[0], rtol=1e-12, atol=1e-9)
    # each ends at its own convergence, so the time re-sampled SEA is per start
    for row, path, ref in zip(res.rows, res.paths, accuracy.reference_demos("Worm"), strict=True):
        assert row["sea_time_mm2"] == pytest.approx(metrics.swept_error_area(path, ref.pos, resample="time"))


def test_arrival_cut_is_the_prefix_up_to_first_arrival():
    res = accuracy.reproduce_shape("Line")
    for row, full, cut in zip(res.rows, res.paths, res.arrival_paths, strict=True):
        assert row["arrived"]
        np.testing.assert_array_equal(cut, full[: len(cut)])
        assert np.linalg.norm(cut[-1]) < 1.0 <= np.linalg.norm(cut[-2])


def test_rows_gp_regimes_and_bound_binding():
    demos = accuracy.training_demos("Line")
    fixed = accuracy.fit_row("Linear+RDS, authors' GP", "Line", demos)
    assert fixed.gp_.get_params()["squared_length_scale"] == pytest.approx(2.0)
    assert fixed.gp_.get_params()["noise_variance"] == pytest.approx(0.3)
    assert [g["binds"] for g in gp_fits.gp_lengths(fixed)] == ["fixed"]
    # a lower bound far above what the likelihood wants binds, and is reported as binding
    from rds_gym.ds import LinearDS
    from rds_gym.generators.rds import RDS

    tight = RDS(LinearDS(3.0, dim=2), optimize_hyperparameters=True, relative_length_bounds=(0.5, 0.6)).fit(
        demos
    )
    extent = float(np.linalg.norm(np.ptp(np.concatenate([d.pos for d in demos]), axis=0)))
    (g,) = gp_fits.gp_lengths(tight)
    assert g["binds"] == "low" and g["length_mm"] == pytest.approx(0.5 * extent, rel=1e-3)
    ml = accuracy.fit_row("Linear+RDS, ML", "Line", demos)
    (g,) = gp_fits.gp_lengths(ml)
    assert g["binds"] == "none" and g["low_mm"] == pytest.approx(1e-3 * extent, rel=1e-6)
    with pytest.raises(ValueError, match="neither a Table I row"):
        table_i.row_spec("Linear+RDS, nonsense")
    with pytest.raises(ValueError, match="gp"):
        table_i.Row("x", "Linear+RDS", gp="tight")
    with pytest.raises(ValueError, match="needs its base"):
        accuracy.fit_row("SEDS+RDS", "Line", demos)


def test_seds_rows_share_one_fit_and_rescore_from_saved_models(tmp_path):
    rows = (table_i.row_spec("SEDS"), table_i.row_spec("SEDS+RDS, authors' GP"))
    res, seds = accuracy.shape_rows("Line", rows)
    from rds_gym import persistence
    from rds_gym.ds.seds import SEDS

    (tmp_path / "seds").mkdir()
    path = persistence.save(seds, accuracy.seds_model_path(tmp_path, "Line"))
    assert path == tmp_path / "seds" / "Line.npz"
    again, loaded = accuracy.shape_rows("Line", rows, models=tmp_path)
    assert isinstance(loaded, SEDS)
    for a, b in zip(res, again, strict=True):  # the same model, re-scored: the same numbers
        for ra, rb in zip(a.rows, b.rows, strict=True):
            assert ra["sea_mm2"] == pytest.approx(rb["sea_mm2"], rel=1e-9)
            assert ra["vrmse_mm_s"] == pytest.approx(rb["vrmse_mm_s"], rel=1e-9)
    # the RDS row reshapes that very SEDS: its training targets are xdot - SEDS(x)
    rds = accuracy.fit_row(rows[1], "Line", accuracy.training_demos("Line"), base=loaded)
    X, Y = rds.training_data(accuracy.training_demos("Line"))
    np.testing.assert_allclose(
        Y, np.concatenate([d.vel for d in accuracy.training_demos("Line")]) - loaded(X)
    )


# -- Table I on a subset (default run) -------------------------------------------------------------------
@pytest.fixture(scope="module")
def subset_table(tmp_path_factory):
    out = tmp_path_factory.mktemp("accuracy")
    rows = accuracy.run(out, shapes=SUBSET, figures=True, methods_=("Linear+RDS", "Linear+RDS-gated"))
    return out, rows


def test_subset_table_writes_every_file(subset_table):
    out, rows = subset_table
    assert len(rows) == 2 * 3 * len(SUBSET)
    with (out / "accuracy.csv").open() as fh:
        table = list(csv.DictReader(fh))
    assert {"sea_mm2", "sea_arrival_mm2", "shape_error_mm2", "vrmse_heldout_mm_s", "arrived"} <= set(table[0])
    md = (out / "accuracy.md").read_text()
    assert "Linear+RDS (paper) | 124 / 25 / 604" in md and "Protocol" in md
    for name in ("SEDS+RDS", "DMP", "Linear+LMDS"):  # asked not to run: listed as not run
        assert f"{name} (rds-gym) | not registered" in md or name in catalogue.method_names()
    assert (out / "accuracy_linear_rds.png").stat().st_size > 10_000
    assert (out / "accuracy_linear_rds_gated.png").stat().st_size > 10_000
    assert (out / "streamlines.png").stat().st_size > 10_000


def test_subset_linear_rds_band(subset_table):
    _, rows = subset_table
    st = accuracy_report.method_stats(rows, "Linear+RDS")
    _band(st["sea_mm2"][0], 25, 50)  # measured 35 (full rollout median)
    _band(st["sea_mm2"][2], 450, 850)  # measured 636 (Q90: the tail after arrival)
    _band(st["sea_arrival_mm2"][2], 160, 300)  # measured 224 (to the first arrival)
    _band(st["vrmse_mm_s"][0], 1.6, 2.5)  # measured 2.0
    _band(st["vrmse_heldout_mm_s"][0], 4.5, 8.0)  # measured 6.2: held out is 3x in-sample


def test_subset_gated_variant_band(subset_table):
    _, rows = subset_table
    paper, gated = (accuracy_report.method_stats(rows, m) for m in ("Linear+RDS", "Linear+RDS-gated"))
    # the gate spares the training points: same in-sample V_rmse as the paper's RDS
    assert gated["vrmse_mm_s"] == pytest.approx(paper["vrmse_mm_s"], rel=1e-6)
    # without the near-goal equilibria the full rollout ends about where it first arrives: the
    # floor-free shape error of the whole rollout is that of the rollout cut at the first arrival,
    # while the paper's RDS wanders off after arriving (measured Q90: 1085 full vs 53 cut)
    assert gated["shape_error_mm2"][2] == pytest.approx(gated["shape_error_arrival_mm2"][2], rel=0.1)
    assert paper["shape_error_mm2"][2] > 10 * paper["shape_error_arrival_mm2"][2]
    _band(gated["sea_mm2"][0], 35, 58)  # measured 46
    _band(gated["sea_mm2"][2], 150, 240)  # measured 191 (the paper's RDS: 636)


@pytest.mark.slow
def test_full_table_I_bands(tmp_path):
    rows = accuracy.run(tmp_path, figures=False)
    n_rows = sum(accuracy.row_available(r) for r in table_i.TABLE_ROWS)
    assert len(rows) == 78 * n_rows
    have = accuracy.available_methods()[0]
    # measured (results/paper/accuracy.md): median / Q90 full, Q90 to first arrival, median V_rmse
    bands = {
        "Linear+RDS": ((100, 140), (550, 900), (420, 640), (1.9, 2.6)),
        "Linear+RDS-gated": ((100, 140), (380, 600), (380, 600), (1.9, 2.6)),
        "Linear+LMDS": ((95, 140), (270, 400), (270, 400), (2.5, 3.6)),
        "SEDS": ((340, 480), (680, 950), (680, 1000), (6.3, 8.8)),
        "SEDS+RDS": ((80, 120), (220, 320), (250, 360), (2.2, 3.2)),
        "SEDS+LMDS": ((105, 155), (300, 480), (310, 490), (3.3, 4.6)),  # Q90 394 / 404 (was 290)
        "DMP": ((95, 135), (200, 290), (200, 300), (5.2, 7.0)),
    }
    for name in have:
        st = accuracy_report.method_stats(rows, name)
        med, q90, q90_arr, vr = bands[name]
        _band(st["sea_mm2"][0], *med)
        _band(st["sea_mm2"][2], *q90)
        _band(st["sea_arrival_mm2"][2], *q90_arr)
        _band(st["vrmse_mm_s"][0], *vr)


# -- equilibria -----------------------------------------------------------------------------------------
def test_find_equilibria_on_an_analytic_field():
    # f(x) = (x1 (1 - x1²), -x2): zeros at x1 = 0, ±1 on x2 = 0; ±1 stable, 0 unstable (a saddle)
    def field(x):
        return np.array([x[0] * (1 - x[0] ** 2), -x[1]])

    eqs = equilibria.find_equilibria(field, np.zeros(2), 2.0, n_grid=9)
    assert [round(e.distance, 8) for e in eqs] == [0.0, 1.0, 1.0]
    assert [e.stable for e in eqs] == [False, True, True]
    with pytest.raises(ValueError):
        equilibria.find_equilibria(field, np.zeros(2), -1.0)


def test_find_equilibria_in_a_box_finds_zeros_far_from_the_centre():
    # zeros at x1 in {0, ±1, ±3}... here f = (x1 (1 - x1²)(9 - x1²), -x2): stable at ±1? check by sign
    def field(x):
        return np.array([x[0] * (1 - x[0] ** 2) * (x[0] ** 2 - 9.0) / 10.0, -x[1]])

    # df1/dx1 at 0: -0.9 (stable), at ±1: +1.6 (saddles), at ±3: -4.8 (stable)
    eqs = equilibria.find_equilibria_in_box(field, np.array([-4.0, -2.0]), np.array([4.0, 2.0]), 17)
    assert [round(float(e.x[0]), 6) for e in sorted(eqs, key=lambda e: e.x[0])] == [-3, -1, 0, 1, 3]
    assert {round(e.distance, 6): e.stable for e in eqs} == {0.0: True, 1.0: False, 3.0: True}
    near = equilibria.find_equilibria(field, np.zeros(2), 2.0, n_grid=9)
    assert max(e.distance for e in near) < 2.0  # the ball misses the stable pair at ±3
    with pytest.raises(ValueError, match="low < high"):
        equilibria.find_equilibria_in_box(field, np.array([1.0, 0.0]), np.array([0.0, 1.0]))


def test_workspace_survey_finds_the_sshape_trap_away_from_the_goal():
    # measured (equilibria.md, the comparison issue): Linear+RDS on Sshape has a stable equilibrium
    # at about (40.2, -10.3) mm, 41.5 mm from the goal and 14.8 mm from the nearest training point
    row, _, _ = equilibria.survey_shape("Sshape", "Linear+RDS")
    assert row["n_stable_beyond_radius"] >= 1
    _band(row["far_stable_to_data_mm"], 12.0, 18.0)


def test_linear_rds_has_near_goal_spurious_equilibria():
    # measured (equilibria.md): Angle 1.68 mm, Saeghe 0.27 mm, both stable; u(goal) != 0
    for shape, dist in (("Angle", 1.68), ("Saeghe", 0.27)):
        row, eqs, _ = equilibria.survey_shape(shape, "Linear+RDS")
        _band(row["nearest_stable_mm"], 0.8 * dist, 1.2 * dist)
        assert not row["goal_is_equilibrium"] and row["u_goal_mm_s"] > 1.0
        row_g, _, _ = equilibria.survey_shape(shape, "Linear+RDS-gated")
        assert row_g["n_spurious_in_gate"] == 0 and row_g["goal_is_equilibrium"]
        assert row_g["gate_radius_mm"] > dist  # the paper's equilibrium lay inside the variant's ball


def test_equilibria_run_writes_table_and_figures(tmp_path):
    rows = equilibria.run(tmp_path, shapes=("Angle", "Line"), methods_=("Linear+RDS", "Linear+RDS-gated"))
    assert len(rows) == 4
    md = (tmp_path / "equilibria.md").read_text()
    assert "Why they exist" in md and "Linear+RDS-gated" in md
    workers = parallel.default_workers()
    timing = rf"\n4 surveys \(2 methods on 2 shapes\); wall time \d+ s with {workers} worker process"
    assert re.search(timing, md)
    assert (tmp_path / "equilibria_linear_rds.png").stat().st_size > 10_000
    assert (tmp_path / "equilibria_distances.png").stat().st_size > 5_000


# -- sensitivity and t_f --------------------------------------------------------------------------------
def test_sensitivity_on_one_shape(tmp_path):
    variants = (("protocol", {}), ("t_f = 2.0 × demo", {"t_f_factor": 2.0}))
    rows = sensitivity.run(
        tmp_path, shapes=("GShape",), methods_=("Linear+RDS",), variants=variants, figures=False
    )
    by = {r["variant"]: r for r in rows if r["demo"] == 0}
    # the arrival-cut SEA does not depend on t_f once t_f exceeds the arrival time ...
    assert by["protocol"]["sea_arrival_mm2"] == pytest.approx(by["t_f = 2.0 × demo"]["sea_arrival_mm2"])
    # ... the full rollout does: after arrival it is pulled to the ~10 mm equilibrium until t_f
    assert by["t_f = 2.0 × demo"]["sea_mm2"] > by["protocol"]["sea_mm2"]
    assert "Band over the variants" in (tmp_path / "sensitivity.md").read_text()


def test_tf_sweep_marks_the_protocol(tmp_path):
    rows = tf_sweep.run(
        tmp_path, shapes=("Line",), factors=(1.0, 1.2), figures=False, methods_=("Linear+RDS",)
    )
    assert {r["t_f_factor"] for r in rows} == {1.0, 1.2}
    md = (tmp_path / "tf_sweep.md").read_text()
    assert "1.2 (protocol)" in md and "0.92" not in md


# -- sparsity, 6-D, spurious ----------------------------------------------------------------------------
def test_sparsity_uses_first_demo_hyperparameters(tmp_path):
    demos = accuracy.training_demos("Worm")
    hp = sparsity.first_demo_hyperparameters(demos)
    batch = accuracy.fit_learner("Linear+RDS", demos).gp_.get_params()
    assert hp["squared_length_scale"] != pytest.approx(batch["squared_length_scale"])
    rows = sparsity.run(tmp_path, shapes=("Worm",), c_bars=(0.0, 5.0, 40.0), figures=False)
    kept = {r["c_bar_mm_s"]: r["points_kept"] for r in rows}
    assert kept[0.0] == 270 and kept[0.0] > kept[5.0] > kept[40.0] > 0
    assert all(r["length_mm"] == pytest.approx(np.sqrt(hp["squared_length_scale"])) for r in rows)
    assert "first demonstration only" in (tmp_path / "sparsity.md").read_text()


def test_highdim_sweep(tmp_path):
    rows = highdim.run(tmp_path, c_bars=(1.0, 0.5, 0.0), figures=True)
    paper, half, dense = rows
    _band(paper["points_kept"], 25, 36)  # measured 30 (paper: 26 of 100)
    assert dense["points_kept"] == 100 and half["points_kept"] < 100
    _band(paper["tracking_error_max_deg"], 30, 60)  # measured 46: c̄ = 1 rad/s leaves the line
    assert dense["tracking_error_rms_deg"] < 1.0
    _band(paper["target_norm_min_rad_s"], 2.9, 3.1)  # u's targets, against which c̄ acts
    _band(paper["target_norm_max_rad_s"], 4.6, 4.8)
    _band(paper["joint_speed_rad_s"], 0.34, 0.36)
    assert all(r["converged"] and r["final_error_deg"] < 0.01 for r in rows)
    md = (tmp_path / "highdim.md").read_text()
    assert "3.0–4.7 rad/s" in md and (tmp_path / "highdim_cbar.png").stat().st_size > 10_000


def test_spurious(tmp_path):
    res = spurious.run(tmp_path, figures=False)
    assert res["stall_detected"]
    assert abs(res["stall_x"] - 0.6) < 0.1 and abs(res["stall_y"] - 0.6) < 0.1
    assert res["stall_end_s"] <= spurious.T_F + 0.05
    assert res["convergence_time_s"] > spurious.T_F
    assert res["converged"]


# -- CLI -----------------------------------------------------------------------------------------------
def test_cli_rejects_unknown_shape(capsys):
    with pytest.raises(SystemExit):
        cli.main(["reproduce", "accuracy", "--shapes", "Gshape"])
    assert "unknown LASA shape" in capsys.readouterr().err


def test_cli_runs_spurious(tmp_path, capsys):
    assert cli.main(["reproduce", "spurious", "--out", str(tmp_path), "--no-figures"]) == 0
    assert "Spurious attractor" in capsys.readouterr().out
    assert (tmp_path / "spurious.csv").exists()


def test_cli_replay_writes_a_frame(tmp_path, capsys):
    out = tmp_path / "frame.png"
    assert cli.main(["replay", "rds_gym/JointReshape-v0", "--out", str(out)]) == 0
    assert "success True" in capsys.readouterr().out
    assert out.stat().st_size > 5_000


def test_retrain_summary_bands_and_moved_shapes(tmp_path):
    from rds_gym.experiments import retrain_report
    from rds_gym.experiments.io import write_csv

    def rows(scale_worm):
        out = []
        for shape, sea in (("GShape", 100.0), ("Worm", 200.0 * scale_worm)):
            for demo in range(3):
                row = {"method": "SEDS", "shape": shape, "demo": demo, "sea_mm2": sea, "vrmse_mm_s": 5.0}
                out.append(row)
        return out

    write_csv(rows(1.0), tmp_path / "accuracy.csv")
    write_csv(rows(1.5), tmp_path / "retrain" / "Haswell.csv")
    write_csv(rows(1.001), tmp_path / "retrain" / "Sandybridge.csv")
    text = retrain_report.summary_markdown(tmp_path)
    assert "| SEDS | Haswell | 200 / 100 / 300 | 5.00 / 5.00 / 5.00 | 1 / 2 |" in text  # Worm moved 50 %
    assert "| SEDS | Sandybridge |" in text and "| 0 / 2 |" in text  # 0.1 %: not moved
    assert "| SEDS | 150–200 |" in text  # the median's band over the three runs
    assert "## Table III" in text and "No run found." in text  # no multimodel run in this directory


def test_retrain_summary_of_table_iii(tmp_path):
    from rds_gym.experiments import retrain_report, table_iii
    from rds_gym.experiments.io import write_csv

    def rows(scale, extra=False):
        out = []
        for case in (1, 2, 3):
            for motion, sea in ((0, 10.0), (1, 20.0 * (scale if case == 2 else 1.0))):
                out.append({"record": "reproduction", "case": case, "primary": True, "motion_set": "M",
                            "motion": motion, "sea_mm2": sea})  # fmt: skip
        if extra:  # committed multimodel.csv also holds update rows and c̄ variants: not reproductions
            out.append({"record": "update", "case": 2, "primary": True, "motion_set": "M", "motion": 1,
                        "sea_mm2": ""})  # fmt: skip
            out.append({"record": "reproduction", "case": 3, "primary": False, "motion_set": "M",
                        "motion": 0, "sea_mm2": 999.0})  # fmt: skip
        return out

    write_csv(rows(1.0, extra=True), tmp_path / "multimodel.csv")
    write_csv(rows(2.0), tmp_path / "retrain" / "table3" / "Sandybridge.csv")
    write_csv(rows(1.0), tmp_path / "retrain" / "table3" / "Sandybridge-rescored.csv")
    text = retrain_report.table3_markdown(tmp_path)
    case2 = f"2: {table_iii.CASE_NAMES[2]}"
    assert f"| {case2} | Sandybridge | 25.0 / 13.0 / 37.0 | 1 / 2 |" in text  # motion 1 doubled
    assert f"| {case2} | Sandybridge-rescored | 15.0 / 11.0 / 19.0 | 0 / 2 |" in text
    assert f"| {case2} | 15.0–25.0 |" in text
    case3 = f"3: {table_iii.CASE_NAMES[3]}"
    assert f"| {case3} | 15.0–15.0 |" in text  # the c̄ variant's 999 is not Table III


def test_cli_tables_is_for_retrain_only(tmp_path, capsys):
    assert cli.main(["reproduce", "spurious", "--out", str(tmp_path), "--tables", "III"]) == 2
    assert "--tables is for `reproduce retrain`" in capsys.readouterr().err
    from rds_gym.experiments import retrain

    with pytest.raises(ValueError, match="tables"):
        retrain.run(tmp_path, tables=("II",))


def test_a_model_too_stiff_for_the_protocols_step_is_reproduced_with_a_finer_one():
    from rds_gym.ds.linear import LinearDS
    from rds_gym.generators.integrate import RK4_STABILITY_LIMIT

    gain = 500.0  # 1/s: dt = 0.01 s is 5 / 2.6 beyond RK4's limit
    start = np.array([3.0, -4.0])
    path, _, roll = accuracy.reproduce(LinearDS(gain), start, accuracy.PROTOCOL, duration=0.5)
    dt = float(roll.t[1] - roll.t[0])
    assert dt <= RK4_STABILITY_LIMIT / gain / 2.0 and accuracy.PROTOCOL.dt / dt == pytest.approx(4.0)
    # the finer solution is the ODE's (x(t) = x0 exp(-gain t), to RK4's 7 % at gain dt = 1.25), converged
    assert path[1] == pytest.approx(start * np.exp(-gain * roll.t[1]), rel=0.1)
    assert np.all(np.diff(np.linalg.norm(path, axis=1)) < 0)
    assert np.linalg.norm(path[-1]) < accuracy.PROTOCOL.tol
