"""Paper Table I's report: ``accuracy.md``, from the rows :mod:`rds_gym.experiments.accuracy` measured."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rds_gym import metrics
from rds_gym.experiments.io import markdown_table, triple
from rds_gym.experiments.parallel import wall_time
from rds_gym.experiments.table_i import ML_RELATIVE_BOUNDS, PAPER_TABLE_I, TIME_INDEXED, table_row


def _paper(name: str, which: int) -> str:
    if name not in PAPER_TABLE_I:
        return "–"
    return " / ".join(f"{v:g}" for v in PAPER_TABLE_I[name][which])


def method_stats(rows: list[dict], name: str) -> dict[str, tuple[float, float, float]]:
    """Median / Q10 / Q90 of each reported quantity for one method."""
    sel = [r for r in rows if r["method"] == name]
    first = [r for r in sel if r["demo"] == 0]  # one held-out V_rmse per shape
    keys = ("sea_mm2", "sea_arrival_mm2", "shape_error_mm2", "shape_error_arrival_mm2", "vrmse_mm_s")
    out = {k: metrics.summary([r[k] for r in sel]) for k in keys}
    out["vrmse_heldout_mm_s"] = metrics.summary([r["vrmse_heldout_mm_s"] for r in first])
    return out


def _binds(sel: list[dict]) -> str:
    """``low / high``: fits (one per shape) whose length sits on a bound; ``fixed`` if not optimised."""
    fits = [r for r in sel if r["demo"] == 0]
    kinds = [str(r.get("length_bound_binds", "")) for r in fits]
    if not any(kinds):
        return ""
    if all(k == "fixed" for k in kinds):
        return "fixed"
    return f"{kinds.count('low')} / {kinds.count('high')} of {len(fits)}"


def _length_range(sel: list[dict]) -> str:
    vals = [float(r["length_mm"]) for r in sel if r["demo"] == 0 and np.isfinite(float(r["length_mm"]))]
    return f"{min(vals):.1f}–{max(vals):.1f}" if vals else ""


def summary_markdown(
    rows: list[dict],
    have: tuple[str, ...],
    missing: tuple[str, ...],
    protocol_text: str,
    elapsed: float,
    workers: int | None = 1,
    models: Path | None = None,
) -> str:
    """``accuracy.md``: the table, the protocol, the paper's claims measured.

    ``protocol_text``: the protocol in words (:func:`rds_gym.experiments.accuracy_protocol.protocol_text`).
    """
    table = []
    names = list(have) + [m for m in missing if m not in have]
    for name in names:
        if name in have:
            sel = [r for r in rows if r["method"] == name]
            arrived = sum(bool(r["arrived"]) for r in sel)
            kinds = {r.get("base_kind", "") for r in sel} - {""}
            n_gmr = sum(r["base_kind"] == "gmr" for r in sel if r["demo"] == 0)
            note = f" ¹ ({n_gmr} GMR)" if "gmr" in kinds else ""
            table.append(
                [
                    f"{name}{note}",
                    triple([r["sea_mm2"] for r in sel], 0),
                    triple([r["sea_arrival_mm2"] for r in sel], 0),
                    triple([r["shape_error_mm2"] for r in sel], 0),
                    triple([r["vrmse_mm_s"] for r in sel], 1),
                    triple([r["vrmse_heldout_mm_s"] for r in sel if r["demo"] == 0], 1),
                    f"{arrived} / {len(sel)}",
                    _length_range(sel),
                    _binds(sel),
                ]
            )
        else:
            row = table_row(name)
            authors_row = row is not None and row.base == "authors"
            why = "needs RDS_GYM_AUTHORS_DIR" if authors_row else "not registered"
            table.append([name, why, "", "", "", "", "", "", ""])
        if name in PAPER_TABLE_I:
            table.append([f"{name} (paper)", _paper(name, 0), "", "", _paper(name, 1), "", "78", "", ""])
    text = "# Accuracy on the LASA dataset (paper Table I)\n\n"
    text += markdown_table(
        [
            "Row",
            "SEA [mm²] full rollout",
            "SEA [mm²] to 1st arrival (1 mm)",
            "shape error [mm²] (floor-free)",
            "V_rmse [mm/s] training points",
            "V_rmse [mm/s] held-out demos",
            "arrived within 1 mm",
            "GP length [mm] (min–max)",
            "length bound binds (low / high)",
        ],
        table,
    )
    text += (
        "\nEvery cell: median / Q10 / Q90 over the reproductions (V_rmse held-out: over the shapes). "
        f"{', '.join(TIME_INDEXED)}: no velocity field, its V_rmse is along its own reproduction from "
        "each demonstration's start, at the demonstration's time stamps. GP length: sqrt(l) of the "
        "first GP (LMDS: the rotation GP); a bound binds when the fitted length lies within 0.1 % of it "
        "(LMDS: either GP), counted once per shape.\n\n"
        "Row suffixes: none = the registry's GP (maximum likelihood, length bounded to 0.1–0.3 × the "
        "data's extent); `, ML` = plain maximum likelihood as the paper's Sec. V-A says (length bounds "
        f"{ML_RELATIVE_BOUNDS[0]:g}–{ML_RELATIVE_BOUNDS[1]:g} × the extent, which the last column shows "
        "never bind); `, authors' GP` = the authors' fixed short GP of their main_LASA.m (σ_k² = 1, "
        "l = 2 mm², σ_n² = 0.3, no optimisation). `SEDS (authors' models)` / `authors' SEDS + RDS`: the "
        "SEDS models shipped in the authors' repository (matteosaveriano/RDS, read from "
        "RDS_GYM_AUTHORS_DIR), trained on their sub-sampling 1:10:1000 plus the last point; ¹ where "
        "SEDS.from_gmm refuses a model (a component without its equilibrium at the goal) it is used "
        "as plain GMR, without the stability guarantee.\n\n"
    )
    text += protocol_text + "\n\n"
    text += _targets(rows, have)
    if missing:
        text += f"\nNot run here: {', '.join(missing)} (listed with the reason).\n"
    n_shapes = len({r["shape"] for r in rows})
    src = (
        f"SEDS models loaded from {models} (re-scored, no SEDS training)"
        if models is not None
        else "training included; each shape's SEDS saved to models/seds/"
    )
    text += (
        f"\n{len(rows)} reproductions over {n_shapes} shapes, {len(have)} rows; "
        f"{wall_time(elapsed, workers)}, {src}.\n"
    )
    return text


def _targets(rows: list[dict], have: tuple[str, ...]) -> str:
    """The paper's claims, checked against the measurement (text only; no number is adjusted)."""
    lines = ["**The paper's claims, measured.**"]
    stats = {m: method_stats(rows, m) for m in have}
    for name in ("SEDS+RDS", "SEDS+RDS, ML", "authors' SEDS + RDS, ML"):
        if name in stats:
            sea, vr = stats[name]["sea_mm2"][0], stats[name]["vrmse_mm_s"][0]
            lines.append(
                f"- {name}: median SEA {sea:.0f} mm² "
                f"(paper's SEDS+RDS 81: {'met' if sea <= 81 else 'not met'}), "
                f"median V_rmse {vr:.1f} mm/s (paper 2.0: {'met' if vr <= 2.0 else 'not met'})."
            )
    for suffix in ("", ", ML", ", authors' GP"):
        for base in ("Linear", "SEDS"):
            r, lm = f"{base}+RDS{suffix}", f"{base}+LMDS{suffix}"
            if r in stats and lm in stats:
                for key, what in (("sea_mm2", "median SEA"), ("vrmse_mm_s", "median V_rmse")):
                    a, b = stats[r][key][0], stats[lm][key][0]
                    verdict = "RDS better, as the paper" if a < b else "LMDS better, unlike the paper"
                    lines.append(f"- {r} vs {lm}, {what}: {a:.3g} vs {b:.3g} ({verdict}).")
    if "Linear+RDS" in stats and "Linear+RDS-gated" in stats:
        p, g = stats["Linear+RDS"], stats["Linear+RDS-gated"]
        lines.append(
            f"- Spurious equilibria (see equilibria.md): Linear+RDS full-rollout SEA Q90 "
            f"{p['sea_mm2'][2]:.0f} mm² against {p['sea_arrival_mm2'][2]:.0f} mm² when stopped at the "
            f"first arrival; the gated variant {g['sea_mm2'][2]:.0f} / {g['sea_arrival_mm2'][2]:.0f} mm²."
        )
    if len(lines) == 1:
        lines.append("- (needs SEDS+RDS or an RDS/LMDS pair)")
    return "\n".join(lines) + "\n"
