"""Table I's GP readings (``rds_gym.experiments.gp_readings``): GPML's ``minimize`` port against known
minima and its evaluation budget, the GPML objective's gradient, the per-output GP, the authors'
sub-sampling, the verdict's rule, and one committed row of ``gp_readings.csv`` re-scored."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize as scipy_minimize  # type: ignore[import-untyped]

from rds_gym.data import lasa
from rds_gym.experiments import accuracy, accuracy_protocol, gp_fits, gp_readings, table_i
from rds_gym.gp import GaussianProcess

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "results" / "paper"


class Counted:
    """``f`` with a count of its calls."""

    def __init__(self, f):
        self.f, self.calls = f, 0

    def __call__(self, x):
        self.calls += 1
        return self.f(x)


def quadratic(A, b):
    return lambda x: (0.5 * x @ A @ x - b @ x, A @ x - b)


def rosenbrock(x):
    a, c = x
    f = (1 - a) ** 2 + 100 * (c - a * a) ** 2
    g = np.array([-2 * (1 - a) - 400 * a * (c - a * a), 200 * (c - a * a)])
    return f, g


def test_minimize_reaches_a_quadratics_minimum():
    rng = np.random.default_rng(0)
    M = rng.normal(size=(4, 4))
    A = M @ M.T + 4 * np.eye(4)
    b = rng.normal(size=4)
    x, fx, used = gp_fits.minimize(quadratic(A, b), np.zeros(4), -200)
    assert np.allclose(x, np.linalg.solve(A, b), atol=1e-6)
    assert fx[0] == 0.0 and all(later <= earlier for earlier, later in zip(fx, fx[1:], strict=False))


def test_minimize_solves_rosenbrock_from_the_classic_start():
    x, _, _ = gp_fits.minimize(rosenbrock, np.array([-1.2, 1.0]), -2000)
    assert np.allclose(x, [1.0, 1.0], atol=1e-4)


@pytest.mark.parametrize("budget", [3, 10, 40])
def test_minimize_never_exceeds_its_function_evaluation_budget(budget):
    f = Counted(rosenbrock)
    x, fx, used = gp_fits.minimize(f, np.array([-1.2, 1.0]), -budget)
    assert f.calls <= budget and used == f.calls
    assert rosenbrock(x)[0] <= rosenbrock(np.array([-1.2, 1.0]))[0]  # never worse than the start
    # as minimize.m: X is the best point seen, fX only the values after completed line searches
    assert rosenbrock(x)[0] <= fx[-1]


def test_minimize_with_a_positive_length_counts_line_searches():
    f = Counted(rosenbrock)
    _, fx, used = gp_fits.minimize(f, np.array([-1.2, 1.0]), 5)
    assert used <= 5 and len(fx) <= 6 and f.calls > used  # several evaluations per line search


def _gp_data(n=40, seed=1):
    rng = np.random.default_rng(seed)
    X = rng.uniform(-10, 10, size=(n, 2))
    Y = np.column_stack([np.sin(X[:, 0] / 3) * 5, np.cos(X[:, 1] / 4) * 2]) + 0.3 * rng.normal(size=(n, 2))
    return X, Y


def test_gpml_objective_gradient_matches_finite_differences():
    X, Y = _gp_data()
    f = gp_fits._gpml_objective(X, Y)
    phi = np.array([1.1, 0.4, -0.7])
    _, g = f(phi)
    eps = 1e-6
    fd = [(f(phi + eps * e)[0] - f(phi - eps * e)[0]) / (2 * eps) for e in np.eye(3)]
    assert np.allclose(g, fd, rtol=1e-5, atol=1e-6)


def test_gpml_objective_is_the_gp_negative_log_likelihood_in_gpmls_parametrisation():
    X, Y = _gp_data()
    phi = np.array([np.log(2.5), np.log(1.7), np.log(0.4)])  # ell, sigma_f, sigma_n
    K = 1.7**2 * np.exp(-((X[:, None] - X[None]) ** 2).sum(-1) / (2 * 2.5**2)) + 0.4**2 * np.eye(len(X))
    sign, logdet = np.linalg.slogdet(K)
    nll = sum(
        0.5 * y @ np.linalg.solve(K, y) + 0.5 * logdet + 0.5 * len(X) * math.log(2 * math.pi) for y in Y.T
    )
    assert gp_fits._gpml_objective(X, Y)(phi)[0] == pytest.approx(nll, rel=1e-9)


def test_gpml_with_a_large_budget_ends_where_a_quasi_newton_method_does():
    X, Y = _gp_data()
    f = gp_fits._gpml_objective(X, Y[:, :1])
    ref = scipy_minimize(f, gp_fits.GPML_START, jac=True, method="BFGS", options={"gtol": 1e-8})
    hp, used = gp_fits.gpml_hyperparameters(X, Y[:, :1], length=-1000)
    got = np.log([hp["squared_length_scale"], hp["signal_variance"], hp["noise_variance"]])
    assert np.allclose(got, [2 * ref.x[0], 2 * ref.x[1], 2 * ref.x[2]], atol=1e-4)
    assert used < 1000


def test_gpml_start_is_the_authors_logtheta_read_as_gpml_reads_it():
    # main_LASA.m: logtheta = [log(2.); log(sqrt(1.0)); log(sqrt(.3))] = [log ell, log sigma_f, log sigma_n]
    assert np.allclose(np.exp(gp_fits.GPML_START), [2.0, 1.0, math.sqrt(0.3)])
    assert gp_fits.GPML_LENGTH == -100


def test_per_output_gps_each_have_their_own_hyperparameters_and_predict_their_output():
    X, Y = _gp_data()
    gp = gp_fits._gp(X, Y, "gpml, per output", None, 1e4)
    parts = gp.gps
    assert len(parts) == 2
    assert parts[0].get_params()["squared_length_scale"] != pytest.approx(
        parts[1].get_params()["squared_length_scale"]
    )
    Xs = np.array([[0.5, -1.0], [3.0, 2.0]])
    pred = gp.predict(Xs)
    assert pred.shape == (2, 2)
    for j in range(2):
        alone = GaussianProcess(**{k: v for k, v in parts[j].get_params().items()}).fit(X, Y[:, [j]])
        assert np.allclose(pred[:, j], alone.predict(Xs)[:, 0])


def test_unknown_reading_is_refused_by_name():
    X, Y = _gp_data()
    with pytest.raises(ValueError, match="unknown reading 'gpm'"):
        gp_fits._gp(X, Y, "gpm", None, 1.0)


def test_the_authors_subsampling_takes_every_tenth_sample_plus_the_last():
    demo = lasa.load("Angle").demos[0]
    protocol = accuracy_protocol.with_protocol(subsampling="authors")
    ref = accuracy_protocol.subsample(demo, protocol)
    assert ref.n_samples == 101
    assert np.array_equal(ref.pos[:100], demo.pos[0:1000:10]) and np.array_equal(ref.pos[100], demo.pos[-1])
    train = accuracy.training_demos("Angle", protocol)[0]
    assert train.n_samples == 90 and np.array_equal(train.pos, demo.pos[0:900:10])


def _fake_rows(name: str, sea: float, vr: float) -> list[dict]:
    return [{"method": name, "shape": "Angle", "demo": i, "sea_mm2": sea, "vrmse_mm_s": vr} for i in range(3)]


def test_the_verdict_says_brings_only_when_every_median_is_within_ten_percent():
    rows = _fake_rows("Linear+RDS, GPML", 130.0, 5.5) + _fake_rows("SEDS+RDS, GPML", 90.0, 2.15)
    rows += _fake_rows("Linear+LMDS, GPML", 240.0, 6.0) + _fake_rows("SEDS+LMDS, GPML", 195.0, 5.0)
    text = gp_readings.report(rows, [], ("Angle",), "wall time 0 s", Path("m"))
    assert "- GPML: brings the RDS rows' V_rmse to the paper" in text
    # SEDS+LMDS V_rmse 5.0 vs 6.2 is 19 % off
    assert "- GPML: does not bring the LMDS rows to the paper" in text
    assert "SEDS+LMDS, GPML V_rmse 5 vs 6.2 (outside 10 %)" in text


@pytest.mark.numerics
def test_a_committed_gp_readings_row_rescored_is_the_committed_row():
    path = RESULTS / "gp_readings.csv"
    with path.open() as fh:
        committed = [
            r for r in csv.DictReader(fh) if r["method"] == "Linear+RDS, GPML" and r["shape"] == "Angle"
        ]
    assert len(committed) == 3
    row = table_i.row_spec("Linear+RDS, GPML")
    got = gp_readings.shape_job(("Angle", (row,), RESULTS / "models", RESULTS))
    for r, ref in zip(got, committed, strict=True):
        assert r["gp_hyperparameters"] == ref["gp_hyperparameters"]
        for key in ("sea_mm2", "vrmse_mm_s", "vrmse_heldout_mm_s"):
            p = float(ref[key])
            half_digit = 0.5 * 10 ** (math.floor(math.log10(abs(p))) - 5)
            assert abs(r[key] - p) <= half_digit + 1e-6 * abs(p), (key, r[key], p)


def test_median_bands_span_the_committed_run_and_every_retrain_of_both_tables(tmp_path):
    from rds_gym.experiments import retrain_report
    from rds_gym.experiments.io import write_csv

    def rows(name, sea, vr):
        return [{"method": name, "shape": s, "demo": d, "sea_mm2": sea, "vrmse_mm_s": vr}
                for s in ("Angle", "Worm") for d in range(3)]  # fmt: skip

    write_csv(rows("SEDS+RDS, ML", 96.0, 1.96), tmp_path / "accuracy.csv")
    write_csv(rows("SEDS+RDS, ML", 89.0, 2.01), tmp_path / "retrain" / "Sandybridge.csv")
    write_csv(rows("SEDS, 1:10:1000", 300.0, 9.0), tmp_path / "gp_readings.csv")
    write_csv(rows("SEDS, 1:10:1000", 330.0, 9.5), tmp_path / "retrain" / "readings" / "Sandybridge.csv")
    bands = retrain_report.median_bands(tmp_path)
    assert bands["SEDS+RDS, ML"]["sea_mm2"] == (89.0, 96.0, 2)
    assert bands["SEDS+RDS, ML"]["vrmse_mm_s"] == (1.96, 2.01, 2)
    assert bands["SEDS, 1:10:1000"]["sea_mm2"] == (300.0, 330.0, 2)
    assert "SEDS, 1:10:1000" not in {r.name for r in table_i.TABLE_ROWS}  # read from gp_readings.csv
    # the band beside each row of gp_readings.md; a row with one run says it was not re-trained
    rows_run = _fake_rows("SEDS, 1:10:1000", 300.0, 9.0) + _fake_rows("Linear+RDS, GPML", 200.0, 3.0)
    text = gp_readings.report(rows_run, [], ("Angle",), "wall time 0 s", Path("m"), bands)
    assert "| 300–330; 9.00–9.50 (2 runs) |" in text
    line = next(x for x in text.splitlines() if x.startswith("| Linear+RDS, GPML |"))
    assert "| not re-trained |" in line
    retrain_text = retrain_report.readings_markdown(tmp_path)
    assert "| SEDS, 1:10:1000 | 300–330 |" in retrain_text


def test_a_reproduction_rk4_cannot_integrate_is_recorded_only_when_asked(monkeypatch):
    from rds_gym.generators.integrate import StepSizeError

    calls = {"n": 0}
    real = accuracy.reproduce

    def flaky(gen, start, protocol, duration):
        calls["n"] += 1
        if calls["n"] == 2:  # the second training start: too stiff
            raise StepSizeError("rollout diverged numerically at t=1 s; reduce dt", 0.01, 1e5)
        return real(gen, start, protocol, duration)

    monkeypatch.setattr(accuracy, "reproduce", flaky)
    res = accuracy.reproduce_shape("Angle", "Linear+RDS, authors' GP", record_unintegrable=True)
    assert [math.isinf(r["sea_mm2"]) for r in res.rows] == [False, True, False]
    bad = res.rows[1]
    assert bad["note"].startswith("not integrable: rollout diverged") and bad["arrived"] is False
    assert (
        math.isfinite(bad["vrmse_mm_s"])
        and bad["squared_length_scale_mm2"] == res.rows[0]["squared_length_scale_mm2"]
    )
    assert set(res.rows[0]) <= set(bad) | {"note"}  # every column of a scored row
    calls["n"] = 0
    with pytest.raises(StepSizeError):
        accuracy.reproduce_shape("Angle", "Linear+RDS, authors' GP")


def test_rewrite_report_adds_the_bands_and_keeps_the_runs_cost(tmp_path):
    from rds_gym.experiments.io import write_csv

    rows = [{**r, "note": "", "gp_hyperparameters": "gp:l=4:sf2=1:sn2=0.3:evals=100"}
            for r in _fake_rows("Linear+RDS, GPML", 200.0, 3.0)]  # fmt: skip
    write_csv(rows, tmp_path / "gp_readings.csv")
    (tmp_path / "gp_readings.md").write_text("... wall time 812 s with 2 worker process(es).\n")
    write_csv(
        _fake_rows("Linear+RDS, GPML", 220.0, 3.2), tmp_path / "retrain" / "readings" / "Sandybridge.csv"
    )
    text = gp_readings.rewrite_report(tmp_path).read_text()
    assert "wall time 812 s with 2 worker process(es)" in text
    assert "| 200–220; 3.00–3.20 (2 runs) |" in text
    assert "retrain --tables readings" in text.splitlines()[0]
    with pytest.raises(FileNotFoundError, match="gp_readings.csv"):
        gp_readings.rewrite_report(tmp_path / "empty")


def test_retrain_summary_keeps_the_other_runs_times(tmp_path):
    from rds_gym.experiments import retrain_report

    (tmp_path / "retrain.md").write_text(
        "x\n\nLast run (Sandybridge: Table I, re-trained and re-scored): 816 s.\n"
        "\nLast run (Sandybridge: gp-readings' 1:10:1000 rows, re-trained and re-scored): 9 s.\n"
    )
    text = retrain_report.summary_markdown(tmp_path, 700.0, ("readings",), "Sandybridge")
    assert "Last run (Sandybridge: Table I, re-trained and re-scored): 816 s." in text
    assert "1:10:1000 rows, re-trained and re-scored): 700 s." in text and ": 9 s." not in text
    assert "816 s." in retrain_report.summary_markdown(tmp_path)  # a re-render keeps every run's time


def test_cli_retrain_summary_only_rerenders_without_a_run(tmp_path, capsys):
    from rds_gym import cli
    from rds_gym.experiments.io import write_csv

    rows = _fake_rows("SEDS, 1:10:1000", 300.0, 9.0)
    write_csv(rows, tmp_path / "gp_readings.csv")
    write_csv(_fake_rows("SEDS, 1:10:1000", 330.0, 9.5), tmp_path / "retrain" / "readings" / "Haswell.csv")
    assert cli.main(["reproduce", "retrain", "--out", str(tmp_path), "--summary-only"]) == 0
    text = (tmp_path / "retrain.md").read_text()
    assert "| SEDS, 1:10:1000 | 300–330 |" in text and "Last run" not in text
    assert cli.main(["reproduce", "spurious", "--out", str(tmp_path), "--summary-only"]) == 2
    assert "--summary-only is for `reproduce retrain`" in capsys.readouterr().err
