"""Paper Sec. V-B, Table III, Fig. 4: incremental learning of multi-model motions, SEDS II and RDS.

Protocol (paper Sec. V-B). Each of the four ``Multi_Models_*`` LASA sets holds 7 demonstrations of
two or three different motions; only the *first* demonstration of each motion is used, sub-sampled to
100 samples. The motions are told apart by where they start (:func:`distinct_motions`: starts closer
than half the median start-to-goal distance are one motion; on LASA the gap is wide, within-motion
starts are at most 5.7 mm apart and different motions at least 22.8 mm). The motions arrive in the
order of their first demonstration. ``f_orig`` is a GP (:class:`~rds_gym.ds.gpds.GPDS`, σ_k² = 1,
σ_n² = 0.4, l = 3 mm²), the CLF a WSAQF with k = 3 (:func:`~rds_gym.ds.wsaqf_learning.learn_wsaqf`), and:

1. the CLF and ``f_orig`` are learned from the first motion; each later motion is added to the GP
   (every point), the CLF is not re-trained;
2. at each new motion both the GP and the CLF are re-trained on all motions so far;
3. the initial CLF-DM (first motion) is kept; each later motion is taught to RDS
   (``partial_fit``, σ_k² = 1, σ_n² = 0.4, l = 3 mm², c̄ = 10 mm/s, t_f = 10 s): Eq. (seds2_rds).

Each case reproduces every motion from its demonstration's start after the last update. SEA
(``metrics.swept_error_area``, against the 100-sample demonstration, mm²) is summarised over the 9
reproductions; the training time is that of each update when a motion arrives (GP add / GP + CLF
re-training / RDS ``partial_fit``), mean ± std over the 5 increments.

Fitted models. Every CLF the run learns is saved in rds-gym's safe format (npz + JSON header) to
``models/clf/<set>/motions_<n>.npz`` (:func:`clf_model_path`; the CLF learned on the set's first ``n``
motions: ``n = 1`` is the initial CLF of cases 1 and 3, ``n >= 2`` case 2's re-trainings); with
``models`` (``rds-gym reproduce multimodel --models results/paper/models``) they are loaded instead of
learned, so Table III is re-scored without CLF training (case 2's update time is then the GP's only).

Units. Everything is in the dataset's mm and mm/s: the paper gives no unit for the GP parameters,
and read in metres (l = 3 m², a length of 1.7 m over motions 0.03 m across) the GP is nearly
constant over the data and cannot represent the motions; the authors' released RDS code runs LASA
in mm too. The one parameter with a unit, c̄ = 0.01 m/s, is converted: 10 mm/s. The Markdown also
reports c̄ = 0.01 and 1 mm/s (the number read in the data's units).
"""

from __future__ import annotations

import copy
import gc
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import metrics, persistence, validation
from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.ds.clfdm import CLFDM
from rds_gym.ds.gpds import GPDS, PAPER_GP
from rds_gym.ds.wsaqf import WSAQF
from rds_gym.ds.wsaqf_learning import PAPER_N_COMPONENTS
from rds_gym.experiments.io import blas_kernel, markdown_table, write_csv, write_markdown
from rds_gym.generators.clfdm_rds import CLFDMRDS
from rds_gym.generators.integrate import rollout

COMMAND = "rds-gym reproduce multimodel"

# Paper Table III: SEA [mm²] (M_e / Q10 / Q90) and training time [s] (mean ± std).
PAPER_TABLE_III = {
    1: ("GPR + SEDSII", "No", (1.69, 1.05, 5.27), (0.009, 0.007)),
    2: ("GPR + SEDSII", "Yes", (1.54, 1.08, 2.5), (3.6, 2.6)),
    3: ("GPR + SEDSII + RDS", "No", (1.56, 1.05, 2.71), (0.018, 0.013)),
}
PAPER_KEPT = (45, 65)  # % of the points RDS keeps (paper Sec. V-B)

N_SAMPLES = 100
START_GROUP_FRACTION = 0.5
GP_PARAMS: dict[str, float] = dict(PAPER_GP)  # σ_k² = 1 (mm/s)², l = 3 mm², σ_n² = 0.4 (mm/s)²
N_COMPONENTS = PAPER_N_COMPONENTS
C_BAR = 10.0  # mm/s, the paper's 0.01 m/s
C_BAR_SENSITIVITY = (0.01, 1.0, 3.0, 5.0)  # mm/s: the paper's number read in the data's units, and between
T_F = 10.0  # s
DT = 0.01  # s
TOL = 0.1  # mm: a reproduction has converged within this distance of the goal
DURATION = T_F + 10.0  # s
CASE_NAMES = {
    1: "GP + SEDSII (initial CLF, GP updated)",
    2: "GP + SEDSII (CLF re-trained)",
    3: "GP + SEDSII + RDS (initial CLF)",
}
TARGET_TIME_RATIO = 100.0  # the target: case 3's update >= 100x faster than case 2's ...
TARGET_SEA_RATIO = 1.10  # ... and its median SEA within 10 % of case 2's


def distinct_motions(
    demos: Sequence[Demonstration], fraction: float = START_GROUP_FRACTION
) -> list[list[int]]:
    """Group demonstrations into motions by their start points.

    Two demonstrations belong to one motion when a chain of starts, each closer than ``fraction``
    × the median distance of the starts from the common end point, links them (single linkage).
    Groups are ordered by their first demonstration; indices within a group ascend.
    """
    fraction = validation.positive("fraction", fraction)
    demo_list = list(demos)
    if not demo_list:
        raise ValueError("distinct_motions needs at least one demonstration")
    starts = np.stack([validation.finite_array("demonstration pos", d.pos, ndim=2)[0] for d in demo_list])
    ends = np.stack([np.asarray(d.pos)[-1] for d in demo_list])
    radius = np.linalg.norm(starts - ends.mean(axis=0), axis=1)
    threshold = fraction * float(np.median(radius))
    dist = np.linalg.norm(starts[:, None, :] - starts[None, :, :], axis=2)
    label = np.arange(len(demo_list))
    for _ in range(len(demo_list)):  # propagate the smallest label through the links
        linked = np.where(dist < threshold, label[None, :], len(demo_list))
        new = np.minimum(label, linked.min(axis=1))
        if np.array_equal(new, label):
            break
        label = new
    groups: dict[int, list[int]] = {}
    for i, lab in enumerate(label):
        groups.setdefault(int(lab), []).append(i)
    return sorted(groups.values(), key=lambda g: g[0])


def first_demonstrations(name: str, n_samples: int = N_SAMPLES) -> tuple[list[Demonstration], list[int]]:
    """The first demonstration of each motion of LASA set ``name`` (sub-sampled) and their indices."""
    motion = lasa.load(name)
    firsts = [g[0] for g in distinct_motions(motion.demos)]
    return [motion.demos[i].subsample(n_samples) for i in firsts], firsts


@dataclass
class CaseResult:
    """One case on one LASA set: the final model, its reproductions, its updates."""

    case: int
    label: str
    model: Any
    paths: list[np.ndarray]
    converged: np.ndarray
    update_times: list[float] = field(default_factory=list)
    kept: list[tuple[int, int]] = field(default_factory=list)


@dataclass
class SetResult:
    """Everything about one ``Multi_Models_*`` set."""

    name: str
    demos: list[Demonstration]
    demo_indices: list[int]
    full: list[Demonstration]
    cases: dict[Any, CaseResult]
    initial_violation: list[float]
    rows: list[dict]
    clfs: dict[int, WSAQF] = field(default_factory=dict)
    """The CLFs used, by the number of motions each was learned on (1: the initial one)."""


def _timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    gc_was = gc.isenabled()
    gc.disable()  # a collection inside a 5 ms update would dominate it
    try:
        t0 = time.perf_counter()
        out = fn()
        return out, time.perf_counter() - t0
    finally:
        if gc_was:
            gc.enable()


def _reproduce(model: Any, demos: list[Demonstration]) -> tuple[list[np.ndarray], np.ndarray]:
    starts = np.stack([d.pos[0] for d in demos])
    roll = rollout(model, starts, dt=DT, duration=DURATION, tol=TOL)
    return [roll.x[i] for i in range(len(demos))], roll.converged


def _violation(model: CLFDM, demo: Demonstration) -> float:
    """Share of a demonstration's moving points along which the model's CLF would grow."""
    g = model.clf_.gradient(demo.pos)
    moving = np.linalg.norm(demo.vel, axis=1) > 0
    return float(np.mean(np.einsum("ni,ni->n", g[moving], demo.vel[moving]) > 0))


def run_set(
    name: str,
    c_bar: float = C_BAR,
    c_bar_sensitivity: Sequence[float] = C_BAR_SENSITIVITY,
    n_restarts: int = 3,
    clfs: Mapping[int, WSAQF] | None = None,
) -> SetResult:
    """The three cases (and case 3 at the extra thresholds) on one LASA multi-model set.

    ``clfs``: CLFs to use instead of learning them, by the number of motions each was learned on
    (:func:`load_clfs`); without, every CLF is learned.
    """
    demos, indices = first_demonstrations(name)
    motion = lasa.load(name)
    full = [motion.demos[i] for i in indices]
    clf_params: dict[str, Any] = {**GP_PARAMS, "n_components": N_COMPONENTS, "n_restarts": n_restarts}
    if clfs is not None:
        absent = [n for n in range(1, len(demos) + 1) if n not in clfs]
        if absent:
            raise ValueError(f"{name}: no CLF given for the first {absent} motion(s)")

    def clfdm(n: int) -> CLFDM:
        given = None if clfs is None else clfs[n]
        return CLFDM(**clf_params).fit(demos[0] if n == 1 else demos[:n], clf=given)

    initial = clfdm(1)
    learned = {1: initial.clf_}
    rds_params = {**GP_PARAMS, "t_f": T_F}
    case1 = CaseResult(1, CASE_NAMES[1], copy.deepcopy(initial), [], np.zeros(0, bool))
    case2 = CaseResult(2, CASE_NAMES[2], initial, [], np.zeros(0, bool))
    variants: dict[Any, CaseResult] = {}
    for c in (c_bar, *c_bar_sensitivity):
        key = 3 if c == c_bar else ("3", float(c))
        base = copy.deepcopy(initial)
        variants[key] = CaseResult(
            3, CASE_NAMES[3], CLFDMRDS.on_base(base, {**rds_params, "c_bar": c}), [], np.zeros(0, bool)
        )
    for i, demo in enumerate(demos[1:], start=1):
        _, t1 = _timed(partial(case1.model.partial_fit, demo))
        case1.update_times.append(t1)
        case2.model, t2 = _timed(partial(clfdm, i + 1))
        case2.update_times.append(t2)
        learned[i + 1] = case2.model.clf_
        for res in variants.values():
            _, t3 = _timed(partial(res.model.partial_fit, demo))
            res.update_times.append(t3)
            res.kept.append((res.model.n_kept_, res.model.n_offered_))
    cases: dict[Any, CaseResult] = {1: case1, 2: case2, **variants}
    for res in cases.values():
        res.paths, res.converged = _reproduce(res.model, demos)
    violation = [_violation(initial, d) for d in demos]
    rows = _rows(name, demos, indices, full, cases)
    return SetResult(name, demos, indices, full, cases, violation, rows, learned)


def clf_model_path(models: Path, name: str, n_motions: int) -> Path:
    """The file of set ``name``'s CLF learned on its first ``n_motions`` motions:
    ``<models>/clf/<name>/motions_<n>.npz``."""
    name = validation.choice("name", name, list(lasa.MULTI_NAMES))
    n_motions = validation.positive_int("n_motions", n_motions)
    return Path(models) / "clf" / name / f"motions_{n_motions}.npz"


def save_clfs(models: Path, res: SetResult, n_restarts: int) -> list[Path]:
    """Write ``res``'s CLFs (:func:`clf_model_path`), with the kernel and protocol in their metadata."""
    paths = []
    for n, clf in sorted(res.clfs.items()):
        path = clf_model_path(models, res.name, n)
        path.parent.mkdir(parents=True, exist_ok=True)
        meta = {
            "set": res.name,
            "motions": n,
            "demo_indices": res.demo_indices[:n],
            "n_samples": N_SAMPLES,
            "n_components": N_COMPONENTS,
            "n_restarts": n_restarts,
            "command": COMMAND,
            "blas_kernel": blas_kernel(),
        }
        paths.append(persistence.save(clf, path, metadata=meta))
    return paths


def load_clfs(models: Path, name: str) -> dict[int, WSAQF]:
    """Set ``name``'s committed CLFs (every ``n`` from 1 to its number of motions) from ``models``."""
    n = len(first_demonstrations(name)[0])
    paths = {i: clf_model_path(models, name, i) for i in range(1, n + 1)}
    absent = [str(p) for p in paths.values() if not p.is_file()]
    if absent:
        raise FileNotFoundError(f"no CLF model file {', '.join(absent)} (written by `{COMMAND}`)")
    return {i: persistence.load(p, WSAQF) for i, p in paths.items()}


def _c_bar_of(key: Any) -> float | None:
    if key == 3:
        return C_BAR
    if isinstance(key, tuple):
        return float(key[1])
    return None


def _rows(
    name: str,
    demos: list[Demonstration],
    indices: list[int],
    full: list[Demonstration],
    cases: dict[Any, CaseResult],
) -> list[dict]:
    empty = {
        "record": "",
        "case": 0,
        "primary": True,
        "c_bar_mm_s": None,
        "motion_set": name,
        "motion": 0,
        "demo_index": 0,
        "increment": None,
        "sea_mm2": None,
        "sea_full_mm2": None,
        "shape_error_mm2": None,
        "sea_floor_mm2": None,
        "converged": None,
        "final_error_mm": None,
        "update_time_s": None,
        "points_kept": None,
        "points_offered": None,
    }
    rows = []
    for key, res in cases.items():
        primary = not isinstance(key, tuple)
        for j, (demo, ref_full, path) in enumerate(zip(demos, full, res.paths, strict=True)):
            rows.append(
                {
                    **empty,
                    "record": "reproduction",
                    "case": res.case,
                    "primary": primary,
                    "c_bar_mm_s": _c_bar_of(key),
                    "motion": j,
                    "demo_index": indices[j],
                    "sea_mm2": metrics.swept_error_area(path, demo.pos),
                    "sea_full_mm2": metrics.swept_error_area(path, ref_full.pos),
                    "shape_error_mm2": metrics.shape_error(path, demo.pos),
                    "sea_floor_mm2": metrics.swept_error_area(ref_full.pos, demo.pos),
                    "converged": bool(res.converged[j]),
                    "final_error_mm": float(np.linalg.norm(path[-1] - demo.pos[-1])),
                }
            )
        for k, t in enumerate(res.update_times):
            kept = res.kept[k] if res.kept else (None, None)
            rows.append(
                {
                    **empty,
                    "record": "update",
                    "case": res.case,
                    "primary": primary,
                    "c_bar_mm_s": _c_bar_of(key),
                    "motion": k + 1,
                    "demo_index": indices[k + 1],
                    "increment": k + 1,
                    "update_time_s": t,
                    "points_kept": kept[0],
                    "points_offered": kept[1],
                }
            )
    return rows


def run(
    out: Path,
    figures: bool = True,
    names: Sequence[str] = lasa.MULTI_NAMES,
    c_bar_sensitivity: Sequence[float] = C_BAR_SENSITIVITY,
    n_restarts: int = 3,
    models: Path | None = None,
) -> list[dict]:
    """Run the experiment on ``names``; write ``multimodel.csv``, ``.md`` (and ``.png``) to ``out``.

    The CLFs learned are saved to ``out/models/clf/`` (:func:`save_clfs`); with ``models`` (a directory
    such a run wrote, e.g. ``results/paper/models``) they are loaded from there instead (re-scoring).
    """
    names = tuple(names)
    if not names:
        raise ValueError("names must list at least one Multi_Models set")
    for n in names:
        validation.choice("names", n, list(lasa.MULTI_NAMES))
    sens = tuple(validation.positive("c_bar_sensitivity", c) for c in c_bar_sensitivity)
    models = None if models is None else Path(models)
    given = {n: load_clfs(models, n) for n in names} if models is not None else {}
    t0 = time.perf_counter()
    results = [run_set(n, c_bar_sensitivity=sens, n_restarts=n_restarts, clfs=given.get(n)) for n in names]
    elapsed = time.perf_counter() - t0
    rows = [r for res in results for r in res.rows]
    out = Path(out)
    if models is None:
        for res in results:
            save_clfs(out / "models", res, n_restarts)
    write_csv(rows, out / "multimodel.csv")
    text = summary_markdown(results, elapsed, models)
    write_markdown(text, out / "multimodel.md", COMMAND + (f" --models {models}" if models else ""))
    if figures:
        figure(results, out / "multimodel.png")
    return rows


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


def summary_markdown(results: Sequence[SetResult], elapsed: float, models: Path | None = None) -> str:
    """Table III beside the paper's, the issue's targets, the units and the normalisation."""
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
    text = "# Incremental learning of multi-model motions: SEDS II and RDS (paper Table III, Fig. 4)\n\n"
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
    vr_mm, vr_m = units_check(results)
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


def units_check(results: Sequence[SetResult]) -> tuple[float, float]:
    """Median V_rmse [mm/s] of ``f_orig`` on its first motion, data in mm and in m (Table II's GP)."""
    mm, m = [], []
    for res in results:
        demo = res.demos[0]
        fm = original_ds(demo)
        mm.append(metrics.velocity_rmse(fm(demo.pos), demo.vel))
        metres = demo.scaled(1e-3)
        fmm = original_ds(metres)
        m.append(1e3 * metrics.velocity_rmse(fmm(metres.pos), metres.vel))
    return float(np.median(mm)), float(np.median(m))


def original_ds(demo: Demonstration) -> GPDS:
    """``f_orig`` of the experiment (Table II's GP) fitted on one demonstration."""
    return GPDS(
        signal_variance=GP_PARAMS["signal_variance"],
        squared_length_scale=GP_PARAMS["squared_length_scale"],
        noise_variance=GP_PARAMS["noise_variance"],
    ).fit(demo)


_MOTION_COLOURS = ("tab:green", "tab:brown", "tab:red")


def figure(results: Sequence[SetResult], path: Path, n_grid: int = 50) -> Path:
    """Paper Fig. 4: one row per case, one panel per set; streamlines, demonstrations, reproductions."""
    from rds_gym.experiments.plots import REPRO_STYLE, plt, save

    cols = len(results)
    fig, axes = plt.subplots(3, cols, figsize=(3.2 * cols, 8.6), squeeze=False)
    titles = {
        1: "(a) initial CLF, GP updated",
        2: "(b) re-trained CLF",
        3: f"(c) initial CLF + RDS, c̄ = {C_BAR:g} mm/s",
    }
    for j, res in enumerate(results):
        pos = np.concatenate([d.pos for d in res.demos])
        lo, hi = pos.min(0), pos.max(0)
        pad = 0.15 * (hi - lo).max()
        lo, hi = np.minimum(lo, 0) - pad, np.maximum(hi, 0) + pad
        gx, gy = np.meshgrid(np.linspace(lo[0], hi[0], n_grid), np.linspace(lo[1], hi[1], n_grid))
        pts = np.c_[gx.ravel(), gy.ravel()]
        for i, c in enumerate((1, 2, 3)):
            ax = axes[i, j]
            model = res.cases[c].model
            field = model.rds_.reshaped_velocity(pts, 1.0) if c == 3 else model(pts)
            ax.streamplot(
                gx,
                gy,
                field[:, 0].reshape(gx.shape),
                field[:, 1].reshape(gx.shape),
                density=1.0,
                color="0.75",
                linewidth=0.6,
                arrowsize=0.6,
            )
            for k, demo in enumerate(res.demos):
                colour = _MOTION_COLOURS[k % len(_MOTION_COLOURS)]
                ax.plot(demo.pos[::3, 0], demo.pos[::3, 1], "o", ms=2.5, mfc="none", color=colour)
            for p in res.cases[c].paths:
                ax.plot(p[:, 0], p[:, 1], **REPRO_STYLE)
            ax.plot(0, 0, "k*", ms=7)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
            if i == 0:
                ax.set_title(res.name, fontsize=9)
            if j == 0:
                ax.set_ylabel(titles[c], fontsize=8)
    fig.suptitle(
        "Multi-model motions: demonstrations (circles, in order green, brown, red), reproductions (blue)"
    )
    return save(fig, path)
