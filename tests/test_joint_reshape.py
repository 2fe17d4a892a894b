"""JointReshape measures reshaping: the demonstrations leave the base system's straight line, the SEA
ranks tracker < Linear+RDS < base DS ≈ zero action, and the success tolerance is one the arm holds
under a learned agent's initial exploration noise.

The bands are around the numbers ``python benchmarks/joint_reference.py`` prints
(``results/joint/reference.md``), wide enough for another machine's floating point, narrow enough that
a task which cannot tell reshaping from standing still fails them.
"""

import math
from pathlib import Path

import numpy as np
import pytest

from rds_gym.agents.config import literal, load_entry
from rds_gym.bench.joint_reference import JOINT, hold_distances, reference_agents, reference_rows
from rds_gym.data.synthetic import via_line_motion
from rds_gym.envs.tasks.joint_reshape import (
    DEFAULT_MAX_SPEED,
    GOAL_TOLERANCE,
    START_GOAL_DEG,
    TOLERANCE_NOISE_STD,
    JointReshapeTask,
    default_start_goal,
)
from rds_gym.metrics import swept_error_area

PPO_CONFIG = Path(__file__).resolve().parents[1] / "rds_gym" / "agents" / "configs" / "ppo.yml"


def _sub(ref: np.ndarray, n: int = 100) -> np.ndarray:
    return ref[np.linspace(0, len(ref) - 1, n).round().astype(int)]


def _off_line(path: np.ndarray, start: np.ndarray, goal: np.ndarray) -> float:
    """Largest distance of ``path`` from the straight line through ``start`` and ``goal``."""
    c = (goal - start) / np.linalg.norm(goal - start)
    rel = path - start
    return float(np.linalg.norm(rel - np.outer(rel @ c, c), axis=1).max())


@pytest.mark.parametrize("robot", sorted(START_GOAL_DEG))
def test_demonstrations_leave_the_straight_line_and_stay_reachable(robot):
    start, goal = default_start_goal(robot)
    task = JointReshapeTask(start, goal)
    assert len(task.demonstrations) == len(task.references) == 7
    chord = np.linalg.norm(goal - start)
    for s, demo, ref in zip(task.starts, task.demonstrations, task.references, strict=True):
        # measured: 0.637-0.643 rad off the straight line, as far as the whole straight line is long
        assert 0.60 < _off_line(ref.pos, s, goal) < 0.68
        assert _off_line(ref.pos, s, goal) > 0.95 * chord
        np.testing.assert_allclose(demo.pos[0], s, atol=1e-12)
        assert np.linalg.norm(demo.pos[-1] - goal) < 2e-3
        # continuous velocity (the smooth hand-over): no step between samples beyond the motion's own
        fine = np.linspace(0.0, ref.duration, 14001)
        _, vel = via_line_motion(s, goal, task.gain, (0.0, 1.0), task.offset, fine)
        assert np.abs(np.diff(vel, axis=0)).max() < 0.01
        # measured peak 1.14 rad/s per joint: reachable, below the action scale (2 rad/s)
        assert np.abs(vel).max() < 0.65 * DEFAULT_MAX_SPEED
    starts = task.starts
    nearest = [min(np.linalg.norm(starts[i] - starts[j]) for j in (0, 1, 2)) for i in range(3, 7)]
    np.testing.assert_allclose(nearest, 0.05 * math.sqrt(7 / 3), rtol=1e-9)


def test_the_two_floors_miss_the_same_area_off_the_arm():
    """Standing still and the straight line score alike when the line starts with the motion, and
    not when it starts 0.25 s in (the paper's window), which is why the task begins it at once."""
    start, goal = default_start_goal("panda")
    ratios = {}
    for window in ((0.0, 1.0), (0.25, 1.25)):
        task = JointReshapeTask(start, goal, t_window=window)
        ratios[window] = [
            swept_error_area(s[None], _sub(r.pos)) / swept_error_area(np.linspace(s, goal, 1000), _sub(r.pos))
            for s, r in zip(task.starts, task.references, strict=True)
        ]
    # measured: 1.07 (the corner's rounding) and 1.99
    assert all(1.0 < r < 1.12 for r in ratios[(0.0, 1.0)]), ratios
    assert all(1.85 < r < 2.15 for r in ratios[(0.25, 1.25)]), ratios


def test_bad_windows_and_offsets_raise():
    start, goal = default_start_goal("panda")
    with pytest.raises(ValueError, match="hand-over"):
        JointReshapeTask(start, goal, t_window=(0.0, 0.2))
    with pytest.raises(ValueError, match="linearly independent"):
        JointReshapeTask(start, goal, offset=goal - start)


@pytest.fixture(scope="module")
def rows():
    """Clean episodes of the four reference agents from seen start 0 and held-out starts 3 and 6."""
    return reference_rows(demos=(0, 3, 6))


def _sea(rows, agent, demos):
    return float(np.mean([r["sea"] for r in rows if r["agent"] == agent and r["demo"] in demos]))


def test_sea_ranks_tracker_then_rds_then_the_two_floors(rows):
    zero, base = _sea(rows, "zero", (0, 3, 6)), _sea(rows, "base-ds", (0, 3, 6))
    rds_seen, rds_held = _sea(rows, "Linear+RDS", (0,)), _sea(rows, "Linear+RDS", (3, 6))
    tracker = _sea(rows, "tracker", (0, 3, 6))
    # measured (rad²): zero 0.218, base DS 0.210, Linear+RDS 0.0068 seen / 0.071 held-out, tracker 0.0053
    assert 0.19 < zero < 0.25 and 0.18 < base < 0.24
    assert 0.95 < zero / base < 1.12  # base DS ≈ zero action
    assert 0.004 < rds_seen < 0.012 and 0.05 < rds_held < 0.10
    assert 0.0035 < tracker < 0.008
    # the margins: RDS takes the held-out SEA to a third of the floors, the tracker to a tenth of RDS's
    assert rds_held < 0.5 * base and tracker < 0.2 * rds_held
    for demo in (0, 3, 6):  # the order holds at every start, the seen one included
        by = {r["agent"]: r["sea"] for r in rows if r["demo"] == demo}
        assert by["tracker"] < by["Linear+RDS"] < by["base-ds"] < 1.12 * by["zero"], (demo, by)


def test_tracker_and_rds_succeed_and_standing_still_does_not(rows):
    ok = {
        a: [r["success"] for r in rows if r["agent"] == a]
        for a in ("zero", "base-ds", "Linear+RDS", "tracker")
    }
    assert not any(ok["zero"]) and all(ok["base-ds"]) and all(ok["Linear+RDS"]) and all(ok["tracker"]), ok
    # standing still ends as far from the goal as the whole straight line: 2.3 tolerances
    assert all(r["final_distance"] > 2 * GOAL_TOLERANCE for r in rows if r["agent"] == "zero")


def test_tolerance_noise_is_the_ppo_configs_initial_exploration():
    entry = load_entry(PPO_CONFIG, JOINT)
    kwargs = literal("policy_kwargs", entry["policy_kwargs"])
    assert TOLERANCE_NOISE_STD == pytest.approx(math.exp(kwargs["log_std_init"]))


def test_the_arm_holds_the_tolerance_under_that_noise():
    d = np.concatenate([hold_distances(TOLERANCE_NOISE_STD, 600, seed) for seed in (0, 1)])
    q95 = float(np.quantile(d, 0.95))
    # measured over 5 seeds x 2000 steps: 0.264 rad, rounded up to GOAL_TOLERANCE = 0.27
    assert 0.85 * GOAL_TOLERANCE < q95 < GOAL_TOLERANCE
    assert np.mean(d <= GOAL_TOLERANCE) > 0.93


@pytest.mark.parametrize("agent", ["Linear+RDS", "tracker"])
def test_tracker_and_rds_succeed_under_the_exploration_noise(agent):
    import gymnasium as gym

    from rds_gym.bench.evaluate import env_kwargs
    from rds_gym.envs import task_spec

    env = gym.make(JOINT)
    spec = task_spec(env)
    env.close()
    policy = reference_agents(spec)[agent]
    env = gym.make(JOINT, **env_kwargs(policy, None, (0, 1, 2)))
    rng = np.random.default_rng(0)
    try:
        for demo in (0, 3):
            obs, _ = env.reset(seed=demo, options={"demo": demo})
            state, first, done, info = None, np.ones(1, dtype=bool), False, {}
            while not done:
                action, state = policy.predict(obs[None], state=state, episode_start=first)
                first = np.zeros(1, dtype=bool)
                noisy = np.clip(action[0] + TOLERANCE_NOISE_STD * rng.standard_normal(7), -1.0, 1.0)
                obs, _, terminated, truncated, info = env.step(noisy.astype(np.float32))
                done = terminated or truncated
            assert info["is_success"], (agent, demo, info["distance_to_goal"])
    finally:
        env.close()
