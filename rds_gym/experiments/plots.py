"""Figures of the paper's experiments (matplotlib, Agg backend, PNG)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rds_gym.plotting import plt, save

__all__ = ["DEMO_STYLE", "REPRO_STYLE", "plt", "save", "reproductions_grid"]

DEMO_STYLE = {"color": "0.55", "lw": 1.2, "ls": "--"}
REPRO_STYLE = {"color": "tab:blue", "lw": 1.5}


def reproductions_grid(results: Sequence, path: Path, title: str) -> Path:
    """One panel per shape: demonstrations (dashed grey) and reproductions (blue)."""
    n = len(results)
    cols = min(7, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.1 * cols, 2.1 * rows), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, res in zip(axes.flat, results, strict=False):
        for demo in res.demos:
            ax.plot(demo.pos[:, 0], demo.pos[:, 1], **DEMO_STYLE)
        for p in res.paths:
            ax.plot(p[:, 0], p[:, 1], **REPRO_STYLE)
            ax.plot(*p[0], "o", color="tab:blue", ms=3)
        ax.plot(0, 0, "k*", ms=6)
        ax.set_title(res.shape, fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
    fig.suptitle(title)
    return save(fig, path)


def streamlines(result, path: Path, n_grid: int = 60) -> Path:
    """Streamlines of the reshaped field ``f(x) + u(x)`` (clock on) beside those of ``f``."""
    model = result.model
    pos = np.concatenate([d.pos for d in result.demos])
    lo, hi = pos.min(0), pos.max(0)
    pad = 0.25 * (hi - lo)
    lo, hi = np.minimum(lo - pad, -pad), np.maximum(hi + pad, pad)
    gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n_grid), np.linspace(lo[1], hi[1], n_grid))
    pts = np.c_[gx.ravel(), gy.ravel()]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    for ax, (field, name) in zip(
        axes,
        [
            (model.base_ds(pts), "original DS f(x)"),
            (model.reshaped_velocity(pts, 1.0), "reshaped f(x) + u(x)"),
        ],
        strict=True,
    ):
        u, v = field[:, 0].reshape(gx.shape), field[:, 1].reshape(gx.shape)
        ax.streamplot(gx, gy, u, v, density=1.3, color="0.6", linewidth=0.7, arrowsize=0.7)
        for demo in result.demos:
            ax.plot(demo.pos[:, 0], demo.pos[:, 1], color="tab:red", lw=1.5)
        if name.startswith("reshaped"):
            for p in result.paths:
                ax.plot(p[:, 0], p[:, 1], **REPRO_STYLE)
        ax.plot(0, 0, "k*", ms=9)
        ax.set_title(f"{result.shape}: {name}")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_aspect("equal")
    return save(fig, path)
