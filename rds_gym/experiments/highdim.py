"""Paper Sec. V-C / Fig. 5: RDS reshaping a 6-D joint-space motion.

Original DS ``xdot = 3 (x_hat - x)`` from the paper's start to its goal (angles in radians here);
100 demonstration points on [0.25, 1.25] s along +20 deg lines; GP σ_n² = 0.04, σ_k² = 0.1,
l = 0.01, c̄ = 1 rad/s with the incremental sparsity rule (paper: 26 of 100 points kept).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rds_gym.data import synthetic
from rds_gym.ds import LinearDS
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.rds import RDS

COMMAND = "rds-gym reproduce highdim"
PAPER_POINTS_KEPT = 26


def run(out: Path, t_f: float = 3.0, dt: float = 0.005, figures: bool = True) -> dict:
    start = np.deg2rad(synthetic.HIGHDIM_START_DEG)
    goal = np.deg2rad(synthetic.HIGHDIM_GOAL_DEG)
    demo = synthetic.highdim_demonstration()
    base = LinearDS(3.0, goal=goal)
    model = RDS(base, signal_variance=0.1, length_scale=0.01, noise_variance=0.04, c_bar=1.0, t_f=t_f)
    model.partial_fit(demo)
    roll = model.rollout(start, dt=dt, duration=t_f + 5.0, tol=1e-4)
    t = roll.t
    x = roll.x[0]
    # Tracking error on the demonstrated segment, at the demonstration's own time stamps.
    x_at_demo = np.stack([np.interp(demo.t, t, x[:, j]) for j in range(x.shape[1])], axis=1)
    err_deg = np.rad2deg(np.abs(x_at_demo - demo.pos))
    result = {
        "points_offered": model.n_offered_,
        "points_kept": model.n_kept_,
        "paper_points_kept": PAPER_POINTS_KEPT,
        "tracking_error_max_deg": float(err_deg.max()),
        "tracking_error_rms_deg": float(np.sqrt(np.mean(err_deg**2))),
        "final_error_deg": float(np.rad2deg(np.linalg.norm(x[-1] - goal))),
        "converged": bool(roll.converged[0]),
        "duration_s": float(t[-1]),
    }
    write_csv([result], out / "highdim.csv")
    text = "# 6-D joint-space reshaping (paper Sec. V-C, Fig. 5)\n\n" + markdown_table(
        ["quantity", "rds-gym", "paper"],
        [
            ["points kept (of 100), c̄ = 1 rad/s", result["points_kept"], PAPER_POINTS_KEPT],
            [
                "tracking error on the demonstration, max [deg]",
                f"{result['tracking_error_max_deg']:.2f}",
                "—",
            ],
            [
                "tracking error on the demonstration, RMS [deg]",
                f"{result['tracking_error_rms_deg']:.2f}",
                "—",
            ],
            ["final distance to goal [deg]", f"{result['final_error_deg']:.2e}", "converges"],
        ],
    )
    write_markdown(text, out / "highdim.md", COMMAND)
    if figures:
        _figure(out / "highdim.png", base, start, demo, t, x)
    return result


def _figure(path: Path, base: LinearDS, start, demo, t, x) -> None:
    from rds_gym.experiments.plots import _save, plt

    orig = synthetic.linear_ds_trajectory(start, base.goal, 3.0, t)
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.5), sharex=True)
    for j, ax in enumerate(axes.flat):
        ax.plot(t, np.rad2deg(orig[:, j]), "k-", lw=1.2, label="original DS")
        ax.plot(demo.t, np.rad2deg(demo.pos[:, j]), color="tab:brown", lw=2.5, label="demonstration")
        ax.plot(t, np.rad2deg(x[:, j]), color="tab:blue", lw=1.4, label="RDS")
        ax.set_title(f"θ{j + 1}")
        ax.set_ylabel("deg")
        ax.set_xlim(0, min(t[-1], 4.0))
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("RDS reshaping a 6-D joint-space motion (paper Fig. 5)")
    _save(fig, path)
