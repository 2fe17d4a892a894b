"""Paper Sec. V-B, Table III, Fig. 3: incremental learning of multi-model motions, SEDS II and RDS.

The experiment (the cases' updates, reproductions and scores, the units check, Fig. 3); the settings,
cases and result types are defined in :mod:`rds_gym.experiments.table_iii`, the report ``multimodel.md``
in :mod:`rds_gym.experiments.multimodel_report`.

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
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import metrics, persistence, validation
from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.ds.clfdm import CLFDM
from rds_gym.ds.gpds import GPDS
from rds_gym.ds.wsaqf import WSAQF
from rds_gym.experiments.io import blas_kernel, write_csv, write_markdown
from rds_gym.experiments.multimodel_report import summary_markdown
from rds_gym.experiments.table_iii import (
    C_BAR,
    C_BAR_SENSITIVITY,
    CASE_NAMES,
    DT,
    DURATION,
    GP_PARAMS,
    N_COMPONENTS,
    N_SAMPLES,
    START_GROUP_FRACTION,
    T_F,
    TOL,
    CaseResult,
    SetResult,
)
from rds_gym.generators.clfdm_rds import CLFDMRDS
from rds_gym.generators.integrate import rollout

COMMAND = "rds-gym reproduce multimodel"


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
    text = summary_markdown(results, units_check(results), elapsed, models)
    write_markdown(text, out / "multimodel.md", COMMAND + (f" --models {models}" if models else ""))
    if figures:
        figure(results, out / "multimodel.png")
    return rows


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
    """Paper Fig. 3: one row per case, one panel per set; streamlines, demonstrations, reproductions."""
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
