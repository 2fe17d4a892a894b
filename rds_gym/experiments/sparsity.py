"""The incremental claim (paper Sec. III-C): points kept and SEA as functions of the threshold c̄.

For each LASA shape (Table I protocol: data, ``t_f`` rule, reproductions and scoring of
accuracy.md), an incremental learner is simulated honestly: its GP hyper-parameters are what it can
know when learning starts, maximum marginal likelihood (ML-II) on the *first* demonstration only
(length bounds relative to that demonstration's extent, as the registry's Linear+RDS), then fixed
while the 3 demonstrations are offered one after another to ``partial_fit`` with the sparsity rule
of Eq. (cost). (Hyper-parameters fitted in batch on all points, including the points the rule later
rejects, would let the rejected points shape the model.) ``t_f`` follows the protocol's rule over
the 3 demonstrations.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import catalogue, metrics
from rds_gym.data import lasa
from rds_gym.experiments import accuracy
from rds_gym.experiments.io import markdown_table, triple, write_csv, write_markdown
from rds_gym.experiments.parallel import parallel_map

COMMAND = "rds-gym reproduce sparsity"
C_BARS = (0.0, 2.0, 5.0, 10.0, 20.0, 40.0)  # mm/s
METHOD = "Linear+RDS"


def first_demo_hyperparameters(demos: list, method: str = METHOD) -> dict[str, float]:
    """ML-II hyper-parameters from the first demonstration alone (what an incremental learner has)."""
    hp = dict(accuracy.fit_learner(method, demos[:1]).gp_.get_params())
    return {k: float(hp[k]) for k in ("signal_variance", "squared_length_scale", "noise_variance")}


def incremental_shape(args: tuple[str, tuple[float, ...]]) -> list[dict]:
    """All thresholds on one shape: rows per (c̄, reproduction)."""
    shape, c_bars = args
    protocol = accuracy.PROTOCOL
    demos, refs = accuracy.training_demos(shape), accuracy.reference_demos(shape)
    hp = first_demo_hyperparameters(demos)
    batch = accuracy.fit_learner(METHOD, demos).gp_.get_params()  # for comparison only
    method = accuracy.resolve_method(METHOD)
    assert method is not None
    t_f = catalogue.t_f_rule(protocol.t_f_factor)(demos)
    rows = []
    for c_bar in c_bars:
        params: dict[str, Any] = method.params(
            demos, optimize_hyperparameters=False, c_bar=c_bar, t_f=t_f, **hp
        )
        model = method.build(2, np.zeros(2), **params)
        kept = 0
        for demo in demos:  # one demonstration at a time: incremental learning
            kept += model.partial_fit(demo).n_kept_
        duration = model.off_time + max(r.duration for r in refs) + 10.0
        for i, (demo, ref) in enumerate(zip(demos, refs, strict=True)):
            path, to_arrival, _ = accuracy.reproduce(model, demo.pos[0], protocol, duration)
            rows.append(
                {
                    "shape": shape,
                    "demo": i,
                    "c_bar_mm_s": c_bar,
                    "points_kept": kept,
                    "points_offered": sum(d.n_samples for d in demos),
                    "sea_mm2": metrics.swept_error_area(path, ref.pos),
                    "sea_arrival_mm2": metrics.swept_error_area(to_arrival, ref.pos),
                    "vrmse_mm_s": metrics.velocity_rmse(accuracy.field_velocity(model, demo.pos), demo.vel),
                    "length_mm": float(np.sqrt(hp["squared_length_scale"])),
                    "batch_length_mm": float(np.sqrt(batch["squared_length_scale"])),
                    "noise_variance": hp["noise_variance"],
                }
            )
    return rows


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    c_bars: tuple[float, ...] = C_BARS,
    figures: bool = True,
    workers: int | None = None,
) -> list[dict]:
    """The sweep on ``shapes``: ``sparsity.csv``, ``.md`` and ``.png``."""
    per_shape = parallel_map(incremental_shape, [(s, tuple(c_bars)) for s in shapes], workers, "sparsity")
    rows = [r for rs in per_shape for r in rs]
    write_csv(rows, out / "sparsity.csv")
    table = []
    for c in c_bars:
        sel = [r for r in rows if r["c_bar_mm_s"] == c]
        frac = [r["points_kept"] / r["points_offered"] for r in sel if r["demo"] == 0]
        table.append(
            [
                f"{c:g}",
                f"{100 * np.median(frac):.0f} %",
                triple([r["sea_mm2"] for r in sel], 0),
                triple([r["sea_arrival_mm2"] for r in sel], 0),
                triple([r["vrmse_mm_s"] for r in sel], 1),
            ]
        )
    text = "# Sparsity threshold c̄ vs points kept and SEA (Linear DS + RDS, LASA, incremental)\n\n"
    text += markdown_table(
        [
            "c̄ [mm/s]",
            "points kept (median over shapes)",
            "SEA [mm²] full rollout (Me / Q10 / Q90)",
            "SEA [mm²] to 1st arrival (Me / Q10 / Q90)",
            "V_rmse [mm/s] (Me / Q10 / Q90)",
        ],
        table,
    )
    first = [r for r in rows if r["demo"] == 0 and r["c_bar_mm_s"] == c_bars[0]]
    text += (
        "\nHyper-parameters: ML-II on the first demonstration only (what an incremental learner has "
        "when it starts; batch hyper-parameters on all 270 points would let the points the rule "
        "rejects shape the model), then fixed; the 3 demonstrations are offered one after another to "
        "partial_fit with the sparsity rule of Eq. (cost). Data, t_f, reproductions and SEA as in "
        "accuracy.md (c̄ = 0 keeps every point: it differs from the Table I row only in the "
        "hyper-parameters). The fitted GP length, median over the shapes: "
        f"{np.median([r['length_mm'] for r in first]):.1f} mm from the first demonstration, against "
        f"{np.median([r['batch_length_mm'] for r in first]):.1f} mm from all three in batch.\n"
    )
    write_markdown(text, out / "sparsity.md", COMMAND)
    if figures:
        _figure(out / "sparsity.png", rows, c_bars)
    return rows


def _figure(path: Path, rows: list[dict], c_bars) -> None:
    from rds_gym.experiments.plots import plt, save

    frac = [
        np.median(
            [r["points_kept"] / r["points_offered"] for r in rows if r["c_bar_mm_s"] == c and r["demo"] == 0]
        )
        for c in c_bars
    ]
    fig, ax1 = plt.subplots(figsize=(6.5, 3.8))
    ax1.plot(c_bars, 100 * np.asarray(frac), "o-", color="tab:blue")
    ax1.set_xlabel("c̄ [mm/s]")
    ax1.set_ylabel("points kept [%]", color="tab:blue")
    ax2 = ax1.twinx()
    for key, ls, what in (("sea_mm2", "s--", "full rollout"), ("sea_arrival_mm2", "d:", "to 1st arrival")):
        sea = [np.median([r[key] for r in rows if r["c_bar_mm_s"] == c]) for c in c_bars]
        ax2.plot(c_bars, sea, ls, color="tab:red", label=f"median SEA, {what}")
    ax2.set_ylabel("median SEA [mm²]", color="tab:red")
    ax2.legend(fontsize=7, loc="center right")
    ax1.set_title("Incremental learning: sparsity vs accuracy (26 LASA shapes)")
    save(fig, path)
