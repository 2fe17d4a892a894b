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
PAPER_C_BAR = 1.0
GP_PARAMS = {"signal_variance": 0.1, "squared_length_scale": 0.01, "noise_variance": 0.04}


def reshape(c_bar: float, t_f: float = 3.0, dt: float = 0.005) -> tuple[RDS, dict, np.ndarray, np.ndarray]:
    """Learn the paper's 6-D reshaping with threshold ``c_bar`` (rad/s) and roll it out from the start."""
    start = np.deg2rad(synthetic.HIGHDIM_START_DEG)
    goal = np.deg2rad(synthetic.HIGHDIM_GOAL_DEG)
    demo = synthetic.highdim_demonstration()
    model = RDS(LinearDS(3.0, goal=goal), c_bar=c_bar, t_f=t_f, **GP_PARAMS)
    model.partial_fit(demo)
    roll = model.rollout(start, dt=dt, duration=t_f + 5.0, tol=1e-4)
    t, x = roll.t, roll.x[0]
    # Tracking error on the demonstrated segment, at the demonstration's own time stamps.
    x_at_demo = np.stack([np.interp(demo.t, t, x[:, j]) for j in range(x.shape[1])], axis=1)
    err_deg = np.rad2deg(np.abs(x_at_demo - demo.pos))
    row = {
        "c_bar_rad_s": c_bar,
        "points_offered": model.n_offered_,
        "points_kept": model.n_kept_,
        "tracking_error_max_deg": float(err_deg.max()),
        "tracking_error_rms_deg": float(np.sqrt(np.mean(err_deg**2))),
        "final_error_deg": float(np.rad2deg(np.linalg.norm(x[-1] - goal))),
        "converged": bool(roll.converged[0]),
        "duration_s": float(t[-1]),
    }
    return model, row, t, x


def run(out: Path, c_bars: tuple[float, ...] = (1.0, 0.5, 0.0), figures: bool = True) -> list[dict]:
    """The paper's setting (c̄ = 1 rad/s) first, then smaller thresholds for comparison."""
    rows, curves = [], []
    for c in c_bars:
        model, row, t, x = reshape(c)
        rows.append(row)
        curves.append((c, t, x, model))
    write_csv(rows, out / "highdim.csv")
    table = [
        [
            f"{r['c_bar_rad_s']:g}" + (" (paper)" if r["c_bar_rad_s"] == PAPER_C_BAR else ""),
            f"{r['points_kept']} / {r['points_offered']}",
            f"{r['tracking_error_max_deg']:.2f}",
            f"{r['tracking_error_rms_deg']:.2f}",
            f"{r['final_error_deg']:.1e}",
        ]
        for r in rows
    ]
    text = "# 6-D joint-space reshaping (paper Sec. V-C, Fig. 5)\n\n" + markdown_table(
        [
            "c̄ [rad/s]",
            "points kept",
            "tracking error max [deg]",
            "tracking error RMS [deg]",
            "final error [deg]",
        ],
        table,
    )
    text += (
        f"\nPaper: {PAPER_POINTS_KEPT} of 100 points kept at c̄ = 1 rad/s. GP σ_n² = 0.04, σ_k² = 0.1, "
        "l = 0.01 (angles in radians), t_f = 3 s. Tracking error: |θ_RDS(t) − θ_demo(t)| at the "
        "demonstration's time stamps, over all 6 joints.\n"
    )
    write_markdown(text, out / "highdim.md", COMMAND)
    if figures:
        _figure(out / "highdim.png", curves)
    return rows


def _figure(path: Path, curves) -> None:
    from rds_gym.experiments.plots import plt, save

    start = np.deg2rad(synthetic.HIGHDIM_START_DEG)
    goal = np.deg2rad(synthetic.HIGHDIM_GOAL_DEG)
    demo = synthetic.highdim_demonstration()
    t_all = curves[0][1]
    paper_model = curves[0][3]
    kept = np.isin(demo.pos, np.asarray(paper_model.gp_.X_train_)).all(axis=1)
    orig = synthetic.linear_ds_trajectory(start, goal, 3.0, t_all)
    styles = ["tab:blue", "tab:orange", "tab:green", "tab:purple"]
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.5), sharex=True)
    for j, ax in enumerate(axes.flat):
        ax.plot(t_all, np.rad2deg(orig[:, j]), "k-", lw=1.2, label="original DS")
        ax.plot(demo.t, np.rad2deg(demo.pos[:, j]), color="tab:brown", lw=3, label="demonstration")
        for (c, t, x, _), color in zip(curves, styles, strict=False):
            ax.plot(t, np.rad2deg(x[:, j]), color=color, lw=1.3, label=f"RDS, c̄ = {c:g} rad/s")
        ax.plot(
            demo.t[kept], np.rad2deg(demo.pos[kept, j]), "k.", ms=4, label=f"kept at c̄ = {curves[0][0]:g}"
        )
        ax.set_title(f"θ{j + 1}")
        ax.set_ylabel("deg")
        ax.set_xlim(0, 3.5)
    for ax in axes[1]:
        ax.set_xlabel("t [s]")
    axes.flat[0].legend(fontsize=7)
    fig.suptitle("RDS reshaping a 6-D joint-space motion (paper Fig. 5)")
    save(fig, path)
