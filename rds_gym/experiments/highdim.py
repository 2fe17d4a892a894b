"""Paper Sec. V-C / Fig. 4: RDS reshaping a 6-D joint-space motion, and the sparsity threshold c̄.

Original DS ``xdot = 3 (x_hat - x)`` from the paper's start to its goal (angles in radians here);
100 demonstration points on [0.25, 1.25] s along +20 deg lines; GP σ_n² = 0.04, σ_k² = 0.1,
l = 0.01, c̄ = 1 rad/s with the incremental sparsity rule (paper: 26 of 100 points kept).

The threshold is compared with the residual of ``u``, not with the joint speed: a point is kept when
``|y - u_hat(x)| > c̄`` for the target ``y = xdot_d - f(x_d)``, and here ``|y|`` is 3.0-4.7 rad/s (the
original DS pulls toward the goal at 3 × the remaining distance, which the demonstration must
cancel), while each joint moves at 0.35 rad/s. With c̄ = 1 rad/s the GP may miss ``u`` by up to
1 rad/s between the kept points, which is enough for the motion to leave the demonstrated line.
The sweep over c̄ shows the points kept, the largest residual left, and the tracking error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rds_gym.data import synthetic
from rds_gym.ds import LinearDS
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.generators.rds import RDS

COMMAND = "rds-gym reproduce highdim"
PAPER_POINTS_KEPT = 26
PAPER_C_BAR = 1.0
GP_PARAMS: dict[str, Any] = {"signal_variance": 0.1, "squared_length_scale": 0.01, "noise_variance": 0.04}
C_BARS = (0.0, 0.1, 0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0)
FIGURE_C_BARS = (1.0, 0.5, 0.0)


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
    _, targets = model.training_data(demo)
    residual = np.linalg.norm(targets - model.reshaping_input(demo.pos), axis=1)
    off_line = np.nonzero(err_deg.max(axis=1) > 5.0)[0]
    row = {
        "c_bar_rad_s": c_bar,
        "points_offered": model.n_offered_,
        "points_kept": model.n_kept_,
        "target_norm_min_rad_s": float(np.linalg.norm(targets, axis=1).min()),
        "target_norm_max_rad_s": float(np.linalg.norm(targets, axis=1).max()),
        "joint_speed_rad_s": float(np.abs(demo.vel).max()),
        "residual_max_rad_s": float(residual.max()),
        "tracking_error_max_deg": float(err_deg.max()),
        "tracking_error_rms_deg": float(np.sqrt(np.mean(err_deg**2))),
        "leaves_line_at_s": float(demo.t[off_line[0]]) if off_line.size else float("nan"),
        "final_error_deg": float(np.rad2deg(np.linalg.norm(x[-1] - goal))),
        "converged": bool(roll.converged[0]),
        "duration_s": float(t[-1]),
    }
    return model, row, t, x


def run(out: Path, c_bars: tuple[float, ...] = C_BARS, figures: bool = True) -> list[dict]:
    """The c̄ sweep (the paper's 1 rad/s among them): ``highdim.csv``, ``.md``, ``.png``, ``_cbar.png``."""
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
            f"{r['residual_max_rad_s']:.2f}",
            f"{r['tracking_error_max_deg']:.2f}",
            f"{r['tracking_error_rms_deg']:.2f}",
            f"{r['leaves_line_at_s']:.2f}" if np.isfinite(r["leaves_line_at_s"]) else "–",
            f"{r['final_error_deg']:.1e}",
        ]
        for r in rows
    ]
    text = "# 6-D joint-space reshaping (paper Sec. V-C, Fig. 4): the sparsity threshold c̄\n\n"
    text += markdown_table(
        [
            "c̄ [rad/s]",
            "points kept",
            "largest residual |y − u(x)| left [rad/s]",
            "tracking error max [deg]",
            "tracking error RMS [deg]",
            "leaves the line (> 5 deg) at [s]",
            "final error [deg]",
        ],
        table,
    )
    r0 = rows[0]
    text += (
        f"\nPaper: {PAPER_POINTS_KEPT} of 100 points kept at c̄ = 1 rad/s. GP σ_n² = 0.04, σ_k² = 0.1, "
        "l = 0.01 (angles in radians), t_f = 3 s. Tracking error: |θ_RDS(t) − θ_demo(t)| at the "
        "demonstration's time stamps, over all 6 joints; every run converges to the goal (Theorem 1).\n\n"
        "**Why c̄ = 1 rad/s leaves the line.** The sparsity rule keeps a point when the prediction "
        "misses its target y = xdot_d − f(x_d) by more than c̄, so c̄ bounds the residual of u, and u's "
        f"targets are {r0['target_norm_min_rad_s']:.1f}–{r0['target_norm_max_rad_s']:.1f} rad/s in norm "
        "(the original DS pulls toward the goal at 3 × the remaining distance and the demonstration must "
        f"cancel that), not the joint speed of the demonstration ({r0['joint_speed_rad_s']:.2f} rad/s per "
        f"joint). A threshold of 1 rad/s is a {100 / r0['target_norm_max_rad_s']:.0f}–"
        f"{100 / r0['target_norm_min_rad_s']:.0f} % tolerance on u: the first points are kept, then "
        "the GP's extrapolation along the line is accepted while it errs by less than 1 rad/s, and "
        "that velocity error, integrated over the second the demonstration lasts, takes the motion "
        "off the line. The residual column shows what each threshold leaves; the tracking error "
        "falls once c̄ is small against u's targets (highdim_cbar.png).\n"
    )
    write_markdown(text, out / "highdim.md", COMMAND)
    if figures:
        _figure(out / "highdim.png", [cv for cv in curves if cv[0] in FIGURE_C_BARS])
        _cbar_figure(out / "highdim_cbar.png", rows)
    return rows


def _figure(path: Path, curves) -> None:
    from rds_gym.experiments.plots import plt, save

    start = np.deg2rad(synthetic.HIGHDIM_START_DEG)
    goal = np.deg2rad(synthetic.HIGHDIM_GOAL_DEG)
    demo = synthetic.highdim_demonstration()
    curves = sorted(curves, key=lambda cv: -cv[0])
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
    fig.suptitle("RDS reshaping a 6-D joint-space motion (paper Fig. 4)")
    save(fig, path)


def _cbar_figure(path: Path, rows: list[dict]) -> None:
    from rds_gym.experiments.plots import plt, save

    c = [r["c_bar_rad_s"] for r in rows]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 3.8))
    ax1.plot(c, [r["points_kept"] for r in rows], "o-")
    ax1.axhline(PAPER_POINTS_KEPT, color="k", ls=":", lw=1, label="paper: 26 at c̄ = 1")
    ax1.set_xlabel("c̄ [rad/s]")
    ax1.set_ylabel("points kept (of 100)")
    ax1.legend(fontsize=8)
    ax2.plot(c, [r["tracking_error_max_deg"] for r in rows], "s-", label="max")
    ax2.plot(c, [r["tracking_error_rms_deg"] for r in rows], "o-", label="RMS")
    ax2.axvline(PAPER_C_BAR, color="k", ls=":", lw=1)
    lo, hi = rows[0]["target_norm_min_rad_s"], rows[0]["target_norm_max_rad_s"]
    ax2.axvspan(lo, hi, color="tab:red", alpha=0.1, label="|y| range (u's targets)")
    ax2.set_xlabel("c̄ [rad/s]")
    ax2.set_ylabel("tracking error [deg]")
    ax2.set_yscale("log")
    ax2.legend(fontsize=8)
    fig.suptitle("6-D reshaping: the sparsity threshold against u's targets")
    save(fig, path)
