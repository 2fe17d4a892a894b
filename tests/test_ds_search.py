"""The DS side's settings search: its rule on analytic cases, the adopted file against the rule's choice
on the committed search, and the bench fitting its DS rows with what was adopted."""

from __future__ import annotations

import numpy as np
import pytest

from rds_gym import catalogue
from rds_gym.agents import ds_settings
from rds_gym.experiments import ds_search
from rds_gym.experiments.ds_search import Candidate, choose


def _rows(costs: dict[Candidate, list[float]], shapes=("A", "B")) -> list[dict]:
    return [
        {"key": c.key, "shape": s, "cost": list(v), "n_points": 0} for c, v in costs.items() for s in shapes
    ]


def test_the_default_stays_unless_the_winner_is_clearly_better():
    default = Candidate("Linear+RDS", "fit", 1.2, "bounded", 0.0)
    other = Candidate("Linear+RDS", "fit", 1.5, "ml", 0.0)
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 0.3, 12)
    # slightly better on average, but within the episodes' noise: the default stays
    tie = _rows({default: list(2.0 + noise), other: list(1.98 + noise[::-1])})
    assert choose(tie, [default, other]) == default
    # better on every episode by 0.2: a change with evidence
    clear = _rows({default: list(2.2 + noise), other: list(2.0 + noise)})
    assert choose(clear, [default, other]) == other


def test_c_bar_goes_to_the_largest_not_worse_than_the_least_cost():
    cands = [Candidate("Linear+RDS", "c_bar", 1.2, "ml", c) for c in (0.0, 5.0, 10.0, 20.0)]
    rng = np.random.default_rng(1)
    noise, other = rng.normal(0, 0.2, 12), rng.normal(0, 0.2, 12)
    # 10 differs from the least-cost 0 by noise alone; 20 is worse on every episode
    costs = {cands[0]: 2.0 + noise, cands[1]: 2.0 + noise, cands[2]: 2.0 + other, cands[3]: 2.5 + noise}
    assert choose(_rows({c: list(v) for c, v in costs.items()}), cands).c_bar == 10.0


def test_candidates_resolve_t_f_on_the_demonstrations():
    from rds_gym.data.demonstration import Demonstration

    t = np.linspace(0.0, 4.0, 5)
    demo = Demonstration(np.c_[t, t], np.ones((5, 2)), t)
    c = Candidate("Linear+RDS", "fit", 1.5, "authors", 0.0)
    got = c.overrides([demo])
    assert got["t_f"] == pytest.approx(6.0) and got["optimize_hyperparameters"] is False
    assert "c_bar" not in got  # c_bar acts only in the incremental stage
    assert Candidate("Linear+LMDS", "c_bar", None, "bounded", 10.0).overrides([demo]) == {"c_bar": 10.0}


def test_the_adopted_settings_are_the_rules_choice_on_the_committed_search():
    rows = ds_search.read_rows(ds_search.RESULTS_DIR / "ds_search.csv")
    for method in ds_search.GP_METHODS:
        win = choose(rows, ds_search.fit_candidates((method,)))
        win = choose(rows, ds_search.c_bar_candidates(win))
        assert ds_settings.adopted()["rds_gym/LasaDraw-v0"][method] == ds_search.adopted(win), method


def test_the_joint_setting_is_the_rules_choice_on_the_committed_joint_search():
    """JointReshape's Linear+RDS: the rule on ``ds_joint_search.csv`` (the relative GP regimes, c̄ as the
    same fractions of the task's top speed) is ``ds.yml``'s entry."""
    plan = ds_search.plan_for("joint")
    assert plan.methods == ds_search.JOINT_METHODS and plan.speed_scale == pytest.approx(0.02)
    rows = ds_search.read_rows(ds_search.RESULTS_DIR / "ds_joint_search.csv")
    assert {r["shape"] for r in rows} == {"JointReshape"}
    win = choose(rows, ds_search.fit_candidates(plan.methods, plan.regimes))
    cands = ds_search.c_bar_candidates(win, plan.speed_scale)
    assert [c.c_bar for c in cands] == pytest.approx([0.0, 0.1, 0.2, 0.4])
    win = choose(rows, cands)
    assert ds_settings.adopted()["rds_gym/JointReshape-v0"]["Linear+RDS"] == ds_search.adopted(win)
    with pytest.raises(ValueError, match="covers"):
        ds_search.plan_for("joint", ["SEDS+RDS"])


def test_no_tuning_shape_is_a_test_shape():
    from rds_gym.protocol import SKILL_TEST_SHAPES, TEST_SHAPES

    assert not set(ds_search.TUNING_SHAPES) & (set(TEST_SHAPES) | set(SKILL_TEST_SHAPES))


def test_the_bench_fits_its_rows_with_the_adopted_settings():
    import gymnasium as gym

    from rds_gym.envs import task_spec

    env = gym.make("rds_gym/LasaDraw-v0", shape="Angle")
    spec = task_spec(env)
    env.close()
    over = ds_settings.bench_overrides(spec.env_id, "Linear+RDS")
    assert over["relative_length_bounds"] == catalogue.ML_RELATIVE_BOUNDS and over["c_bar"] == 20.0
    agent = ds_settings.fit_bench_agent(spec, "Linear+RDS")
    demos = agent.train_demos_
    assert len(demos) == 3
    assert agent.learner.clock.t_f == pytest.approx(1.2 * max(float(d.t[-1]) for d in demos))
    assert agent.learner.c_bar == 20.0
    assert ds_settings.bench_overrides(spec.env_id, "DMP") == {}  # not searched: its registered settings
    joint = ds_settings.bench_overrides("rds_gym/JointReshape-v0", "Linear+RDS")  # its own search's
    assert joint["c_bar"] == 0.4 and "relative_length_bounds" not in joint  # the bounded regime
    assert ds_settings.bench_overrides("rds_gym/JointReshape-v0", "SEDS+RDS") == {}  # not searched there


def test_a_bad_settings_file_is_refused(tmp_path, monkeypatch):
    bad = tmp_path / "ds.yml"
    bad.write_text("rds_gym/LasaDraw-v0: {Linear+RDS: {gp: wide}}\n")
    monkeypatch.setattr(ds_settings, "SETTINGS_FILE", bad)
    ds_settings.adopted.cache_clear()
    try:
        with pytest.raises(ValueError, match="gp"):
            ds_settings.adopted()
        bad.write_text("rds_gym/LasaDraw-v0: {NoSuchMethod: {gp: ml}}\n")
        ds_settings.adopted.cache_clear()
        with pytest.raises(ValueError, match="NoSuchMethod"):
            ds_settings.adopted()
        bad.write_text("rds_gym/LasaDraw-v0: {Linear+RDS: {gp: ml, c_bar: -1}}\n")
        ds_settings.adopted.cache_clear()
        with pytest.raises(ValueError, match="c_bar"):
            ds_settings.adopted()
        bad.write_text("module:Env: {Linear+RDS: {gp: ml}}\n")
        ds_settings.adopted.cache_clear()
        with pytest.raises(ValueError, match="environment"):
            ds_settings.adopted()
    finally:
        ds_settings.adopted.cache_clear()


def test_the_settings_file_is_in_the_config_folder():
    from rds_gym.agents.config import CONFIG_DIR

    assert ds_settings.SETTINGS_FILE.parent == CONFIG_DIR and ds_settings.SETTINGS_FILE.is_file()
