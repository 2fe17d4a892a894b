"""Hyper-parameter searches for the learned baselines (Optuna, resumable), on tuning shapes only.

``python -m rds_gym.agents.search run --agent ppo|sac|bc [--env lasa|joint] [--trials N] [--deadline HH:MM]``
runs (or resumes, up to the trial budget :data:`N_TRIALS`) the study ``<agent>-<env>-v<SEARCH_VERSION>``
in the sqlite file ``results/bench/tuning/<agent>_search.db`` (``<agent>_joint_search.db`` for
JointReshape) and rewrites ``<agent>_search_v<N>.csv`` and ``.md`` (``<agent>_joint_search_v<N>``) beside
it after every trial; ``summary [--version N]`` rewrites them without running;
``best [--version N]`` prints a study's best complete trial's config overrides, which replace the entries of
``configs/<agent>.yml`` (adopted by hand; :data:`ADOPTED` names the study, and the tests check the two
agree). Studies of earlier versions stay in the same file, read-only to these commands. A trial that is
stopped (deadline, Ctrl-C, SIGTERM) is recorded as failed, so the storage stays consistent and the next
``run`` resumes.

Protocol, fixed before any trial ran:

- **Shapes**: :data:`rds_gym.protocol.TUNING_SHAPES` (Trapezoid, Sine, Leaf_2) only; every track's
  test shapes (:data:`REFUSED_SHAPES`: the offsets track's 4, :data:`rds_gym.protocol.TEST_SHAPES`,
  and the skill track's 8, :data:`rds_gym.protocol.SKILL_TEST_SHAPES`) are refused.
- **Search space**: rl-baselines3-zoo's ``sample_ppo_params`` / ``sample_sac_params`` ranges
  (:func:`sample_ppo` / :func:`sample_sac`), narrowed only where a value cannot run here (see each).
- **Budget**: each trial trains :data:`TRIAL_SEEDS` seeds per tuning shape (:func:`trial_seeds`) for
  :data:`TRIAL_STEPS` env steps each (PPO 150 k: the budget at which the issue's reference-observing PPO
  first traced Sshape; SAC 50 k, its usual sample-efficiency advantage over PPO being ~3x and its steps
  ~4x dearer here), seed by seed over the shapes, and reports after each run; Optuna's median pruner
  judges a trial only once its first seed has run on every shape.
- **Version 3** differs from version 2 only in the seeds: version 2 trained one seed per shape
  (the trial's number), which cannot see a configuration's spread between seeds (its best trial, adopted
  for PPO, later spread from 36 to 956 mm² over three seeds of one test shape), and pruned after one
  shape. Every trial of version 3 trains the same seeds (common random numbers: two configurations are
  compared on the same draws). Version 3 was never run.
- **Version 4** (this one), written down before any of its trials ran:

  - *Families*: PPO, SAC and BC are searched (:data:`AGENTS`); no other learned family is: each runs its
    configured settings and its config file says whose they are (the residual agents and TQC their base
    learner's, PPO's / SAC's; bc-ppo its own fine-tune settings).
  - *The same trial budget for every family*: :data:`N_TRIALS` = 12 finished trials (complete or pruned;
    a trial stopped by a deadline, a signal or a dead process is failed, spends nothing and is not
    counted). ``run`` refuses to start a trial past the budget. Why 12: the first trial is the base,
    trials 1-4 are TPE's random start-up draws (``n_startup_trials=5`` counts the base), and trials
    5-11 are model-guided, more guided draws than start-up ones; the median pruner judges from the
    fourth trial on. And the compute, on this shared 2-core machine: a BC run of the base took 83 s (a
    trial of 2 seeds x 3 shapes ~8 min), version 2's PPO trials 94-530 s per 150 k-step run (a trial
    ~10-50 min), and a SAC run of 50 k steps is estimated at 5-10 min (a trial ~30-60 min), so 12
    trials of each family are some 15-20 hours of one core, resumable across sessions; a larger budget
    would not finish.
  - *Seeds*: every trial trains :data:`TRIAL_SEEDS` = (0, 1) on each tuning shape, seed by seed (common
    random numbers: every trial draws the same seeds); the median pruner still judges a trial only once
    its first seed has run on every shape. 2 seeds (not version 3's 3) so that the budget above fits.
  - *Budgets per run*: :data:`TRIAL_STEPS` as in version 3 for PPO and SAC; BC trains from the training
    demonstrations alone (:mod:`rds_gym.agents.bc_demos`, 0 env steps).
  - *BC's space* (:func:`sample_bc`): its own settings, the ``rds_gym_bc`` table of ``configs/bc.yml``,
    and the policy network's size; ranges from DART's derivation in that file (each noise a factor 4
    either side of DART's 1 mm / 20 mm/s) and from what a run here can afford (see :func:`sample_bc`).
  - *Objective, validation starts, first trial*: unchanged (below).
- **Objective** (minimised): on *validation* starts, never reported anywhere else
  (:data:`VALIDATION_DEMOS` x :data:`VALIDATION_SEEDS`, start offset :data:`VALIDATION_OFFSET_MM`
  uniform per axis, reset seeds disjoint from the bench's), deterministic actions in the *plain*
  environment (its reward and metrics; training-only wrappers stay in training), the mean over
  episodes of ``log10(SEA) + (0 if success else 1)``: scale-free across shapes, and a failed
  episode costs as much as a ten times larger area.
- The training-only reward terms are the agent's configured ones (``configs/<agent>.yml``'s
  ``env_wrapper``); a :class:`~rds_gym.agents.wrappers.PotentialShaping` follows the sampled gamma.
- **First trial**: the configured base itself (:func:`base_params`), so the best trial is never worse
  on the objective than running the agent untuned.
- **JointReshape** (``--env joint``, :data:`TASKS`; written down before any of its trials ran): the
  same version-4 protocol (space, trial budget, seeds, per-run budgets, objective) on the one joint-space
  task, whose test starts are its 7 demonstrations' (seen 0-2, held-out 3-6) and which has no tuning
  shapes. A trial trains its seeds on the task (2 runs); its validation starts are the training
  demonstrations' starts perturbed by the task's own start noise (uniform 0.05 rad per joint, its
  ``"noise"`` condition) under the validation reset seeds, never reported. The SEA is floored at
  :attr:`SearchTask.sea_floor` = 1e-3 rad² (the role of LASA's 1 mm²: below what the scripted tracker of
  the scored demonstration scores, 0.0054 rad² on this task, so the floor never hides a difference
  between agents that do not trace perfectly). The base is each agent's ``configs/<agent>.yml``
  JointReshape entry, which observes the skill track's information (the time-aligned training
  demonstration nearest the start as its reference).
"""

from __future__ import annotations

import argparse
import csv
import datetime as dt
import math
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from rds_gym import persistence, validation
from rds_gym.agents.episodes import run_episode
from rds_gym.agents.learned import LearnedAgent
from rds_gym.agents.search_space import (  # noqa: F401  (the spaces, part of this module's face)
    AGENTS,
    BC_POLICY_KWARGS,
    NET_ARCH,
    SAMPLERS,
    base_config,
    base_params,
    sample_bc,
    sample_ppo,
    sample_sac,
    trial_config,
    with_shaping_gamma,
)
from rds_gym.agents.search_task import (  # noqa: F401  (the tasks, part of this module's face)
    JOINT_ENV_ID,
    TASKS,
    VALIDATION_OFFSET_MM,
    SearchTask,
    get_task,
)
from rds_gym.agents.training import LASA_ENV_ID, env_kwargs_for, train
from rds_gym.data import lasa
from rds_gym.envs import agent_observation_kwargs
from rds_gym.protocol import SKILL_TEST_SHAPES, TEST_SHAPES, TRAIN_DEMOS, TUNING_SHAPES

SEARCH_VERSION = 4
"""Bumped whenever the protocol (space, budget, objective, seeds) changes: a new study, never a mixed one."""
ADOPTED: dict[str, int] = {"ppo": 2, "bc": 4}
"""The study whose best trial each searched agent's ``configs/<agent>.yml`` holds (its LasaDraw entry, and
the ``rds_gym_<section>`` tables for a section such as BC's ``bc``)."""
SEEDS_BY_VERSION: dict[int, tuple[int, ...]] = {3: (0, 1, 2), 4: (0, 1)}
"""The training seeds every trial of a study of that version trains on each shape (from version 3)."""
TRIAL_SEEDS: tuple[int, ...] = SEEDS_BY_VERSION[SEARCH_VERSION]
N_TRIALS = 12
"""The trial budget of every family's study (version 4): finished (complete or pruned) trials."""
REFUSED_SHAPES: tuple[str, ...] = tuple(dict.fromkeys(TEST_SHAPES + SKILL_TEST_SHAPES))
"""The shapes a search refuses: every track's reported shapes (the protocol's, never a copy)."""
TRIAL_STEPS: dict[str, int] = {"ppo": 150_000, "sac": 50_000, "bc": 0}
"""Env steps per (seed, shape) run; BC's 0: it learns from the demonstrations alone."""
VALIDATION_DEMOS: tuple[int, ...] = TRAIN_DEMOS
VALIDATION_SEEDS: tuple[int, ...] = (90_001, 90_002)
FAIL_COST = 1.0
"""What a failed validation episode adds to its ``log10(SEA)``."""
RESULTS_DIR = (persistence.checkout_results() or Path("results")) / "bench" / "tuning"
"""The studies: a source checkout's committed ones; for an installed package, under the working directory."""

FINISHED_STATES = ("COMPLETE", "PRUNED")
"""The trial states the budget counts."""


class SearchStopped(Exception):
    """Raised inside a trial when the deadline passed or a stop signal arrived."""


def check_tuning_shapes(shapes: tuple[str, ...]) -> tuple[str, ...]:
    """The shapes, validated: LASA names, none of them a test shape (``ValueError`` otherwise)."""
    for s in shapes:
        validation.choice("shape", s, tuple(lasa.NAMES))
        if s in REFUSED_SHAPES:
            raise ValueError(
                f"{s} is a test shape; tuning uses only {TUNING_SHAPES} (never {REFUSED_SHAPES})"
            )
    return shapes


# -- the objective ---------------------------------------------------------------------------------
def validation_episodes(
    agent: Any, shape: str | None, task: str | SearchTask = "lasa"
) -> list[tuple[float, bool]]:
    """``(SEA, success)`` of deterministic episodes of the plain env from the validation starts.

    The plain environment of ``task`` (``shape`` chosen on LasaDraw) with only the start offset set;
    episodes by :func:`rds_gym.agents.episodes.run_episode` (the paper's path SEA against that start's
    demonstration).
    """
    t = get_task(task)
    observe = agent_observation_kwargs(agent)
    env = gym.make(t.env_id, **env_kwargs_for(t.env_id, shape), start_noise=t.start_noise, **observe)
    out = []
    try:
        for demo in VALIDATION_DEMOS:
            for seed in VALIDATION_SEEDS:
                rec = run_episode(env, agent, demo, seed, keep_path=False)
                out.append((float(rec["sea"]), bool(rec["success"])))
    finally:
        env.close()
    return out


def episode_cost(sea: float, success: bool, floor: float = 1.0) -> float:
    """``log10(SEA) + (0 if success else FAIL_COST)``, the SEA floored at ``floor`` (LASA's 1 mm²;
    :attr:`SearchTask.sea_floor`)."""
    return math.log10(max(sea, floor)) + (0.0 if success else FAIL_COST)


def trial_seeds(version: int, number: int) -> tuple[int, ...]:
    """The training seeds of trial ``number`` in a study of ``version``: one per shape, the trial's
    number, up to version 2; from version 3 :data:`SEEDS_BY_VERSION`'s, the same for every trial."""
    return (number,) if version <= 2 else SEEDS_BY_VERSION[version]


def _train(
    agent: str,
    shape: str | None,
    steps: int,
    seed: int,
    out: Path,
    cfg: dict[str, Any],
    env_id: str = LASA_ENV_ID,
) -> Any:
    # eval_freq = steps: the training curve gets only its first and last rows; the objective is ours.
    # BC takes no env step: train() still wants a positive budget, which it does not use.
    steps = max(steps, 1)
    train(agent, env_id, shape, steps, seed, out, config=cfg, eval_freq=steps)
    return LearnedAgent.load(out)


def make_objective(
    agent: str,
    shapes: tuple[str | None, ...],
    steps: int,
    workdir: Path,
    should_stop: Callable[[], bool],
    task: str | SearchTask = "lasa",
) -> Callable[[Any], float]:
    """The Optuna objective: train each seed on each tuning shape (unit of ``task``) in turn, seed by
    seed, and report the running mean cost after every run; the objective is the mean over every
    validation episode."""
    import optuna

    t = get_task(task)
    base = base_config(agent, t.env_id)

    def objective(trial: Any) -> float:
        cfg = trial_config(base, SAMPLERS[agent](trial))
        costs: list[float] = []
        by_shape: dict[str, list[tuple[float, bool]]] = {t.label(s): [] for s in shapes}
        run_costs: list[float] = []
        t0 = time.perf_counter()
        runs = [(seed, shape) for seed in trial_seeds(SEARCH_VERSION, trial.number) for shape in shapes]
        for i, (seed, shape) in enumerate(runs):
            name = t.label(shape)
            if should_stop():
                raise SearchStopped(f"stopped before {name}, seed {seed}")
            out = workdir / f"trial{trial.number}" / f"{name}_s{seed}"
            model = _train(agent, shape, steps, seed, out, cfg, t.env_id)
            episodes = validation_episodes(model, shape, t)
            run_cost = [episode_cost(s, ok, t.sea_floor) for s, ok in episodes]
            costs += run_cost
            run_costs.append(float(np.mean(run_cost)))
            by_shape[name] += episodes
            done = by_shape[name]
            trial.set_user_attr(f"{name}_sea_median", float(np.median([s for s, _ in done])))
            trial.set_user_attr(f"{name}_success", float(np.mean([ok for _, ok in done])))
            trial.set_user_attr(
                f"{name}_cost", float(np.mean([episode_cost(s, ok, t.sea_floor) for s, ok in done]))
            )
            trial.set_user_attr("run_costs", run_costs)  # per (seed, shape) run, in order: the spread
            trial.set_user_attr("env_steps", steps * (i + 1))
            trial.set_user_attr("wall_clock_s", time.perf_counter() - t0)  # so far: a stopped trial's too
            trial.report(float(np.mean(costs)), i)
            if trial.should_prune():
                raise optuna.TrialPruned()
        return float(np.mean(costs))

    return objective


# -- storage and summaries -------------------------------------------------------------------------
def study_name(agent: str, version: int = SEARCH_VERSION, task: str | SearchTask = "lasa") -> str:
    return f"{agent}-{get_task(task).key}-v{version}"


def storage_url(agent: str, results: Path, task: str | SearchTask = "lasa") -> str:
    return f"sqlite:///{db_path(agent, results, task).resolve()}"


def db_path(agent: str, results: Path, task: str | SearchTask = "lasa") -> Path:
    """The sqlite file holding the agent's studies on ``task``."""
    return results / f"{get_task(task).file_stem(agent)}.db"


def open_study(agent: str, results: Path, task: str | SearchTask = "lasa") -> Any:
    """Create or resume the agent's study of this version (TPE seeded; median pruner after 3 complete
    trials, judging a trial from its first pass over the shapes on)."""
    import optuna

    t = get_task(task)
    name = study_name(agent, SEARCH_VERSION, t)
    results.mkdir(parents=True, exist_ok=True)
    # A trial whose process died (no heartbeat for grace_period s) is marked failed on the next run.
    storage = optuna.storages.RDBStorage(
        storage_url(agent, results, t), heartbeat_interval=60, grace_period=180
    )
    # The sampler's seed includes the number of trials already stored: a resumed study must not draw
    # the same random start-up points again (a fixed seed made a resumed run repeat trial 0 exactly).
    n_stored = 0
    if name in {s.study_name for s in optuna.get_all_study_summaries(storage)}:
        n_stored = len(optuna.load_study(study_name=name, storage=storage).trials)
    return optuna.create_study(
        study_name=name, storage=storage, direction="minimize", load_if_exists=True,
        sampler=optuna.samplers.TPESampler(seed=1000 * SEARCH_VERSION + n_stored, n_startup_trials=5),
        pruner=optuna.pruners.MedianPruner(n_startup_trials=3, n_warmup_steps=len(t.units) - 1),
    )  # fmt: skip


def load_study(agent: str, results: Path, version: int, task: str | SearchTask = "lasa") -> Any:
    """An existing study, read as it is: ``FileNotFoundError`` / ``KeyError`` naming what is missing
    (optuna would create an empty database or study instead)."""
    import optuna

    validation.choice("agent", agent, AGENTS)
    db, url, name = (
        db_path(agent, results, task),
        storage_url(agent, results, task),
        study_name(agent, version, task),
    )
    if not db.is_file():
        raise FileNotFoundError(f"no {agent} study: {db} does not exist")
    names = [s.study_name for s in optuna.get_all_study_summaries(url)]
    if name not in names:
        held = ", ".join(names) or "none"
        raise KeyError(f"no study {name} in {db} (it holds: {held})")
    return optuna.load_study(study_name=name, storage=url)


def study_version(study: Any) -> int:
    """The protocol version in a study's name (``<agent>-<task>-v<N>``)."""
    return int(study.study_name.rsplit("-v", 1)[1])


def study_task(study: Any) -> SearchTask:
    """The task in a study's name (``<agent>-<task>-v<N>``)."""
    return get_task(study.study_name.rsplit("-v", 1)[0].split("-")[-1])


def write_summary(study: Any, agent: str, results: Path) -> tuple[Path, Path]:
    """``<stem>_v<N>.csv`` (every trial) and ``.md`` (the protocol and the trials ranked), the stem
    :meth:`SearchTask.file_stem` of the study's task."""
    version = study_version(study)
    task = study_task(study)
    units = [task.label(u) for u in task.units]
    stem = task.file_stem(agent)
    trials = list(study.get_trials(deepcopy=False))
    param_keys = sorted({k for t in trials for k in t.params})
    attr_keys = sorted({k for t in trials for k in t.user_attrs})
    rows = []
    for t in trials:
        row: dict[str, Any] = {"number": t.number, "state": t.state.name, "value": t.value}
        row.update({f"param_{k}": t.params.get(k) for k in param_keys})
        row.update({k: t.user_attrs.get(k) for k in attr_keys})
        rows.append(row)
    csv_path = results / f"{stem}_v{version}.csv"
    with open(csv_path, "w", newline="") as fh:
        writer = csv.DictWriter(
            fh, fieldnames=["number", "state", "value", *[f"param_{k}" for k in param_keys], *attr_keys]
        )
        writer.writeheader()
        writer.writerows(rows)
    done = sorted((t for t in trials if t.value is not None), key=lambda t: t.value)
    seeds = "1, the trial's number" if version <= 2 else ", ".join(map(str, SEEDS_BY_VERSION[version]))
    budget = (
        f" Trial budget: {N_TRIALS} finished (complete or pruned) trials, {finished_trials(study)} finished."
        if version >= 4
        else ""
    )
    per_run = "0 env steps (the demonstrations only)" if agent == "bc" else f"{TRIAL_STEPS[agent]} env steps"
    env_flag = "" if task.key == "lasa" else f" --env {task.key}"
    where = (
        f"Tuning shapes {', '.join(units)}; {per_run} per shape per seed; seeds per shape"
        if task.key == "lasa"
        else f"Task {units[0]} (its validation starts, module docstring); {per_run} per seed; seeds"
    )
    sea_format = ".0f" if task.key == "lasa" else ".3g"
    lines = [
        f"# {agent.upper()} hyper-parameter search ({study.study_name})",
        "",
        f"Written by `python -m rds_gym.agents.search summary --agent {agent}{env_flag} --version {version}` "
        f"from the study in `{stem}.db`; the protocol is in `rds_gym/agents/search.py`'s docstring. "
        f"{where}: {seeds}; objective: mean over validation episodes of log10(SEA) + {FAIL_COST} per failure "
        "(lower is better); per run: each (seed, shape) run's mean cost, lowest to highest.",
        "",
        f"Trials: {len(trials)} ({', '.join(f'{s}: {n}' for s, n in _states(trials).items())}).{budget}",
        "",
        "| trial | state | objective | env steps | wall-clock (s) | "
        + " | ".join(f"{s} SEA (median) / success" for s in units)
        + " | per run | parameters |",
        "|---|---|---|---|---|" + "---|" * len(units) + "---|---|",
    ]
    for t in done + [t for t in trials if t.value is None]:
        cells = []
        for s in units:
            sea, ok = t.user_attrs.get(f"{s}_sea_median"), t.user_attrs.get(f"{s}_success")
            cells.append("" if sea is None else f"{sea:{sea_format}} / {ok:.2f}")
        params = ", ".join(f"{k}={_fmt(v)}" for k, v in sorted(t.params.items()))
        value = "" if t.value is None else f"{t.value:.3f}"
        steps, wall = t.user_attrs.get("env_steps", ""), t.user_attrs.get("wall_clock_s")
        head = (
            f"| {t.number} | {t.state.name} | {value} | {steps} | {'' if wall is None else f'{wall:.0f}'} | "
        )
        # up to version 2 a trial's runs are its shapes (one seed each)
        runs = t.user_attrs.get("run_costs") or [t.user_attrs[k] for k in t.user_attrs if k.endswith("_cost")]
        per_run = " ".join(f"{c:.2f}" for c in sorted(runs))
        lines.append(head + " | ".join(cells) + f" | {per_run} | {params} |")
    md_path = results / f"{stem}_v{version}.md"
    md_path.write_text("\n".join(lines) + "\n")
    return csv_path, md_path


def _states(trials: list[Any]) -> dict[str, int]:
    out: dict[str, int] = {}
    for t in trials:
        out[t.state.name] = out.get(t.state.name, 0) + 1
    return out


def _fmt(v: Any) -> str:
    return f"{v:.3g}" if isinstance(v, float) else str(v)


def finished_trials(study: Any) -> int:
    """The trials the budget counts: complete or pruned (:data:`FINISHED_STATES`)."""
    return sum(t.state.name in FINISHED_STATES for t in study.get_trials(deepcopy=False))


def _base_pending(study: Any) -> bool:
    """Whether the base still has to run: no base trial finished, and none waiting in the queue."""
    base = [t for t in study.get_trials(deepcopy=False) if t.user_attrs.get("base")]
    return not any(t.state.name in (*FINISHED_STATES, "WAITING", "RUNNING") for t in base)


def run(
    agent: str,
    n_trials: int | None,
    deadline: dt.datetime | None,
    results: Path = RESULTS_DIR,
    workdir: Path = Path("/tmp/rds_gym_search"),
    shapes: tuple[str, ...] | None = None,
    steps: int | None = None,
    task: str | SearchTask = "lasa",
) -> Any:
    """Run the agent's study on ``task`` (resuming it) until it has :data:`N_TRIALS` finished trials,
    ``n_trials`` more trials ran (``None``: no such limit) or ``deadline`` passed, whichever comes first.

    The base is enqueued until a base trial finishes (a base trial stopped by a deadline runs again
    first). No trial starts once the budget is spent; the summary is rewritten after every trial.
    ``shapes`` (LASA only) replaces the tuning shapes, never by a test shape.
    """
    import optuna

    validation.choice("agent", agent, AGENTS)
    t = get_task(task)
    if t.key == "lasa":
        chosen = TUNING_SHAPES if shapes is None else tuple(shapes)
        units: tuple[str | None, ...] = check_tuning_shapes(chosen)
    elif shapes is not None:
        raise ValueError(f"shapes are LasaDraw's; the {t.key} search has none, got {shapes!r}")
    else:
        units = t.units
    if n_trials is not None:
        n_trials = validation.positive_int("n_trials", n_trials)
    steps = TRIAL_STEPS[agent] if steps is None else validation.non_negative_int("steps", steps)
    study = open_study(agent, results, t)
    left = N_TRIALS - finished_trials(study)
    if left <= 0:
        write_summary(study, agent, results)
        optuna.logging.get_logger("optuna").info("search %s: its %d trials are spent", agent, N_TRIALS)
        return study
    if _base_pending(study):  # the untuned config first
        study.enqueue_trial(base_params(agent, base_config(agent, t.env_id)), user_attrs={"base": True})
    stop = {"flag": False}

    def should_stop() -> bool:
        return stop["flag"] or (deadline is not None and dt.datetime.now(dt.UTC) >= deadline)

    def on_signal(signum: int, frame: Any) -> None:
        stop["flag"] = True
        raise SearchStopped(f"signal {signum}")

    previous = signal.signal(signal.SIGTERM, on_signal)

    def after_trial(study: Any, trial: Any) -> None:
        write_summary(study, agent, results)
        if should_stop() or finished_trials(study) >= N_TRIALS:
            study.stop()

    try:
        study.optimize(
            make_objective(agent, units, steps, workdir / t.key, should_stop, t),
            n_trials=left if n_trials is None else min(left, n_trials),
            callbacks=[after_trial], catch=(SearchStopped,), gc_after_trial=True,
        )  # fmt: skip
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGTERM, previous)
        write_summary(study, agent, results)
    optuna.logging.get_logger("optuna").info("search %s: %d trials in storage", agent, len(study.trials))
    return study


def best_config(
    agent: str, results: Path = RESULTS_DIR, version: int = SEARCH_VERSION, task: str | SearchTask = "lasa"
) -> tuple[int, float, dict[str, Any]]:
    """The best complete trial of the agent's study of ``version`` on ``task``: ``(number, objective,
    overrides)``.

    The overrides are exactly what the trial trained with (its parameters through the agent's
    sampler, the shaping gamma following its gamma), the entries ``configs/<agent>.yml`` takes when the
    best trial is adopted. :func:`load_study`'s errors if there is no such study, ``ValueError`` if it has
    no complete trial.
    """
    import optuna

    study = load_study(agent, results, version, task)
    done = [
        (float(t.value), t)
        for t in study.get_trials(deepcopy=False)
        if t.state.name == "COMPLETE" and t.value is not None
    ]
    if not done:
        raise ValueError(f"the study {study.study_name} in {results} has no complete trial")
    value, best = min(done, key=lambda vt: vt[0])
    base = base_config(agent, get_task(task).env_id)
    cfg = trial_config(base, SAMPLERS[agent](optuna.trial.FixedTrial(best.params)))
    return best.number, value, cfg


def parse_deadline(text: str | None) -> dt.datetime | None:
    if text is None:
        return None
    try:
        hh, mm = (int(p) for p in text.split(":"))
        dt.time(hh, mm)
    except ValueError:
        raise ValueError(f"--deadline must be a UTC time HH:MM, got {text!r}") from None
    now = dt.datetime.now(dt.UTC)
    when = now.replace(hour=hh, minute=mm, second=0, microsecond=0)
    return when if when > now else when + dt.timedelta(days=1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m rds_gym.agents.search", description=__doc__.split("\n\n")[0]
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p_run = sub.add_parser("run", help="run or resume a search")
    p_run.add_argument("--agent", choices=AGENTS, required=True)
    p_run.add_argument(
        "--env", choices=tuple(TASKS), default="lasa", help="LasaDraw's tuning shapes or JointReshape"
    )
    p_run.add_argument(
        "--trials", type=int, default=None, help=f"at most this many trials in this run (budget: {N_TRIALS})"
    )
    p_run.add_argument("--deadline", help="UTC HH:MM after which no new shape or trial starts")
    p_run.add_argument("--results", type=Path, default=RESULTS_DIR)
    p_run.add_argument("--workdir", type=Path, default=Path("/tmp/rds_gym_search"))
    p_sum = sub.add_parser("summary", help="rewrite the CSV / Markdown summary of a study")
    p_sum.add_argument("--agent", choices=AGENTS, required=True)
    p_sum.add_argument("--env", choices=tuple(TASKS), default="lasa")
    p_sum.add_argument("--results", type=Path, default=RESULTS_DIR)
    p_best = sub.add_parser("best", help="print the best complete trial's config overrides (YAML)")
    p_best.add_argument("--agent", choices=AGENTS, required=True)
    p_best.add_argument("--env", choices=tuple(TASKS), default="lasa")
    p_best.add_argument("--results", type=Path, default=RESULTS_DIR)
    for p in (p_sum, p_best):
        p.add_argument("--version", type=int, default=SEARCH_VERSION, help="the study's protocol version")
    args = parser.parse_args(argv)
    if args.command == "run":
        run(args.agent, args.trials, parse_deadline(args.deadline), args.results, args.workdir, task=args.env)
    elif args.command == "best":
        import yaml

        number, value, cfg = best_config(args.agent, args.results, args.version, args.env)
        name = study_name(args.agent, args.version, args.env)
        print(f"# {name}: best complete trial {number}, objective {value:.4f}")
        print(yaml.safe_dump(cfg, sort_keys=False, width=1000), end="")
    else:
        write_summary(load_study(args.agent, args.results, args.version, args.env), args.agent, args.results)
    return 0


if __name__ == "__main__":
    sys.exit(main())
