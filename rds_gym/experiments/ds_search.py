"""The DS side's free settings, chosen on the tuning shapes by a stated rule (the learned baselines'
search is :mod:`rds_gym.agents.search`; this is its twin for the DS methods, with the same shapes,
starts and objective).

``python -m rds_gym.experiments.ds_search run`` evaluates every candidate below (resumable: one cached
row per method × candidate × shape in ``results/bench/tuning/ds_search/``) and writes
``results/bench/tuning/ds_search.csv`` (one row per validation episode) and ``ds_search.md`` (the
table and the choices); a second ``run`` reads the cache and evaluates only what is missing. The
chosen settings are adopted by
hand into :data:`rds_gym.catalogue.BENCH_DS_SETTINGS`, which the bench fits its DS agents with; a
test checks the two agree.

Protocol, fixed before any candidate ran:

- **Shapes and episodes**: :data:`rds_gym.protocol.TUNING_SHAPES` only (never a test shape of
  either track), and :func:`rds_gym.agents.search.validation_episodes`: deterministic episodes of the
  plain environment from the training demonstrations' starts (0-2) with a 2 mm start offset, two
  reset seeds each, scored against that demonstration — the very starts and objective the learned
  baselines are searched on, so both sides get the same information and the same kind of search.
- **Objective** (minimised): the mean over those episodes of
  :func:`rds_gym.agents.search.episode_cost` (``log10(SEA) + 1`` per failed episode).
- **Candidates**: the clock's ``t_f`` factor (:func:`rds_gym.catalogue.t_f_rule`) in
  :data:`T_F_FACTORS` for the methods with a clock (``... + RDS``), crossed with the GP regime in
  :data:`GP_REGIMES` (Table I's three: the registry's bounded maximum likelihood, plain maximum
  likelihood, the authors' fixed GP) for the methods reshaping with a GP (RDS and LMDS); then
  ``c_bar`` in :data:`C_BARS` (mm/s; the paper's 0.01 m/s is 10) for the incremental methods, with
  the chosen ``t_f`` factor and regime: fitted on demonstrations 0 and 1, demonstration 2 added
  through ``add_demonstration`` (where ``c_bar`` acts), scored on the same episodes.
- **Rule**: per method and stage, the candidate with the least mean cost wins; the registered
  default is kept unless the paired stratified-bootstrap 95 % interval of (default − winner) over
  the episodes lies wholly above 0 (a change needs evidence). For ``c_bar``, among the candidates
  whose difference to the least-cost one is not clear of 0 the largest wins: ``c_bar`` exists to keep
  the GP's training set small (paper Sec. III-B), at no cost in accuracy.
- Equal means (to the last bit) are broken by the candidates' keys, so a run is deterministic.
- **JointReshape** (``run --env joint``; the learned agents' JointReshape studies' twin, written down
  before it ran): the DS agent the bench runs there (:data:`JOINT_METHODS`, Linear+RDS) on that
  task's validation starts (:data:`rds_gym.agents.search_task.TASKS`: the training starts under the task's
  start noise, never reported) and objective (the SEA floored at 1e-3 rad²), the same stages and rule.
  Two candidates follow the task's units: ``c_bar`` takes :data:`C_BARS` as the same fractions of the
  top speed (5, 10, 20 % of LasaDraw's 100 mm/s; 0.1, 0.2, 0.4 rad/s at JointReshape's 2 rad/s), and
  the GP regimes are the two relative to the data (``bounded``, ``ml``): the authors' fixed GP is a
  length of 1.41 mm, a setting in LasaDraw's units. Written to ``ds_joint_search.csv`` / ``.md``.
"""

from __future__ import annotations

import argparse
import itertools
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rds_gym import catalogue, persistence
from rds_gym.agents.ds_agent import DSAgent, training_demonstrations
from rds_gym.agents.search import SearchTask, episode_cost, get_task, validation_episodes
from rds_gym.experiments import table_i
from rds_gym.experiments.io import markdown_table, write_csv, write_markdown
from rds_gym.protocol import TUNING_SHAPES, bootstrap_ci

COMMAND = "python -m rds_gym.experiments.ds_search run"
T_F_FACTORS: tuple[float, ...] = (1.0, 1.2, 1.5, 2.0)
GP_REGIMES: tuple[str, ...] = ("bounded", "ml", "authors")
C_BARS: tuple[float, ...] = (0.0, 5.0, 10.0, 20.0)
CLOCK_METHODS: tuple[str, ...] = ("Linear+RDS", "SEDS+RDS")
GP_METHODS: tuple[str, ...] = ("Linear+RDS", "SEDS+RDS", "Linear+LMDS", "SEDS+LMDS")
INCREMENTAL_METHODS: tuple[str, ...] = GP_METHODS
JOINT_METHODS: tuple[str, ...] = ("Linear+RDS",)
"""The DS agents the bench runs on JointReshape (:attr:`rds_gym.bench.Grid.joint_ds_agents`)."""
JOINT_GP_REGIMES: tuple[str, ...] = ("bounded", "ml")
LASA_MAX_SPEED = 100.0
"""LasaDraw's top speed (mm/s): :data:`C_BARS` are in its units."""
DEFAULT: dict[str, Any] = {"t_f_factor": catalogue.T_F_FACTOR, "gp": "bounded", "c_bar": 0.0}
"""The registered settings (:mod:`rds_gym.catalogue`): what runs unless the rule finds better."""
RESULTS_DIR = (persistence.checkout_results() or Path("results")) / "bench" / "tuning"


@dataclass(frozen=True)
class Candidate:
    """One setting of a method: its ``t_f`` factor (``None``: the method has no clock), GP regime and
    ``c_bar``; ``stage`` is ``"fit"`` (t_f and regime) or ``"c_bar"`` (the incremental path)."""

    method: str
    stage: str
    t_f_factor: float | None
    gp: str
    c_bar: float

    @property
    def key(self) -> str:
        tf = "none" if self.t_f_factor is None else f"{self.t_f_factor:g}"
        return f"{self.method}|{self.stage}|tf={tf}|gp={self.gp}|cbar={self.c_bar:g}"

    def overrides(self, demos: Sequence[Any]) -> dict[str, Any]:
        """The method's settings for :meth:`DSAgent.from_spec`, ``t_f`` by
        :func:`rds_gym.catalogue.t_f_rule` on ``demos`` (the training demonstrations 0-2)."""
        out: dict[str, Any] = dict(table_i.GP_REGIMES[self.gp])
        if self.t_f_factor is not None:
            out["t_f"] = catalogue.t_f_rule(self.t_f_factor)(list(demos))
        if self.stage == "c_bar":
            out["c_bar"] = self.c_bar
        return out

    def is_default(self) -> bool:
        tf_ok = self.t_f_factor is None or self.t_f_factor == DEFAULT["t_f_factor"]
        return tf_ok and self.gp == DEFAULT["gp"] and self.c_bar == DEFAULT["c_bar"]


def fit_candidates(
    methods: Sequence[str] = GP_METHODS, regimes: Sequence[str] = GP_REGIMES
) -> list[Candidate]:
    """The first stage: ``t_f`` factor × GP regime (``t_f`` only for the clock methods)."""
    out = []
    for m in methods:
        factors: Sequence[float | None] = T_F_FACTORS if m in CLOCK_METHODS else (None,)
        for f, gp in itertools.product(factors, regimes):
            out.append(Candidate(m, "fit", f, gp, float(DEFAULT["c_bar"])))
    return out


def c_bar_candidates(chosen: Candidate, speed_scale: float = 1.0) -> list[Candidate]:
    """The second stage for ``chosen`` (the first stage's winner of an incremental method): :data:`C_BARS`
    times ``speed_scale`` (the task's top speed over LasaDraw's)."""
    return [Candidate(chosen.method, "c_bar", chosen.t_f_factor, chosen.gp, c * speed_scale) for c in C_BARS]


@dataclass(frozen=True)
class Plan:
    """What a run searches on one task: its methods, units, GP regimes, c̄ scale and file stem."""

    task: SearchTask
    methods: tuple[str, ...]
    regimes: tuple[str, ...]
    speed_scale: float
    stem: str


def plan_for(task: str | SearchTask, methods: Sequence[str] | None = None) -> Plan:
    """LasaDraw's plan (the GP methods, Table I's regimes) or JointReshape's (module docstring)."""
    from rds_gym.envs import task_spec

    t = get_task(task)
    if t.key == "lasa":
        return Plan(t, tuple(methods or GP_METHODS), GP_REGIMES, 1.0, "ds_search")
    if methods is not None and set(methods) - set(JOINT_METHODS):
        raise ValueError(
            f"the {t.key} search covers {JOINT_METHODS} (the bench's DS agents there), got {methods}"
        )
    scale = float(task_spec(t.env_id).max_speed) / LASA_MAX_SPEED
    return Plan(t, tuple(methods or JOINT_METHODS), JOINT_GP_REGIMES, scale, f"ds_{t.key}_search")


def evaluate(candidate: Candidate, shape: str | None, task: str | SearchTask = "lasa") -> dict[str, Any]:
    """The candidate's validation episodes on ``shape`` (a unit of ``task``): SEA, success and cost per
    episode, and the GP training set's size (its points, for ``c_bar``)."""
    from rds_gym.agents.training import env_kwargs_for
    from rds_gym.envs import task_spec

    t = get_task(task)
    spec = task_spec(t.env_id, **env_kwargs_for(t.env_id, shape))
    train = training_demonstrations(spec, (0, 1, 2))
    settings = candidate.overrides(train)
    if candidate.stage == "c_bar":
        agent = DSAgent.from_spec(spec, candidate.method, demos=(0, 1), **settings)
        agent.add_demonstration(train[2])
    else:
        agent = DSAgent.from_spec(spec, candidate.method, **settings)
    episodes = validation_episodes(agent, shape, t)
    return {
        "key": candidate.key,
        "shape": t.label(shape),
        "sea": [s for s, _ in episodes],
        "success": [ok for _, ok in episodes],
        "cost": [episode_cost(s, ok, t.sea_floor) for s, ok in episodes],
        "n_points": _n_points(agent),
    }


def _n_points(agent: DSAgent) -> int:
    """The reshaping GPs' training points (what ``c_bar`` keeps small); -1 if the learner has none."""
    n = getattr(agent.learner, "n_train", None)
    return int(n) if n is not None else -1


# -- the cache and the rule -----------------------------------------------------------------------
def _cache_file(cache: Path, candidate: Candidate, shape: str) -> Path:
    safe = candidate.key.replace("|", "_").replace("+", "p").replace("=", "-")
    return cache / f"{safe}_{shape}.json"


def _cached(cache: Path, candidate: Candidate, shape: str | None, task: SearchTask) -> dict[str, Any]:
    label = task.label(shape)
    path = _cache_file(cache, candidate, label)
    if path.is_file():
        try:
            row = json.loads(path.read_text())
        except (OSError, ValueError):  # a half-written or foreign file: evaluate again
            row = None
        if isinstance(row, dict) and row.get("key") == candidate.key and row.get("shape") == label:
            return row
    row = evaluate(candidate, shape, task)
    persistence.atomic_write_bytes(path, json.dumps(row).encode())
    return row


def costs(rows: Sequence[dict[str, Any]], candidate: Candidate) -> dict[str, np.ndarray]:
    """Per tuning shape, the candidate's episode costs (in episode order)."""
    return {r["shape"]: np.asarray(r["cost"], float) for r in rows if r["key"] == candidate.key}


def paired_gap(rows: Sequence[dict[str, Any]], a: Candidate, b: Candidate) -> tuple[float, float, float]:
    """Mean of ``cost(a) − cost(b)`` over the shared episodes and its stratified (by shape) paired
    bootstrap 95 % interval."""
    ca, cb = costs(rows, a), costs(rows, b)
    shapes = sorted(set(ca) & set(cb))
    diffs = [ca[s] - cb[s] for s in shapes]
    return bootstrap_ci(diffs, strata=shapes)


def choose(rows: Sequence[dict[str, Any]], candidates: Sequence[Candidate]) -> Candidate:
    """The stage's winner by the module's rule (see the docstring)."""
    mean = {c: float(np.mean(np.concatenate(list(costs(rows, c).values())))) for c in candidates}
    best = min(candidates, key=lambda c: (mean[c], c.key))
    if candidates[0].stage == "c_bar":
        tied = [c for c in candidates if c is best or paired_gap(rows, c, best)[1] <= 0.0]
        return max(tied, key=lambda c: c.c_bar)
    default = next((c for c in candidates if c.is_default()), None)
    if default is not None and paired_gap(rows, default, best)[1] <= 0.0:
        return default
    return best


def run(
    out: Path = RESULTS_DIR,
    methods: Sequence[str] | None = None,
    shapes: Sequence[str] = TUNING_SHAPES,
    task: str | SearchTask = "lasa",
) -> dict[str, Candidate]:
    """Both stages for ``methods`` (the task's plan's by default) on ``shapes`` (LasaDraw; JointReshape's
    one task otherwise); writes the CSV and the report; returns the choices."""
    plan = plan_for(task, methods)
    units: Sequence[str | None] = shapes if plan.task.key == "lasa" else plan.task.units
    cache = out / plan.stem
    cache.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    chosen: dict[str, Candidate] = {}
    stages: dict[str, list[list[Candidate]]] = {}
    for m in plan.methods:
        fit = fit_candidates((m,), plan.regimes)
        rows += [_cached(cache, c, s, plan.task) for c in fit for s in units]
        chosen[m] = choose(rows, fit)
        stages[m] = [fit]
        if m in INCREMENTAL_METHODS:
            inc = c_bar_candidates(chosen[m], plan.speed_scale)
            rows += [_cached(cache, c, s, plan.task) for c in inc for s in units]
            chosen[m] = choose(rows, inc)
            stages[m].append(inc)
    write_report(out, rows, stages, chosen, plan)
    return chosen


def write_report(
    out: Path,
    rows: Sequence[dict[str, Any]],
    stages: dict[str, list[list[Candidate]]],
    chosen: dict[str, Candidate],
    plan: Plan | None = None,
) -> None:
    """``<stem>.csv`` (every episode) and ``<stem>.md`` (per candidate, the choices); the stem
    ``ds_search`` (LasaDraw) or ``ds_joint_search``."""
    plan = plan or plan_for("lasa")
    units = "mm/s" if plan.task.key == "lasa" else "rad/s"
    area = "mm²" if plan.task.key == "lasa" else "rad², floored at 1e-3"
    by_key = {c.key: c for st in stages.values() for cs in st for c in cs}
    flat = []
    for r in rows:
        c = by_key[r["key"]]
        for i, (sea, ok, cost) in enumerate(zip(r["sea"], r["success"], r["cost"], strict=True)):
            flat.append(
                {
                    "method": c.method,
                    "stage": c.stage,
                    "t_f_factor": "" if c.t_f_factor is None else c.t_f_factor,
                    "gp": c.gp,
                    "c_bar": c.c_bar,
                    "shape": r["shape"],
                    "episode": i,
                    "sea_mm2": sea,
                    "success": int(bool(ok)),
                    "cost": cost,
                    "n_points": r["n_points"],
                }
            )
    write_csv(flat, out / f"{plan.stem}.csv")
    where = (
        f"Shapes {', '.join(TUNING_SHAPES)}"
        if plan.task.key == "lasa"
        else f"{plan.task.label(None)}'s validation starts (GP regimes {', '.join(plan.regimes)}; c̄ in rad/s)"
    )
    lines = [
        "# The DS methods' free settings, chosen on the tuning shapes"
        + ("" if plan.task.key == "lasa" else f" ({plan.task.label(None)})"),
        "",
        f"{where}; the learned baselines' validation episodes and objective "
        f"(mean of log10(SEA / {area}) + 1 per failed episode; lower is better). Rule (module docstring of "
        "`rds_gym.experiments.ds_search`): the least mean cost wins; the registered default "
        f"(t_f factor {DEFAULT['t_f_factor']}, GP regime {DEFAULT['gp']}, c̄ {DEFAULT['c_bar']:g}) stays "
        "unless the paired bootstrap interval of (default − winner) is clear of 0; for c̄ the largest "
        "not separated from the least-cost one.",
        "",
    ]
    for m, st in stages.items():
        lines.append(f"## {m}\n")
        body = []
        for cs in st:
            best = min(cs, key=lambda c: float(np.mean(np.concatenate(list(costs(rows, c).values())))))
            for c in cs:
                cc = np.concatenate(list(costs(rows, c).values()))
                gap = paired_gap(rows, c, best)
                pts = [r["n_points"] for r in rows if r["key"] == c.key]
                body.append(
                    [
                        c.stage,
                        "-" if c.t_f_factor is None else f"{c.t_f_factor:g}",
                        c.gp,
                        f"{c.c_bar:g}",
                        f"{np.mean(cc):.3f}",
                        f"{gap[0]:+.3f} [{gap[1]:+.3f}, {gap[2]:+.3f}]",
                        f"{np.median(pts):.0f}",
                        "chosen" if c == chosen[m] or (c.stage == "fit" and _stage_winner(st, c)) else "",
                    ]
                )
        lines.append(
            markdown_table(
                [
                    "stage",
                    "t_f factor",
                    "GP regime",
                    f"c̄ ({units})",
                    "mean cost",
                    "− least-cost [95 %]",
                    "GP points (median)",
                    "",
                ],
                body,
            )
        )
        lines.append("")
    lines.append("## Chosen\n")
    lines.append(
        markdown_table(
            ["method", "t_f factor", "GP regime", f"c̄ ({units})"],
            [
                [m, "-" if c.t_f_factor is None else f"{c.t_f_factor:g}", c.gp, f"{c.c_bar:g}"]
                for m, c in chosen.items()
            ],
        )
    )
    command = COMMAND if plan.task.key == "lasa" else f"{COMMAND} --env {plan.task.key}"
    write_markdown("\n".join(lines) + "\n", out / f"{plan.stem}.md", command)


def _stage_winner(stages: list[list[Candidate]], c: Candidate) -> bool:
    """Whether ``c`` (a fit-stage candidate) is the one the c̄ stage started from."""
    return len(stages) > 1 and stages[1][0].t_f_factor == c.t_f_factor and stages[1][0].gp == c.gp


def read_rows(path: Path) -> list[dict[str, Any]]:
    """The rows :func:`run` chose from, rebuilt from its ``ds_search.csv`` (episodes in order)."""
    import csv

    grouped: dict[tuple[str, str], dict[str, Any]] = {}
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            tf = float(r["t_f_factor"]) if r["t_f_factor"] else None
            c = Candidate(r["method"], r["stage"], tf, r["gp"], float(r["c_bar"]))
            row = grouped.setdefault(
                (c.key, r["shape"]),
                {"key": c.key, "shape": r["shape"], "sea": [], "success": [], "cost": [], "n_points": 0},
            )
            row["sea"].append(float(r["sea_mm2"]))
            row["success"].append(bool(int(r["success"])))
            row["cost"].append(float(r["cost"]))
            row["n_points"] = int(r["n_points"])
    return list(grouped.values())


def adopted(chosen: Candidate) -> dict[str, Any]:
    """The settings a choice adopts, in :data:`rds_gym.catalogue.BENCH_DS_SETTINGS`'s form."""
    out: dict[str, Any] = {"gp": chosen.gp, "c_bar": chosen.c_bar}
    if chosen.t_f_factor is not None:
        out["t_f_factor"] = chosen.t_f_factor
    return out


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m rds_gym.experiments.ds_search", description=__doc__)
    p.add_argument("command", choices=("run",))
    p.add_argument("--methods", nargs="+", default=None, choices=GP_METHODS)
    p.add_argument("--env", choices=("lasa", "joint"), default="lasa")
    args = p.parse_args(argv)
    from threadpoolctl import threadpool_limits

    plan = plan_for(args.env, args.methods)
    with threadpool_limits(limits=1, user_api="blas"):
        chosen = run(methods=plan.methods, task=plan.task)
    for m, c in chosen.items():
        print(m, json.dumps(adopted(c)))
    print(f"written to {RESULTS_DIR}/{plan.stem}.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
