"""Paper Table I / Fig. 3a: accuracy of RDS on the 26 LASA shapes (protocol of Sec. V-A).

First 3 demonstrations of each shape, sub-sampled to 100 samples, last 10 removed, all 90 points
used (no sparsity), GP hyper-parameters by maximum marginal likelihood, one reproduction from each
demonstration's start. SEA is taken against the 100-sample demonstration (which, like the
reproduction, ends at the goal), with the reproduction re-sampled equidistantly along its path;
the CSV also holds SEA against the 90-sample training demonstration and with time re-sampling.
V_rmse is evaluated on the training points.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rds_gym import metrics
from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.ds import LinearDS
from rds_gym.experiments.io import markdown_table, triple, write_csv, write_markdown
from rds_gym.rds import RDS

COMMAND = "rds-gym reproduce accuracy"

# Paper Table I (M_e / Q10 / Q90): SEA in mm², V_rmse in mm/s.
PAPER_TABLE_I = {
    "Linear+RDS": ((124, 25, 604), (5.2, 3.4, 9.0)),
    "Linear+LMDS": ((233, 44, 842), (6.6, 3.2, 32.4)),
    "SEDS": ((366, 73, 584), (11.5, 8.2, 30.9)),
    "SEDS+RDS": ((81, 27, 251), (2.0, 1.0, 3.2)),
    "SEDS+LMDS": ((195, 66, 437), (6.2, 2.4, 13.3)),
}

N_DEMOS = 3
N_SAMPLES = 100
N_DROP = 10
LINEAR_GAIN = 3.0
T_F_FRACTION = 0.92  # chosen from `rds-gym reproduce tf-sweep` (results/paper/tf_sweep.md)


@dataclass
class ShapeResult:
    shape: str
    demos: list[Demonstration]
    model: RDS
    paths: list[np.ndarray]
    rows: list[dict]


def training_demos(shape: str) -> list[Demonstration]:
    """The paper's training set of one shape: 3 demonstrations, 100 samples, last 10 removed."""
    return [d.drop_last(N_DROP) for d in reference_demos(shape)]


def reference_demos(shape: str) -> list[Demonstration]:
    """The demonstrations scored against: 100 samples, ending at the goal like the reproductions."""
    return [d.subsample(N_SAMPLES) for d in lasa.load(shape).demos[:N_DEMOS]]


def clock_time(shape: str, t_f_fraction: float | None = None) -> float:
    """``t_f`` for a shape: ``T_F_FRACTION`` of its longest (100-sample) demonstration's duration.

    Long enough for the reshaped motion to cover the demonstrated path, short enough that ``u``
    does not keep the motion circling in the data-free region near the goal (paper Sec. V-D
    discusses both failure modes; ``rds-gym reproduce tf-sweep`` shows the trade-off).
    """
    frac = T_F_FRACTION if t_f_fraction is None else float(t_f_fraction)
    return frac * max(d.duration for d in reference_demos(shape))


def reproduce_from_starts(model: RDS, demos: list[Demonstration], dt: float = 0.01) -> np.ndarray:
    """Roll the model out from each demonstration's start until it converges: ``(N, T, d)``."""
    starts = np.stack([d.pos[0] for d in demos])
    return model.rollout(starts, dt=dt, duration=model.t_f + 10.0, tol=0.1).x


def reproduce_shape(
    shape: str, method: str = "Linear+RDS", dt: float = 0.01, t_f_fraction: float | None = None
) -> ShapeResult:
    """Fit one shape (Table I protocol) and reproduce each training demonstration from its start."""
    if method != "Linear+RDS":
        raise ValueError(f"unknown method {method!r}; this experiment runs: Linear+RDS")
    refs = reference_demos(shape)
    demos = training_demos(shape)
    t_f = clock_time(shape, t_f_fraction)
    model = RDS(LinearDS(LINEAR_GAIN, dim=2), optimize_hyperparameters=True, t_f=t_f, random_state=0)
    model.fit(demos)
    xs = reproduce_from_starts(model, demos, dt)
    rows, paths = [], []
    for i, (demo, ref) in enumerate(zip(demos, refs, strict=True)):
        path = xs[i]
        paths.append(path)
        rows.append(
            {
                "method": method,
                "shape": shape,
                "demo": i,
                "sea_mm2": metrics.swept_error_area(path, ref.pos, resample="path"),
                "sea_time_mm2": metrics.swept_error_area(path, ref.pos, resample="time"),
                "sea_trimmed_mm2": metrics.swept_error_area(path, demo.pos, resample="path"),
                "vrmse_mm_s": metrics.velocity_rmse(model.reshaped_velocity(demo.pos, 1.0), demo.vel),
                "final_error_mm": float(np.linalg.norm(path[-1] - model.goal)),
                "n_train": model.n_train,
                "t_f_s": t_f,
                "length_mm": float(np.sqrt(model.gp_.get_params()["squared_length_scale"])),
                "noise_variance": float(model.gp_.get_params()["noise_variance"]),
            }
        )
    return ShapeResult(shape, demos, model, paths, rows)


def run(out: Path, shapes: tuple[str, ...] = lasa.SINGLE_NAMES, figures: bool = True) -> list[dict]:
    """Run the accuracy test on ``shapes``; write ``accuracy.csv``, ``accuracy.md`` and figures to ``out``."""
    t0 = time.perf_counter()
    results = [reproduce_shape(s) for s in shapes]
    rows = [r for res in results for r in res.rows]
    elapsed = time.perf_counter() - t0
    write_csv(rows, out / "accuracy.csv")
    write_markdown(summary_markdown(rows, elapsed), out / "accuracy.md", COMMAND)
    if figures:
        from rds_gym.experiments import plots

        plots.reproductions_grid(results, out / "accuracy_linear_rds.png", "Linear DS + RDS (paper Fig. 3a)")
        shown = next((r for r in results if r.shape == "GShape"), results[0])
        plots.streamlines(shown, out / "streamlines.png")
    return rows


def summary_markdown(rows: list[dict], elapsed: float) -> str:
    methods = list(dict.fromkeys(r["method"] for r in rows))
    table = []
    for m in methods:
        sea = [r["sea_mm2"] for r in rows if r["method"] == m]
        vr = [r["vrmse_mm_s"] for r in rows if r["method"] == m]
        table.append([f"{m} (rds-gym)", triple(sea, 0), triple(vr, 1), len(sea)])
        if m in PAPER_TABLE_I:
            (s, v) = PAPER_TABLE_I[m]
            table.append([f"{m} (paper)", " / ".join(map(str, s)), " / ".join(map(str, v)), 78])
    text = "# Accuracy on the LASA dataset (paper Table I)\n\n"
    text += markdown_table(
        ["Method", "SEA [mm²] (Me / Q10 / Q90)", "V_rmse [mm/s] (Me / Q10 / Q90)", "reproductions"], table
    )
    text += (
        "\nProtocol of the paper's Sec. V-A: 26 shapes × first 3 demonstrations, sub-sampled to 100 "
        "samples, last 10 removed, all 90 used for training (no sparsity), GP hyper-parameters by "
        "maximum marginal likelihood (length bounded to keep u local), original DS xdot = -3x, "
        f"t_f = {T_F_FRACTION} × the longest demonstration (see tf_sweep.md). SEA against the "
        "100-sample demonstration with the reproduction re-sampled equidistantly along its path; "
        f"V_rmse on the training points. Wall time: {elapsed:.1f} s.\n"
    )
    return text
