"""Paper Table I / Fig. 3: accuracy of every registered method on the 26 LASA shapes.

One protocol for every row (:data:`PROTOCOL`, written into ``accuracy.md`` by :func:`protocol_text`),
fixed before any number was looked at:

* the paper's Sec. V-A data: first 3 demonstrations of each shape, sub-sampled to 100 samples, the
  last 10 removed, all 90 used for training (no sparsity), settings from the method registry
  (RDS: GP hyper-parameters by maximum marginal likelihood);
* the clock's ``t_f`` by the paper's rule "larger than the demonstration time" (Sec. V-E): the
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
from typing import Any, Literal

import numpy as np

from rds_gym import methods, metrics, validation
from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.experiments.io import markdown_table, triple, write_csv, write_markdown
from rds_gym.experiments.parallel import parallel_map
from rds_gym.generators import as_generator
from rds_gym.integrate import rollout

COMMAND = "rds-gym reproduce accuracy"

# Paper Table I (M_e / Q10 / Q90): SEA in mm², V_rmse in mm/s. The paper has no DMP row.
PAPER_TABLE_I: dict[str, tuple[tuple[float, float, float], tuple[float, float, float]]] = {
    "Linear+RDS": ((124, 25, 604), (5.2, 3.4, 9.0)),
    "Linear+LMDS": ((233, 44, 842), (6.6, 3.2, 32.4)),
    "SEDS": ((366, 73, 584), (11.5, 8.2, 30.9)),
    "SEDS+RDS": ((81, 27, 251), (2.0, 1.0, 3.2)),
    "SEDS+LMDS": ((195, 66, 437), (6.2, 2.4, 13.3)),
}

TABLE_METHODS = ("Linear+RDS", "Linear+LMDS", "SEDS", "SEDS+RDS", "SEDS+LMDS", "DMP", "Linear+RDS-gated")
"""The rows of Table I, in order; the last is rds-gym's variant (:mod:`rds_gym.rds_variants`)."""

N_HELDOUT = 4  # LASA has 7 demonstrations per shape; the paper trains on the first 3
TIME_INDEXED = ("DMP",)
"""Methods without a velocity field (their command depends on their own time, not only on ``x``):
their ``V_rmse`` is taken along their own reproduction from the demonstration's start, at its time
stamps (see :func:`trajectory_vrmse`)."""


@dataclass(frozen=True)
class Protocol:
    """Every free choice of the accuracy test, in one place (see the module docs).

    Attributes
    ----------
    n_demos, n_samples, n_drop : the paper's data: first ``n_demos`` demonstrations, ``n_samples``
        samples each, the last ``n_drop`` removed for training.
    t_f_factor : ``t_f = t_f_factor ×`` the longest training demonstration's duration (methods
        with a clock only).
    velocities : ``"recorded"`` (LASA's recorded velocities at the kept samples) or
        ``"finite-difference"`` (``np.gradient`` of the kept positions).
    offset : sub-sampling offset, in full-rate samples: indices ``round(linspace(offset, T-1, n))``.
    dt : integration step (s).
    tol : a full rollout ends once within ``tol`` (mm) of the goal with the method's input off.
    arrival_tol : radius (mm) of the first arrival at which the second reproduction is cut.
    """

    n_demos: int = 3
    n_samples: int = 100
    n_drop: int = 10
    t_f_factor: float = methods.T_F_FACTOR
    velocities: Literal["recorded", "finite-difference"] = "recorded"
    offset: int = 0
    dt: float = 0.01
    tol: float = 0.1
    arrival_tol: float = 1.0

    def __post_init__(self) -> None:
        validation.positive("t_f_factor", self.t_f_factor)
        validation.choice("velocities", self.velocities, ["recorded", "finite-difference"])
        validation.non_negative_int("offset", self.offset)
        validation.positive("dt", self.dt)
        validation.positive("arrival_tol", self.arrival_tol)


PROTOCOL = Protocol()


def protocol_text(protocol: Protocol = PROTOCOL) -> str:
    """The protocol in words (for ``accuracy.md`` and the README)."""
    vel = (
        "the recorded LASA velocities at the kept samples"
        if protocol.velocities == "recorded"
        else "finite differences of the kept positions"
    )
    return (
        f"**Protocol** (one for every row, fixed before any number was looked at). Data as the paper's "
        f"Sec. V-A: the first {protocol.n_demos} demonstrations of each of the 26 LASA shapes, "
        f"sub-sampled to {protocol.n_samples} samples (offset {protocol.offset}), velocities = {vel}, "
        f"the last {protocol.n_drop} samples removed, all {protocol.n_samples - protocol.n_drop} "
        "points used (no sparsity); every method with its registry defaults (RDS and LMDS: GP "
        "hyper-parameters by maximum marginal likelihood, the length bounded to 0.1-0.3 × the data's "
        "extent). Clock: the paper says it used t_f larger than the demonstration time, so "
        f"t_f = {protocol.t_f_factor:g} × the longest training demonstration of the shape (longer than "
        "each reproduced demonstration), the same rule for every method with a clock and never tuned "
        "against the paper's numbers. One reproduction from each training demonstration's start, each "
        f"rolled out on its own (RK4, dt = {protocol.dt:g} s) until it converges (within "
        f"{protocol.tol:g} mm with the input off); each reproduction is scored twice: the full rollout, "
        f"and the rollout stopped at its first arrival within {protocol.arrival_tol:g} mm of the goal "
        "(independent of t_f). SEA as the paper: the reproduction re-sampled equidistantly along its "
        "path to the 100 samples of the demonstration it starts from (not the trimmed 90); shape error: "
        "the floor-free variant (both paths re-sampled along their arc length). V_rmse: the field with "
        "the clock on (s = 1) at the training points against their velocities, and at the points of the "
        f"{N_HELDOUT} held-out demonstrations of the shape (same sub-sampling)."
    )


# -- data ---------------------------------------------------------------------------------------------
def subsample(demo: Demonstration, protocol: Protocol = PROTOCOL) -> Demonstration:
    """``protocol.n_samples`` samples of ``demo`` from index ``protocol.offset`` to its last (the goal)."""
    n = demo.n_samples
    if protocol.offset >= n - protocol.n_samples:
        raise ValueError(f"offset {protocol.offset} leaves fewer than {protocol.n_samples} samples of {n}")
    idx = np.round(np.linspace(protocol.offset, n - 1, protocol.n_samples)).astype(int)
    pos, t = demo.pos[idx], demo.t[idx]
    vel = demo.vel[idx] if protocol.velocities == "recorded" else np.gradient(pos, t, axis=0)
    return Demonstration(pos, vel, t)


def reference_demos(shape: str, protocol: Protocol = PROTOCOL) -> list[Demonstration]:
    """The demonstrations scored against: sub-sampled, ending at the goal like the reproductions."""
    return [subsample(d, protocol) for d in lasa.load(shape).demos[: protocol.n_demos]]


def training_demos(shape: str, protocol: Protocol = PROTOCOL) -> list[Demonstration]:
    """The paper's training set of one shape: the reference demonstrations without their last samples."""
    return [d.drop_last(protocol.n_drop) for d in reference_demos(shape, protocol)]


def heldout_demos(shape: str, protocol: Protocol = PROTOCOL) -> list[Demonstration]:
    """The shape's other demonstrations, prepared like the training set (for held-out V_rmse)."""
    demos = lasa.load(shape).demos[protocol.n_demos : protocol.n_demos + N_HELDOUT]
    return [subsample(d, protocol).drop_last(protocol.n_drop) for d in demos]


# -- methods ------------------------------------------------------------------------------------------
def resolve_method(name: str) -> methods.Method | None:
    """The method ``name`` from the registry, else from :mod:`rds_gym.rds_variants`; ``None`` if neither."""
    if name in methods.method_names():
        return methods.get_method(name)
    from rds_gym import rds_variants

    return next((m for m in rds_variants.METHODS if m.name == name), None)


def available_methods(names: tuple[str, ...] = TABLE_METHODS) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``(available, missing)`` among ``names``."""
    have = tuple(n for n in names if resolve_method(n) is not None)
    return have, tuple(n for n in names if n not in have)


def fit_learner(name: str, demos: list[Demonstration], protocol: Protocol = PROTOCOL, **overrides: Any):
    """Fit method ``name`` on ``demos`` with the protocol's ``t_f``; returns the fitted learner."""
    method = resolve_method(name)
    if method is None:
        raise ValueError(f"method {name!r} is not registered; registered: {list(methods.method_names())}")
    if "t_f" in method.defaults and "t_f" not in overrides:
        overrides["t_f"] = methods.t_f_rule(protocol.t_f_factor)(demos)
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
    """One reproduction from ``start``: ``(full path, path up to first arrival, Rollout)``."""
    roll = rollout(
        generator,
        start[None, :],
        dt=protocol.dt,
        duration=duration,
        tol=protocol.tol,
        arrival_tol=protocol.arrival_tol,
    )
    return roll.x[0], roll.until_arrival(0), roll


def reproduce_shape(
    shape: str, method: str = "Linear+RDS", protocol: Protocol = PROTOCOL, keep_model: bool = False
) -> ShapeResult:
    """Fit ``method`` on one shape under ``protocol``; reproduce and score each training demonstration."""
    refs = reference_demos(shape, protocol)
    demos = training_demos(shape, protocol)
    t0 = time.perf_counter()
    learner = fit_learner(method, demos, protocol)
    fit_time = time.perf_counter() - t0
    gen = as_generator(learner)
    goal = np.asarray(gen.goal, dtype=float)
    duration = float(gen.off_time) + max(d.duration for d in refs) + 10.0
    timed = method in TIME_INDEXED
    vr_held = pooled_vrmse(gen, heldout_demos(shape, protocol), timed, protocol)
    gp = getattr(learner, "gp_", None)
    length = float(np.sqrt(gp.get_params()["squared_length_scale"])) if gp is not None else float("nan")
    rows, paths, arrival_paths = [], [], []
    for i, (demo, ref) in enumerate(zip(demos, refs, strict=True)):
        path, to_arrival, roll = reproduce(gen, demo.pos[0], protocol, duration)
        arrived = bool(roll.arrival_index[0] >= 0)
        paths.append(path)
        arrival_paths.append(to_arrival)
        rows.append(
            {
                "method": method,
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
                "t_f_s": float(getattr(learner, "t_f", float("nan"))),
                "demo_duration_s": ref.duration,
                "n_train": int(getattr(learner, "n_train", 0)),
                "length_mm": length,
                "fit_time_s": fit_time,
            }
        )
    return ShapeResult(method, shape, demos, paths, arrival_paths, rows, learner if keep_model else None)


def _job(args: tuple[str, str, Protocol]) -> ShapeResult:
    method, shape, protocol = args
    return reproduce_shape(shape, method, protocol)


def run_table(
    method_names: tuple[str, ...],
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    protocol: Protocol = PROTOCOL,
    workers: int | None = None,
    label: str = "accuracy",
) -> list[ShapeResult]:
    """Every (method, shape) of the table under ``protocol``, in parallel over jobs."""
    return run_jobs([(m, s, protocol) for m in method_names for s in shapes], workers, label)


def run_jobs(
    jobs: list[tuple[str, str, Protocol]], workers: int | None = None, label: str = "accuracy"
) -> list[ShapeResult]:
    """:func:`reproduce_shape` for each ``(method, shape, protocol)``, in worker processes, in order."""
    return parallel_map(_job, jobs, workers=workers, label=label)


# -- the experiment -----------------------------------------------------------------------------------
def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    figures: bool = True,
    methods_: tuple[str, ...] = TABLE_METHODS,
    workers: int | None = None,
) -> list[dict]:
    """Table I on ``shapes``: ``accuracy.csv``, ``accuracy.md`` and the figures in ``out``."""
    t0 = time.perf_counter()
    have, missing = available_methods(methods_)
    results = run_table(have, shapes, PROTOCOL, workers)
    elapsed = time.perf_counter() - t0
    rows = [r for res in results for r in res.rows]
    write_csv(rows, out / "accuracy.csv")
    text = summary_markdown(rows, have, missing, elapsed, workers_used(workers))
    write_markdown(text, out / "accuracy.md", COMMAND)
    if figures:
        _figures(out, results, shapes)
    return rows


def workers_used(workers: int | None) -> int:
    from rds_gym.experiments.parallel import default_workers

    return default_workers() if workers is None else int(workers)


FIGURES = {
    "Linear+RDS": ("accuracy_linear_rds.png", "Linear DS + RDS (paper Fig. 3a)"),
    "SEDS+RDS": ("accuracy_seds_rds.png", "SEDS + RDS (paper Fig. 3b)"),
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


def summary_markdown(
    rows: list[dict], have: tuple[str, ...], missing: tuple[str, ...], elapsed: float, workers: int = 1
) -> str:
    table = []
    for name in TABLE_METHODS:
        if name in have:
            sel = [r for r in rows if r["method"] == name]
            arrived = sum(bool(r["arrived"]) for r in sel)
            table.append(
                [
                    f"{name} (rds-gym)",
                    triple([r["sea_mm2"] for r in sel], 0),
                    triple([r["sea_arrival_mm2"] for r in sel], 0),
                    triple([r["shape_error_mm2"] for r in sel], 0),
                    triple([r["vrmse_mm_s"] for r in sel], 1),
                    triple([r["vrmse_heldout_mm_s"] for r in sel if r["demo"] == 0], 1),
                    f"{arrived} / {len(sel)}",
                ]
            )
        elif name in missing:
            table.append([f"{name} (rds-gym)", "not registered", "", "", "", "", ""])
        if name in PAPER_TABLE_I:
            table.append([f"{name} (paper)", _paper(name, 0), "", "", _paper(name, 1), "", "78"])
    text = "# Accuracy on the LASA dataset (paper Table I)\n\n"
    text += markdown_table(
        [
            "Method",
            "SEA [mm²] full rollout",
            "SEA [mm²] to 1st arrival (1 mm)",
            "shape error [mm²] (floor-free)",
            "V_rmse [mm/s] training points",
            "V_rmse [mm/s] held-out demos",
            "arrived within 1 mm",
        ],
        table,
    )
    text += (
        "\nEvery cell: median / Q10 / Q90 over the reproductions (V_rmse held-out: over the shapes). "
        f"{', '.join(TIME_INDEXED)}: no velocity field, its V_rmse is along its own reproduction from "
        "each demonstration's start, at the demonstration's time stamps.\n\n"
    )
    text += protocol_text() + "\n\n"
    text += _targets(rows, have)
    if missing:
        text += (
            f"\nNot registered when this ran: {', '.join(missing)} (rows listed as such; "
            "`rds_gym.methods.method_names()` lists what is).\n"
        )
    n_shapes = len({r["shape"] for r in rows})
    text += (
        f"\n{len(rows)} reproductions over {n_shapes} shapes, {len(have)} methods; wall time "
        f"{elapsed:.0f} s with {workers} worker process(es), training included.\n"
    )
    return text


def _targets(rows: list[dict], have: tuple[str, ...]) -> str:
    """The paper's claims, checked against the measurement (text only; no number is adjusted)."""
    lines = ["**The paper's claims, measured.**"]
    stats = {m: method_stats(rows, m) for m in have}
    if "SEDS+RDS" in stats:
        sea, vr = stats["SEDS+RDS"]["sea_mm2"][0], stats["SEDS+RDS"]["vrmse_mm_s"][0]
        lines.append(
            f"- SEDS+RDS median SEA {sea:.0f} mm² (paper 81: {'met' if sea <= 81 else 'not met'}), "
            f"median V_rmse {vr:.1f} mm/s (paper 2.0: {'met' if vr <= 2.0 else 'not met'})."
        )
    for base in ("Linear", "SEDS"):
        r, lm = f"{base}+RDS", f"{base}+LMDS"
        if r in stats and lm in stats:
            for key, what in (("sea_mm2", "median SEA"), ("vrmse_mm_s", "median V_rmse")):
                a, b = stats[r][key][0], stats[lm][key][0]
                verdict = "RDS better, as the paper" if a < b else "LMDS better, unlike the paper"
                lines.append(f"- {r} vs {lm}, {what}: {a:.3g} vs {b:.3g} ({verdict}).")
    if "Linear+RDS" in stats and "Linear+RDS-gated" in stats:
        p, g = stats["Linear+RDS"], stats["Linear+RDS-gated"]
        lines.append(
            f"- Near-goal spurious equilibria (see equilibria.md): Linear+RDS full-rollout SEA Q90 "
            f"{p['sea_mm2'][2]:.0f} mm² against {p['sea_arrival_mm2'][2]:.0f} mm² when stopped at the "
            f"first arrival; the gated variant {g['sea_mm2'][2]:.0f} / {g['sea_arrival_mm2'][2]:.0f} mm²."
        )
    if len(lines) == 1:
        lines.append("- (needs SEDS+RDS or an RDS/LMDS pair registered)")
    return "\n".join(lines) + "\n"


def with_protocol(**changes: Any) -> Protocol:
    """:data:`PROTOCOL` with some fields changed (for sensitivity studies)."""
    return replace(PROTOCOL, **changes)
