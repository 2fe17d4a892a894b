"""The DS methods' settings on the bench: what :mod:`rds_gym.experiments.ds_search` chose on the tuning
shapes (``configs/ds.yml``), and the one function that fits the DS agent of a bench row with them.

Every place that needs "the bench's Linear+RDS" (the bench's DS jobs, the RDS residual agents' base,
the joint-space reference table) calls :func:`fit_bench_agent`, so the row and the residual's base are
one model; the teaching sessions' DS learners (:mod:`rds_gym.teach.learners`) start from it too.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Any

from rds_gym import catalogue, limits, validation

SETTINGS_FILE = Path(__file__).resolve().parent / "configs" / "ds.yml"
"""``configs/ds.yml`` in :data:`rds_gym.agents.config.CONFIG_DIR` (a test checks), named without
importing the variants' configuration, which imports the wrappers, which fit their base here."""
KEYS = ("gp", "t_f_factor", "c_bar")


@lru_cache(maxsize=1)
def adopted() -> dict[str, dict[str, dict[str, Any]]]:
    """``configs/ds.yml``, checked: per registered environment id, registered methods, known keys, a
    known GP regime, positive ``t_f_factor``, non-negative ``c_bar`` (``ValueError`` naming the entry
    otherwise)."""
    from rds_gym.envs import ENV_IDS

    name = SETTINGS_FILE.name
    data = limits.safe_yaml_load(SETTINGS_FILE.read_text(), what=str(SETTINGS_FILE)) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{name} must map environment ids to settings, got {type(data).__name__}")
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for env_id, methods in data.items():
        validation.choice(f"{name} environment", env_id, tuple(ENV_IDS))
        if not isinstance(methods, dict):
            raise ValueError(f"{name}: {env_id} must map method names to settings, got {methods!r}")
        rows: dict[str, dict[str, Any]] = {}
        for method, entry in methods.items():
            validation.choice(f"{name} method", method, catalogue.method_names())
            if not isinstance(entry, dict) or set(entry) - set(KEYS):
                raise ValueError(f"{name}: {method}'s entry must be a mapping of {KEYS}, got {entry!r}")
            gp = validation.choice(f"{method} gp", entry.get("gp", "bounded"), tuple(catalogue.GP_REGIMES))
            row: dict[str, Any] = {
                "gp": gp,
                "c_bar": validation.non_negative(f"{method} c_bar", entry.get("c_bar", 0.0)),
            }
            if "t_f_factor" in entry:
                row["t_f_factor"] = validation.positive(f"{method} t_f_factor", entry["t_f_factor"])
            rows[str(method)] = row
        out[str(env_id)] = rows
    return out


def bench_overrides(env_id: str, method: str) -> dict[str, Any]:
    """The settings ``method`` is fitted with on the bench in ``env_id``, as overrides of its registered
    ones (``{}`` where the search did not cover it): the GP regime's hyper-parameters, ``t_f`` as a
    data rule (:func:`rds_gym.catalogue.t_f_rule`) and ``c_bar``."""
    entry = adopted().get(env_id, {}).get(method)
    if entry is None:
        return {}
    out: dict[str, Any] = {**catalogue.GP_REGIMES[entry["gp"]], "c_bar": entry["c_bar"]}
    if "t_f_factor" in entry:
        out["t_f"] = catalogue.t_f_rule(entry["t_f_factor"])
    return out


def fit_bench_agent(spec: Any, method: str, demos: tuple[int, ...] | None = None, **overrides: Any) -> Any:
    """The DS agent of the bench's ``method`` row: :meth:`~rds_gym.agents.ds_agent.DSAgent.from_spec` on
    the task's training demonstrations (0-2 that it has, :func:`~rds_gym.agents.episodes.train_demos`;
    or ``demos``) with :func:`bench_overrides`, then ``overrides`` (a caller's own settings on top, such as
    a teaching session's seed or a test's ``c_bar``)."""
    from rds_gym.agents.ds_agent import DSAgent
    from rds_gym.agents.episodes import train_demos

    use = train_demos(spec) if demos is None else tuple(demos)
    return DSAgent.from_spec(spec, method, demos=use, **{**bench_overrides(spec.env_id, method), **overrides})
