"""The budget check: its rule on analytic curves and random ones, and its runs kept and resumed."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rds_gym.agents import budget, search


def test_the_rule_on_analytic_curves() -> None:
    steps = [10, 20, 30, 40, 50]
    assert budget.flat_from(steps, [3.0, 2.0, 1.5, 1.48, 1.47]) == 30  # later gains 0.02, 0.03 < 0.05
    assert budget.flat_from(steps, [3.0, 3.0, 3.0, 3.0, 3.0]) == 10  # flat from the start
    assert budget.flat_from(steps, [3.0, 2.5, 2.0, 1.5, 1.0]) == 50  # still falling: the ceiling
    assert budget.flat_from(steps, [2.0, 1.0, 2.5, 0.97, 0.99]) == 20  # a bump after 20 changes nothing
    assert budget.flat_from(steps, [2.0, 1.0, 2.5, 0.9, 0.95]) == 40  # a later dip of 0.1 does
    assert budget.flat_from([5], [1.0]) == 5
    with pytest.raises(ValueError, match="increase"):
        budget.flat_from([10, 10], [1.0, 1.0])
    with pytest.raises(ValueError, match="as long"):
        budget.flat_from([10, 20], [1.0])
    with pytest.raises(ValueError, match="costs"):
        budget.flat_from([10, 20], [1.0, float("nan")])


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(-5, 5, allow_nan=False), min_size=1, max_size=30))
def test_the_budget_is_the_first_step_nothing_later_beats(costs: list[float]) -> None:
    """Against a brute-force reading of the rule: at the budget nothing later is lower by more than the
    tolerance, and at every earlier step something is."""
    steps = [10 * (i + 1) for i in range(len(costs))]
    b = budget.flat_from(steps, costs)
    i = steps.index(b)
    assert all(c >= costs[i] - budget.TOLERANCE for c in costs[i + 1 :])
    for j in range(i):
        assert min(costs[j + 1 :]) < costs[j] - budget.TOLERANCE


def test_runs_are_kept_resumed_and_summarised(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each (shape, seed) run is trained once and kept; the summary's budget is the rule's on the mean
    curve, and a decision needs every planned run."""
    calls: list[tuple[str | None, int]] = []

    def fake_curve(agent: str, task: search.SearchTask, unit: str | None, seed: int, workdir: Path) -> list:
        calls.append((unit, seed))
        # cost 3 - k per checkpoint k until 3 checkpoints in, then flat; seed 1 higher by 0.5
        return [
            {"env_steps": 10_000 * k, "cost": 3.0 - min(k, 3) + 0.5 * seed, "sea_median": 1.0, "success": 1.0}
            for k in range(1, 7)
        ]

    monkeypatch.setattr(budget, "curve_of_run", fake_curve)
    import datetime as dt

    budget.run("sac", "lasa", tmp_path, tmp_path / "w", deadline=dt.datetime.now(dt.UTC) - dt.timedelta(1))
    assert calls == []
    with pytest.raises(ValueError, match="0 of its 6 runs"):
        budget.chosen_budget("sac", "lasa", tmp_path)
    md = budget.run("sac", "lasa", tmp_path, tmp_path / "w")
    planned = [(u, s) for s in search.TRIAL_SEEDS for u in search.TUNING_SHAPES]
    assert calls == planned
    assert budget.chosen_budget("sac", "lasa", tmp_path) == 30_000
    text = md.read_text()
    assert "**Budget by the rule: 30000 env steps**." in text and "not a decision" not in text
    assert len((tmp_path / "sac_budget.csv").read_text().splitlines()) == 1 + 6 * len(planned)
    budget.run("sac", "lasa", tmp_path, tmp_path / "w")
    assert calls == planned  # nothing trained twice
    rec = tmp_path / "budget" / "sac-lasa" / "Sine_s0.json"
    rec.write_text(json.dumps({**json.loads(rec.read_text()), "agent": "ppo"}))
    with pytest.raises(ValueError, match="not a sac budget run"):
        budget.chosen_budget("sac", "lasa", tmp_path)


def test_the_mean_curve_uses_the_checkpoints_every_run_has() -> None:
    runs = [
        {"curve": [{"env_steps": 10, "cost": 1.0}, {"env_steps": 20, "cost": 3.0}]},
        {"curve": [{"env_steps": 10, "cost": 2.0}]},
    ]
    assert budget.mean_curve(runs) == ([10], [pytest.approx(1.5)])
    assert np.isclose(budget.mean_curve(runs[:1])[1][1], 3.0)
