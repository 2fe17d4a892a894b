"""Spurious equilibria of RDS on LASA, near the goal and in the whole workspace (paper Sec. V-D).

The paper's Sec. V-D: RDS has a spurious equilibrium wherever ``u(x) = -f(x)`` with ``s = 1``, which it
calls "improbable in realistic cases". On LASA under the Table I protocol it is the rule: the
demonstrations slow down as they reach the goal, so ``u ≈ -f`` at their last kept points, and the
GP carries that into the data-free ball around the goal (``u(goal) != 0``); and where the GP
extrapolates ``u ≈ -f`` beside the data (Sshape: a trap 14.8 mm from the data). This experiment finds
every equilibrium of ``f + u`` (clock on) within :data:`SEARCH_RADIUS` of the goal and in the whole
workspace (:func:`workspace_box`), for each shape, by Newton-type root finding (``scipy.optimize.root``)
from grids of starts, classifies each by the eigenvalues of the field's Jacobian, and does the same
for rds-gym's variant :class:`~rds_gym.generators.gated.GatedRDS`, which has none but the goal within its
radius ``R`` (and may keep stable ones outside it). Their distances scale with the GP's length.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import root

from rds_gym import validation
from rds_gym.data import lasa
from rds_gym.experiments import accuracy, table_i
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.experiments.parallel import parallel_map, wall_time

COMMAND = "rds-gym reproduce equilibria"
SEARCH_RADIUS = 30.0  # mm: a few GP lengths (5-14 mm) around the goal
GRID = 13  # starts per axis over the search square
GOAL_TOL = 1e-2  # mm: a zero this close to the goal is the goal (root finding on the gated field's kink)
METHODS = ("Linear+RDS", "Linear+RDS-gated", "SEDS+RDS")
"""Surveyed rows (registry methods or Table I rows on the registry's base, see table_i.TABLE_ROWS)."""
WORKSPACE_GRID = 15  # starts per axis over the whole workspace box
WORKSPACE_MARGIN = 0.25  # the box: the training data's bounding box (and the goal) widened by this × its size


def workspace_box(X: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The searched workspace: the bounding box of the training points and the goal, widened on every
    side by :data:`WORKSPACE_MARGIN` × its larger side."""
    pts = np.vstack([X, goal[None, :]])
    low, high = pts.min(axis=0), pts.max(axis=0)
    pad = WORKSPACE_MARGIN * float(np.max(high - low))
    return low - pad, high + pad


@dataclass(frozen=True)
class Equilibrium:
    """A zero of the field: position, distance to the goal, Jacobian eigenvalues, stability."""

    x: np.ndarray
    distance: float
    eigenvalues: np.ndarray

    @property
    def stable(self) -> bool:
        return bool(np.all(self.eigenvalues.real < 0))


def numerical_jacobian(field: Callable[[np.ndarray], np.ndarray], x: np.ndarray, h: float) -> np.ndarray:
    """Central-difference Jacobian of ``field`` (``(d,) -> (d,)``) at ``x`` with step ``h``."""
    cols = [(field(x + h * e) - field(x - h * e)) / (2 * h) for e in np.eye(x.size)]
    return np.stack(cols, axis=1)


def find_equilibria(
    field: Callable[[np.ndarray], np.ndarray],
    center: np.ndarray,
    radius: float,
    n_grid: int = GRID,
    tol: float = 1e-6,
    merge: float = 1e-4,
) -> list[Equilibrium]:
    """Every zero of ``field`` within ``radius`` of ``center`` that root finding from a grid reaches.

    ``field`` maps a ``(d,)`` point to its ``(d,)`` velocity; the starts are an ``n_grid``-per-axis grid
    over the square of half-width ``radius`` (2-D) or as many random points in the ball (other ``d``).
    A zero is accepted when ``|field| < tol × max(1, field scale)``; zeros closer than ``merge ×
    radius`` are one. Sorted by distance to ``center``.
    """
    center = validation.finite_array("center", center, ndim=1)
    radius = validation.positive("radius", radius)
    n_grid = validation.positive_int("n_grid", n_grid)
    d = center.size
    if d == 2:
        g = np.linspace(-radius, radius, n_grid)
        starts = center + np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    else:
        rng = np.random.default_rng(0)
        v = rng.normal(size=(n_grid**2, d))
        starts = center + radius * v / np.linalg.norm(v, axis=1, keepdims=True) * rng.uniform(
            0, 1, (len(v), 1)
        )
    return _solve_from(
        field, starts, center, lambda x: bool(np.linalg.norm(x - center) <= radius), tol, merge * radius
    )


def find_equilibria_in_box(
    field: Callable[[np.ndarray], np.ndarray],
    low: np.ndarray,
    high: np.ndarray,
    n_grid: int = GRID,
    center: np.ndarray | None = None,
    tol: float = 1e-6,
    merge: float = 1e-4,
) -> list[Equilibrium]:
    """Every zero of a 2-D ``field`` in the box ``[low, high]`` reached from an ``n_grid``² grid of starts.

    Acceptance and merging as :func:`find_equilibria` (merge distance ``merge ×`` the box diagonal);
    distances are measured to ``center`` (default the box centre).
    """
    low = validation.finite_array("low", low, ndim=1)
    high = validation.finite_array("high", high, ndim=1)
    if low.shape != (2,) or high.shape != (2,) or not np.all(low < high):
        raise ValueError(f"the box needs 2-D corners with low < high, got {low}, {high}")
    n_grid = validation.positive_int("n_grid", n_grid)
    c = (low + high) / 2 if center is None else validation.vector("center", center, 2)
    gx, gy = (np.linspace(low[i], high[i], n_grid) for i in range(2))
    starts = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)
    diag = float(np.linalg.norm(high - low))
    return _solve_from(
        field, starts, c, lambda x: bool(np.all(x >= low) and np.all(x <= high)), tol, merge * diag
    )


def _solve_from(
    field: Callable[[np.ndarray], np.ndarray],
    starts: np.ndarray,
    center: np.ndarray,
    inside: Callable[[np.ndarray], bool],
    tol: float,
    merge_dist: float,
) -> list[Equilibrium]:
    d = center.size
    scale = max(1.0, max(float(np.linalg.norm(field(s))) for s in starts[:: max(1, len(starts) // 9)]))
    found: list[np.ndarray] = []
    for s in starts:
        sol = root(field, s, method="hybr", options={"xtol": 1e-12, "maxfev": 100 * (d + 1)})
        x = np.asarray(sol.x, dtype=float)
        if not np.all(np.isfinite(x)) or not inside(x):
            continue
        if np.linalg.norm(field(x)) > tol * scale:
            continue
        if all(np.linalg.norm(x - y) > merge_dist for y in found):
            found.append(x)
    h = 1e-6 * max(merge_dist * 1e4, 1e-3)
    out = [
        Equilibrium(x, float(np.linalg.norm(x - center)), np.linalg.eigvals(numerical_jacobian(field, x, h)))
        for x in found
    ]
    return sorted(out, key=lambda e: e.distance)


def clock_on_field(generator: Any) -> Callable[[np.ndarray], np.ndarray]:
    """``x -> f(x) + u(x)`` of a fitted RDS (its velocity in the initial state, ``s = 1``)."""
    if hasattr(generator, "reshaped_velocity"):  # RDS's own call: no protocol checks per evaluation

        def field(x: np.ndarray) -> np.ndarray:
            return np.asarray(generator.reshaped_velocity(np.atleast_2d(x), 1.0)[0])

        return field

    def generic(x: np.ndarray) -> np.ndarray:
        return accuracy.field_velocity(generator, np.atleast_2d(x))[0]

    return generic


FIGURE_GRID = 40


def field_grid(generator: Any, radius: float = SEARCH_RADIUS, n: int = FIGURE_GRID) -> np.ndarray:
    """The clock-on field on an ``n × n`` grid over ``±radius``: ``(n, n, 2)`` (for the figures)."""
    g = np.linspace(-radius, radius, n)
    gx, gy = np.meshgrid(g, g)
    return accuracy.field_velocity(generator, np.c_[gx.ravel(), gy.ravel()]).reshape(n, n, 2)


def _spec(method: str) -> table_i.Row:
    """A registry method as registered (SEDS+RDS fits its own SEDS), else a Table I row by its name."""
    return table_i.Row(method, method) if accuracy.resolve_method(method) else table_i.row_spec(method)


def survey_shape(shape: str, method: str = "Linear+RDS") -> tuple[dict, list[Equilibrium], Any]:
    """Fit ``method`` on one shape (Table I protocol) and find its equilibria near the goal."""
    demos = accuracy.training_demos(shape)
    model = accuracy.fit_row(_spec(method), shape, demos)
    goal = np.zeros(2)
    field = clock_on_field(model)
    eqs = find_equilibria(field, goal, SEARCH_RADIUS)
    spurious = [e for e in eqs if e.distance > GOAL_TOL]
    stable = [e for e in spurious if e.stable]
    X = np.concatenate([d.pos for d in demos])
    low, high = workspace_box(X, goal)
    wide = find_equilibria_in_box(field, low, high, WORKSPACE_GRID, center=goal)
    every = list(spurious) + [
        e for e in wide if e.distance > GOAL_TOL and all(np.linalg.norm(e.x - f.x) > 1e-3 for f in spurious)
    ]
    stable_all = [e for e in every if e.stable]
    far = [e for e in stable_all if e.distance > SEARCH_RADIUS]
    to_data = [float(np.min(np.linalg.norm(X - e.x, axis=1))) for e in far]
    gp = getattr(model, "gp_", None)
    length = float(np.sqrt(gp.get_params()["squared_length_scale"])) if gp is not None else float("nan")
    u_goal = model.reshaping_input(goal) if hasattr(model, "reshaping_input") else np.full(2, np.nan)
    gate = float(getattr(model, "gate_radius_", float("nan")))
    row = {
        "method": method,
        "shape": shape,
        "n_spurious": len(spurious),
        "n_spurious_stable": len(stable),
        "nearest_mm": spurious[0].distance if spurious else float("nan"),
        "nearest_stable_mm": stable[0].distance if stable else float("nan"),
        "nearest_stable_lengths": stable[0].distance / length if stable else float("nan"),
        "goal_is_equilibrium": bool(any(e.distance <= GOAL_TOL for e in eqs)),
        "u_goal_mm_s": float(np.linalg.norm(u_goal)),
        "closest_training_mm": float(np.min(np.linalg.norm(X - goal, axis=1))),
        "length_mm": length,
        "gate_radius_mm": gate,
        "n_spurious_in_gate": sum(e.distance < gate for e in spurious) if np.isfinite(gate) else -1,
        "n_stable_workspace": len(stable_all),
        "n_stable_beyond_radius": len(far),
        "far_stable_to_data_mm": min(to_data) if to_data else float("nan"),
        "n_stable_outside_gate": sum(e.distance >= gate for e in stable_all) if np.isfinite(gate) else -1,
        "far_stable_mm": " ".join(f"{e.distance:.1f}@{dd:.1f}" for e, dd in zip(far, to_data, strict=True)),
        "distances_mm": " ".join(f"{e.distance:.2f}{'s' if e.stable else 'u'}" for e in spurious),
    }
    return row, eqs, model


def _job(args: tuple[str, str]) -> tuple[dict, list[Equilibrium], np.ndarray]:
    shape, method = args
    row, eqs, model = survey_shape(shape, method)
    return row, eqs, field_grid(model)


def run(
    out: Path,
    shapes: tuple[str, ...] = lasa.SINGLE_NAMES,
    figures: bool = True,
    methods_: tuple[str, ...] = METHODS,
    workers: int | None = None,
) -> list[dict]:
    """The survey for every available method in ``methods_``: ``equilibria.csv``, ``.md`` and figures."""
    t0 = time.perf_counter()
    specs = [_spec(m) for m in methods_]
    have = tuple(r.name for r in specs if r.base == "registry" and accuracy.row_available(r))
    missing = tuple(r.name for r in specs if r.name not in have)
    jobs = [(s, m) for m in have for s in shapes]
    res = parallel_map(_job, jobs, workers=workers, label="equilibria")
    rows = [r for r, _, _ in res]
    write_csv(rows, out / "equilibria.csv")
    timing = wall_time(time.perf_counter() - t0, workers)
    write_markdown(_markdown(rows, have, missing, timing), out / "equilibria.md", COMMAND)
    if figures:
        for m in have:
            sel = [(j[0], row, eqs, grid) for j, (row, eqs, grid) in zip(jobs, res, strict=True) if j[1] == m]
            slug = "".join(c if c.isalnum() else "_" for c in m.lower()).strip("_")
            fname = "equilibria_" + "_".join(filter(None, slug.split("_"))) + ".png"
            _figure(out / fname, m, sel)
        _distance_figure(out / "equilibria_distances.png", rows, have)
    return rows


def _markdown(rows: list[dict], have: tuple[str, ...], missing: tuple[str, ...], timing: str) -> str:
    """``equilibria.md``; ``timing``: the run's :func:`~rds_gym.experiments.parallel.wall_time`."""
    text = "# Spurious equilibria of the reshaped field (clock on, s = 1), in the whole workspace\n\n"
    summary = []
    for m in have:
        sel = [r for r in rows if r["method"] == m]
        with_stable = [r for r in sel if r["n_spurious_stable"] > 0]
        near = [r["nearest_stable_mm"] for r in with_stable]
        anywhere = [r for r in sel if r["n_stable_workspace"] > 0]
        beyond = [r for r in sel if r["n_stable_beyond_radius"] > 0]
        to_data = [r["far_stable_to_data_mm"] for r in beyond]
        gated = m.endswith("gated")
        summary.append(
            [
                m,
                f"{len(with_stable)} / {len(sel)}",
                f"{min(near):.2f} – {max(near):.2f}" if near else "–",
                f"{len(anywhere)} / {len(sel)}",
                f"{len(beyond)} / {len(sel)}",
                f"{min(to_data):.1f} – {max(to_data):.1f}" if to_data else "–",
                f"{sum(r['goal_is_equilibrium'] for r in sel)} / {len(sel)}",
                f"{sum(max(r['n_spurious_in_gate'], 0) for r in sel)}" if gated else "–",
                f"{sum(r['n_stable_outside_gate'] > 0 for r in sel)} / {len(sel)}" if gated else "–",
            ]
        )
    text += markdown_table(
        [
            "method",
            f"shapes with a stable spurious equilibrium within {SEARCH_RADIUS:g} mm of the goal",
            "distance of the nearest one [mm] (min – max)",
            "shapes with one anywhere in the workspace",
            f"shapes with one farther than {SEARCH_RADIUS:g} mm from the goal",
            "those: distance to the nearest training point [mm]",
            "goal is an equilibrium (s = 1)",
            "spurious equilibria inside the gate radius R",
            "shapes with a stable one outside R",
        ],
        summary,
    )
    paper = [r for r in rows if r["method"] == "Linear+RDS"] or rows
    closest = [r["closest_training_mm"] for r in paper]
    lengths = [r["length_mm"] for r in paper]
    text += (
        f"\nRoot finding (scipy.optimize.root, hybr) from a {GRID}×{GRID} grid over the "
        f"±{SEARCH_RADIUS:g} mm square around the goal, and from a {WORKSPACE_GRID}×{WORKSPACE_GRID} grid "
        "over the whole workspace (the bounding box of the training points and the goal, widened by "
        f"{WORKSPACE_MARGIN:g} × its larger side on every side), on the field f + u with the clock on, each "
        "method fitted under the Table I protocol (accuracy.md); stable = every Jacobian eigenvalue "
        "with negative real part; a zero within "
        f"{GOAL_TOL:g} mm of the goal counts as the goal.\n\n"
        "**Why they exist.** The LASA demonstrations slow down as they reach the goal, so u ≈ −f at "
        f"their last kept points ({min(closest):.1f}–{max(closest):.1f} mm from the goal), and the GP, "
        f"whose fitted length is {min(lengths):.1f}–{max(lengths):.1f} mm, carries u into the data-free "
        "ball around the goal: u(goal) ≠ 0, so the goal itself is no equilibrium while the clock is on, "
        "and f + u vanishes nearby. A reproduction that arrives before t_f passes the goal and is pulled "
        "to such a point until the clock switches u off: the full-rollout SEA tail grows with t_f, "
        "the SEA up to the first arrival does not (accuracy.md, sensitivity.md, tf_sweep.md). The "
        "paper (Sec. V-D) calls u = −f away from the goal improbable in realistic cases; under its own "
        "Table I protocol it is the rule.\n\n"
        "**The gated variant** (rds_gym.generators.gated.GatedRDS, row Linear+RDS-gated) removes, within "
        "R of the goal, the part of u that pushes outward against f, so that f + s u has an inward "
        "radial component for every s: no equilibrium but the goal in the ball, which is forward "
        "invariant, and Theorem 1 still holds (u stays bounded, the clock still switches it off). R is "
        "two fitted lengths, shrunk per fit until the gate changes u at no training point (column "
        "gate_radius_mm of equilibria.csv). The table above checks numerically that no spurious "
        "equilibrium lies inside R; the ones it still has lie outside R"
    )
    gated_rows = [r for r in rows if str(r["method"]).endswith("gated")]
    if gated_rows:
        n_out = sum(r["n_stable_outside_gate"] > 0 for r in gated_rows)
        text += (
            f": {n_out} of {len(gated_rows)} shapes keep a stable spurious equilibrium outside R, so the "
            "variant removes them near the goal, not everywhere"
        )
    text += ".\n\n"
    text += "Per shape (distances of every spurious equilibrium found, s = stable, u = unstable):\n\n"
    table = [
        [
            r["shape"],
            r["method"],
            f"{r['nearest_stable_mm']:.2f}" if np.isfinite(r["nearest_stable_mm"]) else "–",
            f"{r['u_goal_mm_s']:.1f}",
            f"{r['closest_training_mm']:.1f}",
            f"{r['length_mm']:.1f}",
            r["distances_mm"] or "none",
        ]
        for r in sorted(rows, key=lambda r: (r["shape"], r["method"]))
    ]
    text += markdown_table(
        [
            "shape",
            "method",
            "nearest stable [mm]",
            "|u(goal)| [mm/s]",
            "closest training point [mm]",
            "GP length [mm]",
            "all spurious equilibria [mm]",
        ],
        table,
    )
    if missing:
        text += f"\nNot registered when this ran: {', '.join(missing)}.\n"
    n_shapes = len({r["shape"] for r in rows})
    text += f"\n{len(rows)} surveys ({len(have)} methods on {n_shapes} shapes); {timing}.\n"
    return text


def _figure(
    path: Path, method: str, per_shape: list[tuple[str, dict, list[Equilibrium], np.ndarray]]
) -> None:
    from rds_gym.experiments.plots import plt, save

    n = len(per_shape)
    cols = min(7, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.3 * cols, 2.3 * rows), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    r = SEARCH_RADIUS
    g = np.linspace(-r, r, FIGURE_GRID)
    gx, gy = np.meshgrid(g, g)
    for ax, (shape, row, eqs, v) in zip(axes.flat, per_shape, strict=False):
        ax.set_axis_on()
        demos = accuracy.training_demos(shape)
        ax.streamplot(gx, gy, v[..., 0], v[..., 1], density=0.8, color="0.65", linewidth=0.5, arrowsize=0.5)
        for d in demos:
            ax.plot(d.pos[:, 0], d.pos[:, 1], ".", color="tab:brown", ms=2)
        for e in eqs:
            if e.distance > GOAL_TOL:
                style = (
                    {"color": "tab:red", "ms": 6}
                    if e.stable
                    else {"mfc": "none", "color": "tab:red", "ms": 5}
                )
                ax.plot(*e.x, "o", **style)
        gate = row["gate_radius_mm"]
        if np.isfinite(gate):
            ax.add_patch(plt.Circle((0, 0), gate, fill=False, ls="--", color="tab:green", lw=0.8))
        ax.plot(0, 0, "k*", ms=7)
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
        ax.set_aspect("equal")
        ax.set_title(shape, fontsize=8)
        ax.tick_params(labelsize=6)
    fig.suptitle(
        f"{method}: field f + u with the clock on, ±{r:g} mm around the goal; "
        "● stable / ○ unstable spurious equilibrium, brown: training points"
        + (", green: gate radius R" if method.endswith("gated") else "")
    )
    save(fig, path)


def _distance_figure(path: Path, rows: list[dict], have: tuple[str, ...]) -> None:
    from rds_gym.experiments.plots import plt, save

    shapes = list(dict.fromkeys(r["shape"] for r in rows))
    fig, ax = plt.subplots(figsize=(11, 3.8))
    width = 0.8 / max(1, len(have))
    for k, m in enumerate(have):
        by = {r["shape"]: r for r in rows if r["method"] == m}
        y = [by[s]["nearest_stable_mm"] if s in by else np.nan for s in shapes]
        ax.bar(np.arange(len(shapes)) + k * width, np.nan_to_num(y, nan=0.0), width, label=m)
        if m == "Linear+RDS":
            ax.plot(np.arange(len(shapes)) + k * width, [by[s]["closest_training_mm"] for s in shapes],
                    "k_", ms=9, label="closest training point")  # fmt: skip
    ax.set_xticks(np.arange(len(shapes)) + 0.4 - width / 2)
    ax.set_xticklabels(shapes, rotation=60, fontsize=7)
    ax.set_ylabel("nearest stable spurious equilibrium [mm]\n(0: none within search radius)")
    ax.set_title("Distance from the goal of the nearest stable equilibrium of f + u (clock on)")
    ax.legend(fontsize=8)
    save(fig, path)
