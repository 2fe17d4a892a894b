"""Paper Sec. V-D / Fig. 5: a demonstration that creates a spurious attractor.

``xdot = -3 x`` from ``[2, 2]``; the demonstration runs from the goal out to ``[0.6, 0.6]``, so
``u = -f`` near its end: the motion stalls there until ``t_f = 2 s``, then the clock switches ``u``
off and it converges. The stall is detected as the paper proposes: velocity vanishing away from the goal.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import metrics
from rds_gym.data import synthetic
from rds_gym.ds import LinearDS
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.generators.rds import RDS

COMMAND = "rds-gym reproduce spurious"
START = np.array([2.0, 2.0])
T_F = 2.0
GP_PARAMS: dict[str, Any] = {"signal_variance": 1.0, "squared_length_scale": 0.01, "noise_variance": 0.01}


def run(out: Path, dt: float = 0.005, figures: bool = True) -> dict:
    demo = synthetic.spurious_demonstration()
    base = LinearDS(3.0, dim=2)
    model = RDS(base, t_f=T_F, **GP_PARAMS).fit(demo)
    roll = model.rollout(START, dt=dt, duration=T_F + 3.0, tol=1e-3)
    t, x, v = roll.t, roll.x[0], roll.xdot[0]
    stalls = metrics.stall_intervals(t, x, v, model.goal, speed_tol=1e-2, distance_tol=0.05)
    first = stalls[0] if stalls else (np.nan, np.nan, np.full(2, np.nan))
    i_tf = int(np.searchsorted(t, T_F))
    result = {
        "stall_detected": bool(stalls),
        "stall_start_s": float(first[0]),
        "stall_end_s": float(first[1]),
        "stall_x": float(first[2][0]),
        "stall_y": float(first[2][1]),
        "position_at_tf_x": float(x[i_tf, 0]),
        "position_at_tf_y": float(x[i_tf, 1]),
        "final_error_m": float(np.linalg.norm(x[-1])),
        "converged": bool(roll.converged[0]),
        "convergence_time_s": metrics.convergence_time(t, x, model.goal, tol=1e-2),
    }
    write_csv([result], out / "spurious.csv")
    text = "# Spurious attractor (paper Sec. V-D, Fig. 5)\n\n" + markdown_table(
        ["quantity", "rds-gym", "paper"],
        [
            ["stall detected (‖xdot‖ < 0.01 m/s, > 0.05 m from goal)", result["stall_detected"], "yes"],
            [
                "stall position [m]",
                f"[{result['stall_x']:.3f}, {result['stall_y']:.3f}]",
                "about [0.6, 0.6]",
            ],
            [
                "stall interval [s]",
                f"{result['stall_start_s']:.2f} – {result['stall_end_s']:.2f}",
                f"until t_f = {T_F}",
            ],
            ["time to within 0.01 m of the goal [s]", f"{result['convergence_time_s']:.2f}", "after t_f"],
            ["final distance to goal [m]", f"{result['final_error_m']:.1e}", "converges"],
        ],
    )
    write_markdown(text, out / "spurious.md", COMMAND)
    if figures:
        _figure(out / "spurious.png", model, demo, t, x, roll.s)
    return result


def _figure(path: Path, model: RDS, demo, t, x, s) -> None:
    from rds_gym.experiments.plots import plt, save

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.2))
    g = np.linspace(-0.3, 2.3, 50)
    gx, gy = np.meshgrid(g, g)
    field = model.reshaped_velocity(np.c_[gx.ravel(), gy.ravel()], 1.0)
    ax1.streamplot(gx, gy, field[:, 0].reshape(gx.shape), field[:, 1].reshape(gx.shape), color="0.6",
                   density=1.2, linewidth=0.7)  # fmt: skip
    ax1.plot(demo.pos[:, 0], demo.pos[:, 1], color="tab:brown", lw=3, label="demonstration")
    ax1.plot(x[:, 0], x[:, 1], color="tab:blue", lw=1.5, label="RDS")
    ax1.plot(0, 0, "k*", ms=10)
    ax1.set_title("reshaped field (s = 1)")
    ax1.set_xlabel("x₁ [m]")
    ax1.set_ylabel("x₂ [m]")
    ax1.legend(fontsize=8)
    ax1.set_aspect("equal")
    ax2.plot(t, x[:, 0], label="x₁")
    ax2.plot(t, x[:, 1], "--", label="x₂")
    ax2.plot(t, s, color="tab:green", label="clock s")
    ax2.axvline(T_F, color="k", ls=":", lw=1)
    ax2.text(T_F, 1.9, " t_f", fontsize=8)
    ax2.set_xlabel("t [s]")
    ax2.set_title("stalls at the spurious attractor until t_f")
    ax2.legend(fontsize=8)
    save(fig, path)
