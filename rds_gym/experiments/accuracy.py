"""Paper Table I / Fig. 2: accuracy of every registered method on the 26 LASA shapes.

The experiment (protocol, fits, reproductions, scores); the rows are defined in
:mod:`rds_gym.experiments.table_i`, the report ``accuracy.md`` in :mod:`rds_gym.experiments.accuracy_report`.

One protocol for every row (:data:`PROTOCOL`, written into ``accuracy.md`` by :func:`protocol_text`).
Its history, as the commits show it: ``t_f`` was 10 s at first, then ``0.9 ×`` and ``0.92 ×`` the
longest demonstration ("chosen from rds-gym reproduce tf-sweep", with Linear+RDS numbers committed),
and only then the rule below (``1.2 ×``, from the paper's "larger than the demonstration time"), so
``t_f`` was *not* fixed before any number was looked at; the rest was not changed after:

* the paper's Sec. V-A data: first 3 demonstrations of each shape, sub-sampled to 100 samples, the
  last 10 removed, all 90 used for training (no sparsity), settings from the method registry
  (RDS: GP hyper-parameters by maximum marginal likelihood, in the regimes of
  :data:`~rds_gym.experiments.table_i.GP_REGIMES`);
* the clock's ``t_f`` by the paper's rule "larger than the demonstration time" (Sec. V-D): the
  registry's default, ``T_F_FACTOR = 1.2 ×`` the longest training demonstration, which is longer
  than every reproduced demonstration; the same rule for every method with a clock, never tuned;
* one reproduction from each training demonstration's start, each rolled out on its own;
* each reproduction scored twice: the full rollout (until it converges), and the rollout stopped at
  its first arrival within 1 mm of the goal (independent of ``t_f``);
* SEA as the paper (reproduction re-sampled equidistantly along its path, against the 100-sample
  demonstration), beside the floor-free :func:`rds_gym.metrics.shape_error`;
* ``V_rmse`` of the field with the clock on (``s = 1``) on the training points, and on the 4
  held-out demonstrations of the shape (same sub-sampling).

``rds-gym reproduce sensitivity`` shows how much of the table is owed to the protocol's free choices
(``t_f``, the velocity convention, the sub-sampling offset).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import catalogue, metrics, persistence, validation
from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.ds.seds import SEDS
from rds_gym.experiments.accuracy_protocol import (
    PROTOCOL,
    Protocol,
    heldout_demos,
    protocol_summary,
    protocol_text,
    reference_demos,
    training_demos,
)
from rds_gym.experiments.accuracy_report import summary_markdown
from rds_gym.experiments.gp_fits import gp_lengths, refit_gps
from rds_gym.experiments.io import blas_kernel, write_csv, write_markdown
from rds_gym.experiments.parallel import parallel_map
from rds_gym.experiments.table_i import (
    GP_REGIMES,
    REFIT_READINGS,
    TABLE_METHODS,
    TABLE_ROWS,
    TIME_INDEXED,
    Row,
    row_spec,
)
from rds_gym.generators.base import as_generator
from rds_gym.generators.integrate import StepSizeError, rollout, rollout_refined
from rds_gym.generators.lmds import LMDS
from rds_gym.generators.rds import RDS
from rds_gym.registry import Method

COMMAND = "rds-gym reproduce accuracy"


# -- methods ------------------------------------------------------------------------------------------
def resolve_method(name: str) -> Method | None:
    """The registered method ``name``; ``None`` if there is none."""
    return catalogue.get_method(name) if name in catalogue.method_names() else None


def available_methods(names: tuple[str, ...] = TABLE_METHODS) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``(available, missing)`` among ``names``."""
    have = tuple(n for n in names if resolve_method(n) is not None)
    return have, tuple(n for n in names if n not in have)


def fit_learner(name: str, demos: list[Demonstration], protocol: Protocol = PROTOCOL, **overrides: Any):
    """Fit method ``name`` on ``demos`` with the protocol's ``t_f``; returns the fitted learner."""
    method = resolve_method(name)
    if method is None:
        raise ValueError(f"method {name!r} is not registered; registered: {list(catalogue.method_names())}")
    if "t_f" in method.defaults and "t_f" not in overrides:
        overrides["t_f"] = catalogue.t_f_rule(protocol.t_f_factor)(demos)
    dim = demos[0].dim
    learner = method.build(dim, np.zeros(dim), **method.params(demos, **overrides))
    learner.fit(demos)
    return learner


def field_velocity(generator: Any, x: np.ndarray) -> np.ndarray:
    """The generator's velocity at ``x`` in its initial state (RDS: the clock on, ``s = 1``)."""
    gen = as_generator(generator)
    return np.asarray(gen.velocity(x, gen.initial_state(x)))


def trajectory_velocities(generator: Any, demo: Demonstration, protocol: Protocol = PROTOCOL) -> np.ndarray:
    """The generator's velocity along its reproduction from ``demo``'s start, at ``demo``'s time stamps."""
    t = demo.t - demo.t[0]
    roll = rollout(generator, demo.pos[0], dt=protocol.dt, duration=float(t[-1]) + protocol.dt, tol=1e-12)
    return np.stack([np.interp(t, roll.t, roll.xdot[0, :, j]) for j in range(demo.dim)], axis=1)


def demo_velocities(generator: Any, demo: Demonstration, time_indexed: bool, protocol: Protocol = PROTOCOL):
    """What ``V_rmse`` compares with ``demo.vel``: the field at the demonstrated positions (clock on),
    or, for a time-indexed method, its velocity along its own reproduction."""
    if time_indexed:
        return trajectory_velocities(generator, demo, protocol)
    return field_velocity(generator, demo.pos)


def pooled_vrmse(
    generator: Any, demos: list[Demonstration], time_indexed: bool = False, protocol: Protocol = PROTOCOL
) -> float:
    """``V_rmse`` over all points of ``demos`` pooled."""
    pred = np.concatenate([demo_velocities(generator, d, time_indexed, protocol) for d in demos])
    return metrics.velocity_rmse(pred, np.concatenate([d.vel for d in demos]))


# -- one shape ----------------------------------------------------------------------------------------
@dataclass
class ShapeResult:
    """One method on one shape: its reproductions and their rows (``model`` only when asked for)."""

    method: str
    shape: str
    demos: list[Demonstration]
    paths: list[np.ndarray]
    arrival_paths: list[np.ndarray]
    rows: list[dict]
    model: Any = field(default=None, repr=False)


def reproduce(generator: Any, start: np.ndarray, protocol: Protocol, duration: float):
    """One reproduction from ``start``: ``(full path, path up to first arrival, Rollout)``.

    RK4 at ``protocol.dt``; where a fitted model is so stiff that this step is beyond RK4's
    stability limit (the numbers would be the integrator's, not the model's), the step is divided
    (:func:`~rds_gym.generators.integrate.rollout_refined`; the row's ``rollout_dt_s`` says so).
    """
    roll = rollout_refined(
        generator,
        start[None, :],
        dt=protocol.dt,
        duration=duration,
        tol=protocol.tol,
        arrival_tol=protocol.arrival_tol,
    )
    return roll.x[0], roll.until_arrival(0), roll


SEDS_MODEL_DIR = Path("models") / "seds"
"""Where :func:`run` saves each shape's fitted SEDS (rds-gym's safe format), relative to its output."""


def fit_seds(shape: str, demos: list[Demonstration]) -> SEDS:
    """The shape's SEDS with the registry's settings, fitted on ``demos`` (rows SEDS, SEDS+RDS, SEDS+LMDS)."""
    method = catalogue.get_method("SEDS")
    return method.build(demos[0].dim, np.zeros(demos[0].dim), **method.params(demos)).fit(demos)


def seds_model_path(models: Path, shape: str, subsampling: str = "linspace") -> Path:
    """The file of ``shape``'s SEDS under a models directory (``<models>/seds/<shape>.npz``; trained on
    the authors' sub-sampling: ``<models>/seds_1to10/<shape>.npz``)."""
    sub = "seds" if subsampling == "linspace" else "seds_1to10"
    return Path(models) / sub / f"{validation.choice('shape', shape, list(lasa.NAMES))}.npz"


def base_for(row: Row, shape: str, demos: list[Demonstration], models: Path | None = None) -> tuple[Any, str]:
    """The base DS of a ``"seds"`` / ``"authors"`` row and its kind (``"seds"`` or ``"gmr"``).

    ``"seds"``: loaded from ``models`` (``seds_model_path``) when given, else fitted by :func:`fit_seds`.
    """
    if row.base == "authors":
        from rds_gym.experiments import authors

        return authors.authors_ds(shape)
    if models is not None:
        return persistence.load(seds_model_path(models, shape, row.subsampling), SEDS), "seds"
    if row.subsampling == "authors":  # trained as the authors' models: the 100 samples plus the last
        return fit_seds(shape, reference_demos(shape, replace(PROTOCOL, subsampling="authors"))), "seds"
    return fit_seds(shape, demos), "seds"


def fit_row(
    row: Row | str,
    shape: str,
    demos: list[Demonstration],
    protocol: Protocol = PROTOCOL,
    base: Any = None,
) -> Any:
    """Fit one Table I row on ``demos``; ``base`` is the row's base DS when it has one (:func:`base_for`)."""
    spec = row_spec(row)
    learner = _fit_row(spec, shape, demos, protocol, base)
    if spec.gp in REFIT_READINGS and spec.method != "SEDS":
        refit_gps(learner, demos, spec.gp)
    return learner


def _fit_row(spec: Row, shape: str, demos: list[Demonstration], protocol: Protocol, base: Any) -> Any:
    overrides = dict(GP_REGIMES[spec.gp]) if spec.method != "SEDS" else {}
    if spec.base == "registry":
        return fit_learner(spec.method, demos, protocol, **overrides)
    if base is None:
        raise ValueError(f"row {spec.name!r} needs its base DS (see base_for)")
    if spec.method == "SEDS":
        return base
    method = catalogue.get_method(spec.method)
    if "t_f" in method.defaults and "t_f" not in overrides:
        overrides["t_f"] = catalogue.t_f_rule(protocol.t_f_factor)(demos)
    params = method.params(demos, **overrides)
    params.pop("seds", None)
    cls = RDS if spec.method.endswith("+RDS") else LMDS
    return cls(base, **params).fit(demos)


def reproduce_shape(
    shape: str,
    method: str | Row = "Linear+RDS",
    protocol: Protocol = PROTOCOL,
    keep_model: bool = False,
    base: Any = None,
    base_fit_time: float = 0.0,
    record_unintegrable: bool = False,
) -> ShapeResult:
    """Fit a row (or registry method) on one shape under ``protocol``; reproduce and score each
    training demonstration. ``base``: the row's base DS if it has one (else fitted / loaded here).
    ``record_unintegrable``: a reproduction RK4 cannot integrate even at
    :func:`~rds_gym.generators.integrate.rollout_refined`'s finest step is recorded (SEA ``inf``,
    worse than any, not arrived, not converged; ``rollout_dt_s`` ``nan``; the error in ``note``)
    instead of stopping the table: its field's ``V_rmse`` is still scored."""
    spec = row_spec(method)
    if spec.subsampling != "linspace":  # a row on the authors' sub-sampling takes it whatever the protocol
        protocol = replace(protocol, subsampling=spec.subsampling)  # type: ignore[arg-type]
    refs = reference_demos(shape, protocol)
    demos = training_demos(shape, protocol)
    base_kind = ""
    if spec.base != "registry" and base is None:
        t0 = time.perf_counter()
        base, base_kind = base_for(spec, shape, demos)
        base_fit_time = time.perf_counter() - t0
    elif spec.base != "registry":
        base_kind = "gmr" if type(base).__name__ == "GMRDS" else "seds"
    t0 = time.perf_counter()
    learner = fit_row(spec, shape, demos, protocol, base)
    fit_time = time.perf_counter() - t0 + base_fit_time
    gen = as_generator(learner)
    goal = np.asarray(gen.goal, dtype=float)
    duration = float(gen.off_time) + max(d.duration for d in refs) + 10.0
    timed = spec.method in TIME_INDEXED
    vr_held = pooled_vrmse(gen, heldout_demos(shape, protocol), timed, protocol)
    gps = gp_lengths(learner, spec.gp)
    length = gps[0]["length_mm"] if gps else float("nan")
    binds = next((g["binds"] for g in gps if g["binds"] in ("low", "high")), gps[0]["binds"] if gps else "")
    hp = learner.gp_.get_params() if getattr(learner, "gp_", None) is not None else {}
    t_f = float(getattr(learner, "t_f", float("nan")))
    model_fields = {
        "n_train": int(getattr(learner, "n_train", 0)),
        "length_mm": length,
        "length_bounds_mm": " ".join(f"{g['low_mm']:.3g}-{g['high_mm']:.3g}" for g in gps),
        "lengths_mm": " ".join(f"{g['gp']}:{g['length_mm']:.3g}:{g['binds']}" for g in gps),
        "length_bound_binds": binds,
        "signal_variance": float(hp.get("signal_variance", float("nan"))),
        "squared_length_scale_mm2": float(hp.get("squared_length_scale", float("nan"))),
        "noise_variance": float(hp.get("noise_variance", float("nan"))),
        "gp_regime": spec.gp if gps else "",
        "base": spec.base if spec.base != "registry" else "",
        "base_kind": base_kind,
        "subsampling": spec.subsampling,
        "fit_time_s": fit_time,
    }
    rows, paths, arrival_paths = [], [], []
    for i, (demo, ref) in enumerate(zip(demos, refs, strict=True)):
        try:
            path, to_arrival, roll = reproduce(gen, demo.pos[0], protocol, duration)
        except StepSizeError as err:
            if not record_unintegrable:
                raise
            vr = metrics.velocity_rmse(demo_velocities(gen, demo, timed, protocol), demo.vel)
            rows.append({**_unintegrable_row(spec.name, shape, i, err), "vrmse_mm_s": vr,
                         "vrmse_heldout_mm_s": vr_held, "t_f_s": t_f, "demo_duration_s": ref.duration,
                         **model_fields})  # fmt: skip
            paths.append(np.empty((0, demo.dim)))
            arrival_paths.append(np.empty((0, demo.dim)))
            continue
        arrived = bool(roll.arrival_index[0] >= 0)
        paths.append(path)
        arrival_paths.append(to_arrival)
        rows.append(
            {
                "method": spec.name,
                "shape": shape,
                "demo": i,
                "sea_mm2": metrics.swept_error_area(path, ref.pos, resample="path"),
                "sea_arrival_mm2": metrics.swept_error_area(to_arrival, ref.pos, resample="path"),
                "shape_error_mm2": metrics.shape_error(path, ref.pos),
                "shape_error_arrival_mm2": metrics.shape_error(to_arrival, ref.pos),
                "sea_time_mm2": metrics.swept_error_area(path, ref.pos, resample="time"),
                "sea_trimmed_mm2": metrics.swept_error_area(path, demo.pos, resample="path"),
                "vrmse_mm_s": metrics.velocity_rmse(demo_velocities(gen, demo, timed, protocol), demo.vel),
                "vrmse_heldout_mm_s": vr_held,
                "arrived": arrived,
                "arrival_time_s": float(roll.t[roll.arrival_index[0]]) if arrived else float("nan"),
                "converged": bool(roll.converged[0]),
                "final_error_mm": float(np.linalg.norm(path[-1] - goal)),
                "rollout_s": float(roll.t[-1]),
                "rollout_dt_s": float(roll.t[1] - roll.t[0]),
                "t_f_s": t_f,
                "demo_duration_s": ref.duration,
                **model_fields,
            }
        )
    return ShapeResult(spec.name, shape, demos, paths, arrival_paths, rows, learner if keep_model else None)


def _unintegrable_row(method: str, shape: str, demo: int, err: Exception) -> dict[str, Any]:
    """The row of a reproduction RK4 could not integrate (:func:`reproduce_shape`)."""
    inf, nan = float("inf"), float("nan")
    return {
        "method": method, "shape": shape, "demo": demo,
        "sea_mm2": inf, "sea_arrival_mm2": inf, "shape_error_mm2": inf, "shape_error_arrival_mm2": inf,
        "sea_time_mm2": inf, "sea_trimmed_mm2": inf, "arrived": False, "arrival_time_s": nan,
        "converged": False, "final_error_mm": nan, "rollout_s": nan, "rollout_dt_s": nan,
        "note": f"not integrable: {str(err).split(';')[0]}",
    }  # fmt: skip


def _job(args: tuple[str, str, Protocol]) -> ShapeResult:
    method, shape, protocol = args
    return reproduce_shape(shape, method, protocol)


def shape_rows(
    shape: str, rows: tuple[Row, ...], protocol: Protocol = PROTOCOL, models: Path | None = None
) -> tuple[list[ShapeResult], SEDS | None]:
    """Every row of ``rows`` on one shape, the SEDS base fitted (or loaded from ``models``) once and
    shared; returns the results and that SEDS (``None`` if no row needs it). (The SEDS of rows on the
    authors' sub-sampling: :func:`shape_rows_all`.)"""
    out, seds = shape_rows_all(shape, rows, protocol, models)
    return out, seds.get("linspace")


def shape_rows_all(
    shape: str, rows: tuple[Row, ...], protocol: Protocol = PROTOCOL, models: Path | None = None
) -> tuple[list[ShapeResult], dict[str, SEDS]]:
    """:func:`shape_rows`, with every SEDS base by its sub-sampling (``"linspace"`` / ``"authors"``)."""
    seds_by: dict[str, tuple[Any, float]] = {}
    authors_base, authors_time = None, 0.0
    out = []
    for row in rows:
        base, base_time = None, 0.0
        row_protocol = protocol
        if row.subsampling != "linspace":
            row_protocol = replace(protocol, subsampling=row.subsampling)  # type: ignore[arg-type]
        demos = training_demos(shape, row_protocol)
        if row.base == "seds":
            if row.subsampling not in seds_by:
                t0 = time.perf_counter()
                fitted, _ = base_for(row, shape, demos, models)
                seds_by[row.subsampling] = (fitted, time.perf_counter() - t0)
            base, base_time = seds_by[row.subsampling]
        elif row.base == "authors":
            if authors_base is None:
                t0 = time.perf_counter()
                authors_base, _ = base_for(row, shape, demos)
                authors_time = time.perf_counter() - t0
            base, base_time = authors_base, authors_time
        out.append(reproduce_shape(shape, row, protocol, base=base, base_fit_time=base_time))
    return out, {k: v[0] for k, v in seds_by.items()}


def _shape_job(args: tuple[str, tuple[Row, ...], Protocol, Path | None]) -> tuple[list[ShapeResult], Any]:
    shape, rows, protocol, models = args
    return shape_rows_all(shape, rows, protocol, models)


def run_table(
    method_names: tuple[str, ...],
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    protocol: Protocol = PROTOCOL,
    workers: int | None = None,
    label: str = "accuracy",
) -> list[ShapeResult]:
    """Every (row or method, shape) of the table under ``protocol``, in parallel over jobs."""
    return run_jobs([(m, s, protocol) for m in method_names for s in shapes], workers, label)


def run_jobs(
    jobs: list[tuple[str, str, Protocol]], workers: int | None = None, label: str = "accuracy"
) -> list[ShapeResult]:
    """:func:`reproduce_shape` for each ``(method, shape, protocol)``, in worker processes, in order."""
    return parallel_map(_job, jobs, workers=workers, label=label)


# -- the experiment -----------------------------------------------------------------------------------
def row_available(row: Row) -> bool:
    """Whether a row can run here: its method is registered, and an authors' row finds their models."""
    if resolve_method(row.method) is None:
        return False
    if row.base == "authors":
        from rds_gym.experiments import authors

        return authors.available()
    return True


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    figures: bool = True,
    methods_: tuple[str | Row, ...] | None = None,
    workers: int | None = None,
    models: Path | None = None,
) -> list[dict]:
    """Table I on ``shapes``: ``accuracy.csv``, ``accuracy.md`` and the figures in ``out``.

    ``methods_``: rows (names of :data:`~rds_gym.experiments.table_i.TABLE_ROWS` or registry methods),
    default every row. Each shape's SEDS is fitted once and saved to ``out/models/seds/<shape>.npz``;
    with ``models`` (a directory such a run wrote, e.g. ``results/paper/models``) the committed SEDS
    models are loaded instead of re-trained, so the table is re-scored without SEDS training.
    """
    t0 = time.perf_counter()
    wanted = tuple(row_spec(m) for m in (TABLE_ROWS if methods_ is None else methods_))
    have = tuple(r for r in wanted if row_available(r))
    missing = tuple(r for r in wanted if r not in have)
    models = None if models is None else Path(models)
    if models is not None and any(r.base == "seds" for r in have):
        subs = {r.subsampling for r in have if r.base == "seds"}
        absent = [s for s in shapes for sub in subs if not seds_model_path(models, s, sub).is_file()]
        if absent:
            raise FileNotFoundError(f"no SEDS model for {absent} under {models / 'seds'}")
    jobs = [(s, have, PROTOCOL, models) for s in shapes]
    per_shape = parallel_map(_shape_job, jobs, workers=workers, label="accuracy")
    elapsed = time.perf_counter() - t0
    results = [res for shape_results, _ in per_shape for res in shape_results]
    if models is None:
        for shape, (_, by_sub) in zip(shapes, per_shape, strict=True):
            for sub, seds in by_sub.items():
                path = seds_model_path(out / "models", shape, sub)
                path.parent.mkdir(parents=True, exist_ok=True)
                persistence.save(
                    seds,
                    path,
                    metadata={
                        "shape": shape,
                        "command": COMMAND,
                        "protocol": protocol_summary(replace(PROTOCOL, subsampling=sub)),  # type: ignore[arg-type]
                        "blas_kernel": blas_kernel(),
                    },
                )
    order = {r.name: i for i, r in enumerate(have)}
    results.sort(key=lambda res: order[res.method])
    rows = [r for res in results for r in res.rows]
    write_csv(rows, out / "accuracy.csv")
    text = summary_markdown(rows, tuple(r.name for r in have), tuple(r.name for r in missing),
                            protocol_text(), elapsed, workers, models)  # fmt: skip
    write_markdown(text, out / "accuracy.md", COMMAND + (f" --models {models}" if models else ""))
    if figures:
        _figures(out, results, shapes)
    return rows


FIGURES = {
    "Linear+RDS": ("accuracy_linear_rds.png", "Linear DS + RDS (paper Fig. 2a)"),
    "SEDS+RDS": ("accuracy_seds_rds.png", "SEDS + RDS (paper Fig. 2b)"),
    "Linear+RDS-gated": ("accuracy_linear_rds_gated.png", "Linear DS + RDS-gated (rds-gym's variant)"),
}


def _figures(out: Path, results: list[ShapeResult], shapes: tuple[str, ...]) -> None:
    from rds_gym.experiments import plots

    for name, (fname, title) in FIGURES.items():
        sel = [r for r in results if r.method == name]
        if sel:
            plots.reproductions_grid(sel, out / fname, f"{title}, t_f = {PROTOCOL.t_f_factor:g} × demo")
    if any(r.method == "Linear+RDS" for r in results):
        shape = "GShape" if "GShape" in shapes else shapes[0]
        plots.streamlines(reproduce_shape(shape, "Linear+RDS", keep_model=True), out / "streamlines.png")
