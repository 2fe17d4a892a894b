"""Paper Table III's report: ``multimodel.md``, from the sets :mod:`rds_gym.experiments.multimodel` ran."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import metrics
from rds_gym.experiments.io import markdown_table
from rds_gym.experiments.table_iii import (
    C_BAR,
    CASE_NAMES,
    DURATION,
    START_GROUP_FRACTION,
    T_F,
    TOL,
    SetResult,
)

# Paper Table III: SEA [mm²] (M_e / Q10 / Q90) and training time [s] (mean ± std).
PAPER_TABLE_III = {
    1: ("GPR + SEDSII", "No", (1.69, 1.05, 5.27), (0.009, 0.007)),
    2: ("GPR + SEDSII", "Yes", (1.54, 1.08, 2.5), (3.6, 2.6)),
    3: ("GPR + SEDSII + RDS", "No", (1.56, 1.05, 2.71), (0.018, 0.013)),
}
PAPER_KEPT = (45, 65)  # % of the points RDS keeps (paper Sec. V-B)
TARGET_TIME_RATIO = 100.0  # the target: case 3's update >= 100x faster than case 2's ...
TARGET_SEA_RATIO = 1.10  # ... and its median SEA within 10 % of case 2's


def _sel(results: Sequence[SetResult], record: str, case: int, c_bar: float | None = None) -> list[dict]:
    out = []
    for res in results:
        for r in res.rows:
            if r["record"] != record or r["case"] != case:
                continue
            if c_bar is None and not r["primary"]:
                continue
            if c_bar is not None and r["c_bar_mm_s"] != c_bar:
                continue
            out.append(r)
    return out


def case_summary(results: Sequence[SetResult], case: int, c_bar: float | None = None) -> dict[str, Any]:
    """SEA (median, Q10, Q90), update time (mean, std), points kept of one case over all sets."""
    rep = _sel(results, "reproduction", case, c_bar)
    upd = _sel(results, "update", case, c_bar)
    times = np.array([r["update_time_s"] for r in upd])
    kept = [r["points_kept"] / r["points_offered"] for r in upd if r["points_offered"]]
    return {
        "sea": metrics.summary([r["sea_mm2"] for r in rep]),
        "sea_values": [r["sea_mm2"] for r in rep],
        "sea_full": metrics.summary([r["sea_full_mm2"] for r in rep]),
        "shape_error": metrics.summary([r["shape_error_mm2"] for r in rep]),
        "time": (float(times.mean()), float(times.std())) if times.size else (float("nan"), float("nan")),
        "kept": kept,
        "converged": sum(bool(r["converged"]) for r in rep),
        "n": len(rep),
        "n_updates": len(upd),
    }


def _fmt3(v: tuple[float, float, float], digits: int = 2) -> str:
    return " / ".join(f"{x:.{digits}f}" for x in v)


def summary_markdown(
    results: Sequence[SetResult], units: tuple[float, float], elapsed: float, models: Path | None = None
) -> str:
    """Table III beside the paper's, the issue's targets, the units and the normalisation.

    ``units``: ``f_orig``'s V_rmse, data in mm and in m (:func:`rds_gym.experiments.multimodel.units_check`).
    """
    s = {c: case_summary(results, c) for c in (1, 2, 3)}
    table = []
    for c in (1, 2, 3):
        label, retrain, p_sea, p_time = PAPER_TABLE_III[c]
        m, sd = s[c]["time"]
        table.append(
            [
                f"{CASE_NAMES[c]} (rds-gym)",
                retrain,
                _fmt3(s[c]["sea"], 1),
                f"{m:.3g} ± {sd:.2g}",
                f"{s[c]['converged']}/{s[c]['n']}",
            ]
        )
        table.append([f"{label} (paper)", retrain, _fmt3(p_sea, 2), f"{p_time[0]:g} ± {p_time[1]:g}", ""])
    text = "# Incremental learning of multi-model motions: SEDS II and RDS (paper Table III, Fig. 3)\n\n"
    text += markdown_table(
        ["Method", "Re-train CLF", "SEA [mm²] (Me / Q10 / Q90)", "Update time [s] (mean ± std)", "converged"],
        table,
    )
    n_sets = len(results)
    text += (
        f"\n{n_sets} LASA set(s) ({', '.join(r.name for r in results)}), the first demonstration of each "
        f"motion ({s[1]['n']} motions, {s[1]['n_updates']} increments), 100 samples. SEA against the "
        "100-sample demonstration, the reproduction re-sampled along its path; update time: what each "
        "case does when a new motion arrives (case 1: add it to the GP; case 2: re-train GP and CLF on "
        "all motions so far; case 3: RDS `partial_fit`), one measurement per increment on this machine. "
        f"Converged: final point within {TOL} mm of the goal after at most {DURATION:g} s. "
        + (
            f"**Re-scored**: every CLF loaded from {models}/clf (no CLF training), so case 2's update "
            "time is the GP's alone, not a training time.\n"
            if models is not None
            else "Every CLF learned is saved to models/clf/<set>/motions_<n>.npz (re-score: `--models`).\n"
        )
    )
    # the targets
    t2, t3 = s[2]["time"][0], s[3]["time"][0]
    ratio = t2 / t3 if t3 > 0 else float("inf")
    sea_ratio = s[3]["sea"][0] / s[2]["sea"][0]
    kept = s[3]["kept"]
    text += "\n## Targets\n\n"
    text += markdown_table(
        ["target", "measured", "met"],
        [
            [
                f"case 3 update ≥ {TARGET_TIME_RATIO:g}× faster than case 2",
                f"{ratio:.0f}× ({t2:.3g} s vs {t3:.3g} s)",
                "yes" if ratio >= TARGET_TIME_RATIO else "no",
            ],
            [
                "case 3 median SEA within 10 % of case 2",
                f"{s[3]['sea'][0]:.2f} vs {s[2]['sea'][0]:.2f} mm² ({100 * (sea_ratio - 1):+.0f} %)",
                "yes" if sea_ratio <= TARGET_SEA_RATIO else "no",
            ],
            [
                f"RDS keeps {PAPER_KEPT[0]}–{PAPER_KEPT[1]} % of the points (paper)",
                f"{100 * min(kept):.0f}–{100 * max(kept):.0f} % at c̄ = {C_BAR:g} mm/s",
                "yes" if PAPER_KEPT[0] <= 100 * min(kept) and 100 * max(kept) <= PAPER_KEPT[1] else "no",
            ],
        ],
    )
    if ratio < TARGET_TIME_RATIO:
        text += (
            f"\nThe time ratio is {ratio:.0f}×, not ≥ {TARGET_TIME_RATIO:g}×: the CLF here is learned by "
            f"L-BFGS-B with the analytic gradient ({results[0].cases[2].model.n_restarts} restarts) in "
            f"{t2:.2g} s, against the paper's 3.6 s (MATLAB `fmincon`); the RDS update itself "
            f"({t3 * 1e3:.1f} ms) is close to the paper's 18 ms.\n"
        )
    if sea_ratio > TARGET_SEA_RATIO:
        text += (
            f"\nCase 3's median SEA is {100 * (sea_ratio - 1):.0f} % above case 2's: the sparsity rule "
            f"accepts velocity errors up to c̄ = {C_BAR:g} mm/s, the order of the demonstrated speeds, and "
            f"keeps {100 * min(kept):.0f}–{100 * max(kept):.0f} % of the new motions' points (smaller "
            "thresholds: next table).\n"
        )
    # sensitivity to c_bar
    sens = sorted({r["c_bar_mm_s"] for res in results for r in res.rows if r["case"] == 3})
    srows, at_paper_fraction = [], []
    for c in sens:
        sc = case_summary(results, 3, c)
        lo_k, hi_k = 100 * min(sc["kept"]), 100 * max(sc["kept"])
        rel = sc["sea"][0] / s[2]["sea"][0] - 1
        speed = t2 / sc["time"][0] if sc["time"][0] > 0 else float("inf")
        if lo_k <= PAPER_KEPT[1] and hi_k >= PAPER_KEPT[0]:
            at_paper_fraction.append((c, lo_k, hi_k, rel, speed))
        srows.append(
            [
                f"{c:g}" + (" (0.01 m/s)" if c == C_BAR else ""),
                f"{lo_k:.0f}–{hi_k:.0f} %",
                _fmt3(sc["sea"], 1),
                f"{100 * rel:+.0f} %",
                f"{sc['time'][0]:.3g} ± {sc['time'][1]:.2g}",
                f"{speed:.0f}×",
            ]
        )
    text += "\n## Case 3 at other thresholds c̄\n\n" + markdown_table(
        [
            "c̄ [mm/s]",
            "points kept",
            "SEA [mm²] (Me / Q10 / Q90)",
            "median SEA vs case 2",
            "update time [s]",
            "faster than case 2",
        ],
        srows,
    )
    paper_ratio = PAPER_TABLE_III[2][3][0] / PAPER_TABLE_III[3][3][0]
    text += (
        f"\nThe paper's own update times give a {paper_ratio:.0f}× speed-up of case 3 over case 2 "
        f"({PAPER_TABLE_III[2][3][0]:g} s vs {PAPER_TABLE_III[3][3][0]:g} s); the issue's target above is "
        f"{TARGET_TIME_RATIO:g}×. The paper's c̄ = 0.01 m/s ({C_BAR:g} mm/s) and its kept fraction "
        f"({PAPER_KEPT[0]}–{PAPER_KEPT[1]} %) conflict here: at {C_BAR:g} mm/s RDS keeps "
        f"{100 * min(kept):.0f}–{100 * max(kept):.0f} %. "
    )
    if at_paper_fraction:
        text += (
            "The kept-fraction range overlaps the paper's at c̄ = "
            + ", ".join(
                f"{c:g} mm/s ({lo:.0f}–{hi:.0f} % kept, median SEA {100 * r:+.0f} % vs case 2, "
                f"{sp:.0f}× faster)"
                for c, lo, hi, r, sp in at_paper_fraction
            )
            + ": both readings are shown, neither is tuned to the paper's SEA.\n"
        )
    else:
        text += "No threshold of the table keeps the paper's fraction.\n"
    # why case 1 is poor: the initial CLF contradicts the later motions
    viol = [v for res in results for v in res.initial_violation[1:]]
    text += (
        "\nThe CLF learned on the first motion grows along "
        f"{100 * min(viol):.0f}–{100 * max(viol):.0f} % of the later motions' demonstrated velocities "
        "(0 % on the first one): there u_CLF bends the GP's velocity, case 1's error.\n"
    )
    # units and normalisation
    floor = [r["sea_floor_mm2"] for r in _sel(results, "reproduction", 1)]
    vr_mm, vr_m = units
    text += "\n## Units and normalisation\n\n"
    text += (
        "All quantities are in the dataset's mm and mm/s. The paper's Table II gives no unit for σ_k², "
        "σ_n², l; read in metres the GP (l = 3 m², length 1.7 m) is almost constant over motions 0.03 m "
        "across and cannot represent them: the velocity error of f_orig on its own first motion "
        f"(V_rmse, median over the sets) is {vr_mm:.2f} mm/s with the data in mm and {vr_m:.1f} mm/s with "
        "the data in m (converted back), so l = 3 mm² (length 1.7 mm). c̄ is the only parameter with a unit "
        f"(0.01 m/s) and is converted: {C_BAR:g} mm/s; the table above also shows the number read in "
        "mm/s.\n\n"
        "SEA is in mm² and not normalised. The paper's Table III values are about 100× below its Table I "
        "ones (medians 81–366 mm²); ours, with the metric of accuracy.md, are about 10× below those: one "
        "demonstration per motion (the reproduction follows the very curve it was learned from) and short "
        f"motions. Ours stay {s[2]['sea'][0] / PAPER_TABLE_III[2][2][0]:.1f}× above the paper's (case 2 "
        "medians). A perfect reproduction — the 1000-sample demonstration itself — scores "
        f"{_fmt3(metrics.summary(floor), 1)} mm² (Me / Q10 / Q90) against its 100-sample version; our "
        f"case-2 median is {s[2]['sea'][0]:.1f} mm², the paper's 1.54. Dividing by the number of samples "
        "(T_d = 100, i.e. mm² per sample, or cm² for the same number) would give "
        f"{s[2]['sea'][0] / 100:.3f}, "
        f"{PAPER_TABLE_III[2][2][0] / (s[2]['sea'][0] / 100):.0f}× below the paper's; we found no "
        "normalisation that maps ours onto the paper's numbers, whose median is below this SEA's median "
        "floor, so they must come from a variant of it. Our other two measures "
        "(CSV): SEA against the 1000-sample demonstration, case 1 / 2 / 3 medians "
        f"{s[1]['sea_full'][0]:.1f} / {s[2]['sea_full'][0]:.1f} / {s[3]['sea_full'][0]:.1f} mm², and the "
        "floor-free shape error (both paths re-sampled along their length) "
        f"{s[1]['shape_error'][0]:.1f} / {s[2]['shape_error'][0]:.1f} / {s[3]['shape_error'][0]:.1f} mm².\n"
    )
    text += (
        "\nModelling choices (see `rds_gym/ds/clfdm.py`): the GP is conditioned on f(goal) = 0 (the LASA "
        "demonstrations stop abruptly, the unconditioned GP gives |f(goal)| ≈ 2 mm/s and the stabilised "
        "motion circles the goal); the CLF margin is ρ(|x|)·|∇V| with ρ = ρ₀(1 − e^{−κ₀|x|}), ρ₀ = 1 mm/s, "
        "κ₀ = 1/mm (a least descent speed, independent of V's arbitrary scale); P^l = L Lᵀ (Cholesky, "
        "log-diagonal) in a box, 3 L-BFGS-B restarts. Motions grouped by start point (starts closer than "
        f"{START_GROUP_FRACTION} × the median start distance from the goal). Case 3 keeps f_orig and the "
        f"CLF of the first motion; RDS t_f = {T_F:g} s, α = 10. Wall time: {elapsed:.1f} s.\n"
    )
    return text
