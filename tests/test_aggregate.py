"""Normalised scores and their rliable aggregates, on rows built by hand (analytic truths)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from rds_gym.bench import aggregate

ENV = "rds_gym/LasaDraw-v0"


def _rows(agent: str, shape: str, seas, split: str = "seen", seed: int = 0) -> list[dict]:
    return [
        {"agent": agent, "env_id": ENV, "shape": shape, "seed": seed, "condition": "clean", "split": split,
         "demo": i, "sea": float(v)}
        for i, v in enumerate(seas)
    ]  # fmt: skip


def _grid(extra: list[dict] | None = None) -> list[dict]:
    rows = []
    for shape, (floor, ceiling) in {"A": (1000.0, 100.0), "B": (50.0, 10.0)}.items():
        rows += _rows("base-ds", shape, [floor] * 3)
        rows += _rows("tracker", shape, [ceiling] * 3)
        rows += _rows("half", shape, [(floor + ceiling) / 2] * 3)
    return rows + (extra or [])


def test_floor_scores_zero_ceiling_one_and_the_midpoint_half() -> None:
    m = aggregate.score_matrices(_grid(), ENV, "seen")
    assert np.allclose(m["base-ds"], 0) and np.allclose(m["tracker"], 1) and np.allclose(m["half"], 0.5)
    assert m["half"].shape == (3, 2)  # 3 episodes (runs) × 2 shapes (tasks)


def test_scale_of_a_shape_does_not_weigh_more() -> None:
    # the same relative miss on a large and a small shape gives the same score
    rows = _grid(_rows("x", "A", [1000 - 0.2 * 900] * 3) + _rows("x", "B", [50 - 0.2 * 40] * 3))
    assert np.allclose(aggregate.score_matrices(rows, ENV, "seen")["x"], 0.2)


def test_unfinished_agents_are_left_out_not_padded() -> None:
    rows = _grid(_rows("partial", "A", [500.0] * 3))
    assert "partial" not in aggregate.score_matrices(rows, ENV, "seen")


def test_offset_split_and_perturbations() -> None:
    assert aggregate.episode_split({"condition": "offset", "offset_mm": 5.0}) == "offset"
    assert aggregate.episode_split({"condition": "offset", "offset_mm": 0.0}) is None  # = the clean seen
    assert aggregate.episode_split({"condition": "push", "split": "seen"}) is None
    assert aggregate.episode_split({"condition": "clean", "split": "held-out"}) == "held-out"


@settings(max_examples=12, deadline=None)
@given(st.lists(st.floats(-2, 3), min_size=8, max_size=40))
def test_iqm_is_the_interquartile_mean_of_all_scores(scores: list[float]) -> None:
    m = np.array(scores[: len(scores) // 2 * 2]).reshape(-1, 2)
    est = aggregate.interval_estimates({"a": m}, reps=200)["a"]
    assert est["iqm"] == pytest.approx(stats.trim_mean(m.reshape(-1), 0.25), abs=1e-12)
    assert est["mean"] == pytest.approx(m.mean(), abs=1e-12)
    assert est["iqm_low"] <= est["iqm"] + 1e-12 <= est["iqm_high"] + 2e-12


def test_an_agents_interval_does_not_depend_on_the_other_agents() -> None:
    """Each agent bootstraps from its own stream: its interval with others in the table (in any order) is
    its interval alone."""
    rng = np.random.default_rng(3)
    a, b, c = (rng.normal(size=(6, 4)) for _ in range(3))
    alone = aggregate.interval_estimates({"a": a}, reps=300)["a"]
    assert aggregate.interval_estimates({"a": a}, reps=300)["a"] == alone  # the same run after run
    assert aggregate.interval_estimates({"b": b, "c": c, "a": a}, reps=300)["a"] == alone
    assert aggregate.interval_estimates({"a": a, "b": b}, reps=300)["a"] == alone
    other_seed = aggregate.interval_estimates({"a": a}, reps=300, seed=1)["a"]
    assert other_seed["iqm"] == alone["iqm"] and other_seed["iqm_low"] != alone["iqm_low"]
    p = aggregate.probability_of_improvement({"a": a, "b": b}, "a", "b", reps=300)
    assert aggregate.probability_of_improvement({"b": b, "a": a, "c": c}, "a", "b", reps=300) == p
    taus = np.array([-0.5, 0.0, 0.5])
    prof = aggregate.performance_profiles({"a": a, "b": b}, taus, reps=100)[1]["a"]
    assert np.array_equal(aggregate.performance_profiles({"c": c, "a": a}, taus, reps=100)[1]["a"], prof)
    state = np.random.get_state()  # noqa: NPY002  (what rliable reads)
    aggregate.interval_estimates({"a": a}, reps=50)
    assert np.array_equal(np.random.get_state()[1], state[1])  # noqa: NPY002  (left as it was)


def test_probability_of_improvement_of_a_dominant_agent() -> None:
    m = aggregate.score_matrices(_grid(), ENV, "seen")
    p, lo, hi = aggregate.probability_of_improvement(m, "tracker", "base-ds", reps=200)
    assert p == 1.0 and lo == 1.0
    p, _, _ = aggregate.probability_of_improvement(m, "half", "half", reps=200)
    assert p == 0.5  # ties count half


def test_performance_profile_fractions() -> None:
    m = aggregate.score_matrices(_grid(), ENV, "seen")
    prof, _ = aggregate.performance_profiles(m, np.array([0.25, 0.75]), reps=100)
    assert np.allclose(prof["half"], [1.0, 0.0]) and np.allclose(prof["tracker"], [1.0, 1.0])


def test_the_generated_verdict_states_rules_not_opinions() -> None:
    from rds_gym.bench.summary import verdict_lines

    est = {
        "tracker": {"iqm": 1.0, "iqm_low": 0.99, "iqm_high": 1.0},
        "a": {"iqm": 0.8, "iqm_low": 0.7, "iqm_high": 0.9},
        "b": {"iqm": 0.75, "iqm_low": 0.6, "iqm_high": 0.85},
        "Linear+RDS": {"iqm": 0.3, "iqm_low": 0.2, "iqm_high": 0.4},
    }
    p = {"a": {"Linear+RDS": (0.9, 0.8, 0.95)}, "b": {"Linear+RDS": (0.55, 0.45, 0.65)}}
    lines = verdict_lines(est, p, "seen starts")
    head = "- seen starts: highest normalised IQM (reference agents aside) a 0.8 [0.7, 0.9]"
    assert lines[0].startswith(head)
    assert "overlaps b's" in lines[0]  # b's upper bound 0.85 reaches a's lower bound 0.7
    assert "better: a 0.9; not separated: b 0.55" in lines[1]
    assert verdict_lines({"tracker": est["tracker"]}, {}, "x") == []


def test_the_performance_profile_figure_draws_every_agent(tmp_path) -> None:
    import matplotlib.image as mpimg

    from rds_gym.bench.figures import profiles_figure

    path = profiles_figure(_grid(), ENV, tmp_path / "profiles.png")
    assert path is not None and path.stat().st_size > 10_000
    image = mpimg.imread(path)
    assert image.ndim == 3 and image[..., :3].std() > 0.05  # drawn, not an empty canvas
    assert profiles_figure([r for r in _grid() if r["agent"] == "half"], ENV, tmp_path / "none.png") is None
