"""Samples-to-match (interpolated, right-censored, order-statistic intervals); what a summary says first."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rds_gym.bench.tables import format_samples_to_match, run_samples_to_match, samples_to_match


def test_crossing_is_interpolated_between_the_evaluations() -> None:
    # SEA 300 at 10 k, 100 at 20 k: a target of 150 is met three quarters of the way
    assert run_samples_to_match([(0, 500.0), (10_000, 300.0), (20_000, 100.0)], 150.0) == (17_500.0, True)


def test_first_evaluation_already_matching_and_never_matching() -> None:
    assert run_samples_to_match([(2825, 80.0), (102_825, 300.0)], 100.0) == (2825.0, True)  # a clone
    assert run_samples_to_match([(0, 900.0), (50_000, 400.0)], 100.0) == (50_000.0, False)  # censored
    with pytest.raises(ValueError, match="finite evaluation"):
        run_samples_to_match([(0, math.nan)], 1.0)


@given(
    st.lists(st.floats(1.0, 1e4), min_size=1, max_size=12),
    st.floats(1.0, 1e4),
)
def test_the_count_lies_between_the_bracketing_evaluations(seas: list[float], target: float) -> None:
    points = [(1000.0 * i, v) for i, v in enumerate(seas)]
    samples, reached = run_samples_to_match(points, target)
    first = next((i for i, v in enumerate(seas) if v <= target), None)
    assert reached == (first is not None)
    if first is None:
        assert samples == points[-1][0]
    elif first == 0:
        assert samples == 0.0
    else:
        assert points[first - 1][0] <= samples <= points[first][0]


def _curves(runs: dict[tuple[str, int], list[tuple[int, float]]]) -> list[dict]:
    return [
        {"agent": "a", "shape": shape, "seed": seed, "env_steps": s, "sea": v}
        for (shape, seed), pts in runs.items()
        for s, v in pts
    ]


def test_per_shape_targets_median_and_censoring() -> None:
    # shape X's target is 100, Y's 1000: the same curve values cross at different counts
    runs = {
        ("X", 0): [(0, 200.0), (10, 50.0)],  # crosses at 100/150 of the way: 6.67
        ("X", 1): [(0, 200.0), (10, 150.0)],  # never: censored
        ("Y", 0): [(0, 2000.0), (10, 500.0)],  # 1000 at 2/3 of the way: 6.67
        ("Y", 1): [(0, 900.0), (10, 800.0)],  # at once: 0
        ("Y", 2): [(0, 3000.0), (10, 1000.0)],  # at the second evaluation: 10
    }
    m = samples_to_match(_curves(runs), "a", {"X": 100.0, "Y": 1000.0})
    assert m is not None and m["runs"] == 5 and m["censored"] == 1
    # sorted: 0, 6.67, 6.67, 10, inf -> the median is the third
    assert m["median"] == pytest.approx(20 / 3)
    assert m["low"] <= m["median"] <= m["high"]
    assert math.isinf(m["high"])  # a resample with three censored runs is possible
    assert "beyond budget" in format_samples_to_match(m) and "(1/5 censored)" in format_samples_to_match(m)
    assert samples_to_match(_curves(runs), "b", {"X": 1.0}) is None


def test_a_median_beyond_the_budget_is_said_so() -> None:
    runs = {("X", s): [(0, 500.0), (10, 400.0)] for s in range(3)}
    m = samples_to_match(_curves(runs), "a", {"X": 100.0})
    assert m is not None and math.isinf(m["median"]) and m["censored"] == 3
    assert format_samples_to_match(m).startswith("beyond budget [beyond budget, beyond budget]")


def test_an_incomplete_grid_says_so_first() -> None:
    """A summary over part of its grid states how many runs it holds and which have no record."""
    from rds_gym.bench.runner import Job
    from rds_gym.bench.summary import coverage_lines

    assert coverage_lines(10, []) == []
    missing = [Job("sac", "rds_gym/LasaDraw-v0", s, seed) for s in ("Angle", "Snake") for seed in (1, 2)]
    text = "\n".join(coverage_lines(6, missing))
    assert "6 of 10 runs" in text
    assert "sac on rds_gym/LasaDraw-v0: 4 run(s) missing (shapes Angle, Snake; seeds 1, 2)" in text


def test_the_terminal_gets_the_glance_and_a_quick_run_says_it_is_a_smoke_test() -> None:
    from rds_gym import bench
    from rds_gym.bench.summary import SMOKE_LINES, glance

    text = "# Bench\n\nintro\n\n## env: per shape\n\n| a |\n\n"
    text += "## env: at a glance\n\n| b |\n\n## env: offsets\n"
    assert glance(text) == "## env: at a glance\n\n| b |\n"
    assert glance("# Bench\n\nintro") == "# Bench\n\nintro"
    assert bench.QUICK.smoke and bench.QUICK_SKILL.smoke and not bench.FULL.smoke and not bench.SKILL.smoke
    assert "smoke test, not a result" in SMOKE_LINES[0]


def test_no_learning_curve_figure_without_a_curve(tmp_path) -> None:
    from rds_gym.bench.figures import learning_curves

    point = {"env_id": "rds_gym/LasaDraw-v0", "agent": "bc", "shape": "Angle", "seed": 0}
    one_point = [{**point, "env_steps": 0, "sea": 80.0, "success": 1.0}]
    assert learning_curves(one_point, tmp_path / "a.png") is None
    assert not (tmp_path / "a.png").exists()
