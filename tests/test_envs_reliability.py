"""The environments' protocol and failure modes: closed environments, episode ends, options, bad ids."""

from __future__ import annotations

import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import rds_gym
from rds_gym.data import lasa
from rds_gym.envs.replay import replay_reference

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"
IDS = (LASA, JOINT)


def rollout(env: gym.Env, actions: np.ndarray, seed: int = 0) -> np.ndarray:
    obs = [env.reset(seed=seed)[0]]
    for a in actions:
        obs.append(env.step(a)[0])
    return np.array(obs)


@pytest.mark.parametrize("env_id", IDS)
def test_a_closed_environment_raises_and_leaves_a_live_one_alone(env_id):
    actions = np.random.default_rng(1).uniform(-1, 1, (30, 7 if env_id == JOINT else 2)).astype(np.float32)
    clean = gym.make(env_id, start_noise=0.01)
    try:
        expected = rollout(clean, actions)
    finally:
        clean.close()
    a = gym.make(env_id, start_noise=0.01, render_mode="rgb_array")
    a.reset(seed=0)
    old_id = a.unwrapped.sim.client_id
    a.close()
    b = gym.make(env_id, start_noise=0.01)
    try:
        # the situation of the bug: PyBullet gives the new client the closed one's id
        assert b.unwrapped.sim.client_id == old_id
        obs = [b.reset(seed=0)[0]]
        for act in actions:
            for call in (lambda act=act: a.step(act), lambda: a.reset(seed=3), a.render):
                with pytest.raises(RuntimeError, match="closed"):
                    call()
            # the closed env's parts refuse too, instead of driving the new client
            with pytest.raises(RuntimeError, match="closed"):
                a.unwrapped.robot.command(np.zeros(7))
            with pytest.raises(RuntimeError, match="closed"):
                a.unwrapped.sim.step()
            obs.append(b.step(act)[0])
    finally:
        b.close()
    np.testing.assert_array_equal(np.array(obs), expected)  # B is exactly what it would be alone
    a.close()  # closing twice is fine


@pytest.mark.parametrize("env_id", IDS)
def test_step_after_the_end_raises_until_reset(env_id):
    env = gym.make(env_id, max_steps=5)
    u = env.unwrapped
    try:
        with pytest.raises(ResetNeeded):
            u.step(np.zeros(u.action_space.shape))  # unwrapped: before the first reset
        env.reset(seed=0)
        for _ in range(5):
            *_, truncated, _ = env.step(np.zeros(u.action_space.shape))
        assert truncated
        for target in (env, u):
            with pytest.raises(ResetNeeded, match="call reset"):
                target.step(np.zeros(u.action_space.shape))
        assert u.elapsed_steps == 5  # nothing happened
        env.reset(seed=0)
        *_, info = env.step(np.zeros(u.action_space.shape))
        assert u.elapsed_steps == 1 and "sea" not in info
    finally:
        env.close()


def test_step_after_termination_raises():
    env = gym.make(LASA, shape="Line", demo=0, goal_tolerance=200.0)  # within it from the start
    try:
        env.reset(seed=0)
        n_ref = env.unwrapped.task_spec.reference_steps(0)
        for _ in range(n_ref - 1):  # success only once the reference has ended
            _, reward, terminated, truncated, _ = env.step(np.zeros(2))
            assert not (terminated or truncated) and reward < 0.1
        _, reward, terminated, _, _ = env.step(np.zeros(2))
        assert terminated and reward > 9.0
        with pytest.raises(ResetNeeded):
            env.step(np.zeros(2))  # the bonus is not paid again
    finally:
        env.close()


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize(
    "options, error, match",
    [
        ([("demo", 0)], TypeError, "options must be a dict"),
        ("demo", TypeError, "options must be a dict"),
        ({"demos": 0}, ValueError, "unknown options"),
        ({"seed": 0}, ValueError, "unknown options"),
        ({"demo": "1"}, TypeError, "demo"),
        ({"demo": 1.5}, TypeError, "demo"),
        ({"demo": 7}, ValueError, "demo"),
        ({"demo": -1}, ValueError, "demo"),
    ],
)
def test_bad_reset_options_raise_the_same_in_both(env_id, options, error, match):
    env = gym.make(env_id)
    try:
        env.reset(seed=0)
        with pytest.raises(error, match=match):
            env.reset(seed=0, options=options)
        with pytest.raises(ResetNeeded):  # a failed reset leaves no half-started episode
            env.unwrapped.step(np.zeros(env.action_space.shape))
    finally:
        env.close()


def test_good_reset_options():
    joint = gym.make(JOINT)
    try:
        obs, info = joint.reset(seed=4)
        assert info["demo"] in (0, 1, 2)  # drawn among the training demonstrations
        assert np.array_equal(joint.reset(seed=4, options={"demo": info["demo"]})[0], obs)
        assert {joint.reset(seed=s, options={})[1]["demo"] for s in range(20)} == {0, 1, 2}
        assert joint.reset(seed=0, options={"demo": 6})[1]["demo"] == 6  # held-out starts on request
        with pytest.raises(ValueError, match=r"\[0, 6\]"):
            joint.reset(options={"demo": 7})
    finally:
        joint.close()
    env = gym.make(LASA, shape="Angle", demo=2)
    try:
        assert env.reset(seed=0)[1]["demo"] == 2
        assert env.reset(seed=0, options={"demo": np.int64(5)})[1]["demo"] == 5
        assert {env.reset(seed=s, options={"demo": None})[1]["demo"] for s in range(40)} == set(range(7))
    finally:
        env.close()


@pytest.mark.parametrize("env_id", [LASA, JOINT])
def test_reset_option_start_starts_there_and_scores_against_the_demo(env_id):
    env = gym.make(env_id)
    spec = env.unwrapped.task_spec
    try:
        d = spec.dim
        start = spec.starts[1] + np.linspace(-0.02, 0.03, d) * (100.0 if spec.units == "mm" else 1.0)
        obs, info = env.reset(seed=3, options={"demo": 1, "start": start})
        assert info["demo"] == 1
        np.testing.assert_allclose(spec.position(obs), start, atol=1e-3 if spec.units == "mm" else 1e-4)
        assert env.unwrapped.demo_index == 1  # still scored against demonstration 1
        np.testing.assert_array_equal(env.unwrapped.reference.pos, spec.references[1].pos)
        # the start given is the reference's own: the very same episode as without the option
        a = env.reset(seed=3, options={"demo": 2})[0]
        b = env.reset(seed=3, options={"demo": 2, "start": list(spec.starts[2])})[0]
        np.testing.assert_array_equal(a, b)
        assert env.reset(seed=3, options={"demo": 2, "start": None})[0].tolist() == a.tolist()
        lo, hi = spec.position_bounds[:, 0], spec.position_bounds[:, 1]
        env.reset(options={"start": hi})  # the bounds themselves are inside
        bad = [
            (np.zeros(d + 1), ValueError, "shape"),
            ([float("nan")] * d, ValueError, "NaN|finite"),
            ("ab", (TypeError, ValueError), "start"),
            (hi + 1.0, ValueError, "inside the position bounds"),
            (lo - 1e-9, ValueError, "axes"),
        ]
        for value, error, match in bad:
            with pytest.raises(error, match=match):
                env.reset(seed=0, options={"demo": 0, "start": value})
            with pytest.raises(ResetNeeded):  # a refused reset leaves no episode
                env.step(np.zeros(d, dtype=np.float32))
    finally:
        env.close()


def test_the_offset_starts_go_through_the_reset_option():
    """The bench's offset episode is the episode from ``reset(options={"start": ...})``: the same path."""
    from rds_gym.agents.episodes import run_episode
    from rds_gym.agents.references import base_ds_agent
    from rds_gym.bench.evaluate import start_with_offset

    env = gym.make(LASA, shape="Angle")
    try:
        spec = env.unwrapped.task_spec
        agent = base_ds_agent(spec)
        offset = np.array([3.0, -4.0])
        start = start_with_offset(spec, 1, offset)
        np.testing.assert_allclose(start, spec.starts[1] + offset)  # well inside the bounds: no clipping
        rec = run_episode(env, agent, 1, 5, start=start, score_stall=True)
        obs, _ = env.reset(seed=5, options={"demo": 1, "start": spec.starts[1] + offset})
        np.testing.assert_allclose(spec.position(obs), spec.starts[1] + offset, atol=1e-3)
        same = run_episode(env, agent, 1, 5, start=spec.starts[1] + offset)
        assert rec["sea"] == same["sea"] and rec["steps"] == same["steps"]
        assert rec["path"][0] == pytest.approx(list(spec.starts[1] + offset), abs=1e-3)
    finally:
        env.close()


def test_two_point_demonstrations_work():
    env = gym.make(LASA, shape="Sine", n_points=2, demo=0)
    u = env.unwrapped
    try:
        obs, _ = env.reset(seed=0)
        assert u.reference.n_samples == 2 and np.isfinite(obs).all()
        for _ in range(3):
            obs, reward, *_ = env.step(np.ones(2))
        assert np.isfinite(obs).all() and np.isfinite(reward)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", ["CartPole-v1", "rds_gym/LasaDraw-v1", "LasaDraw-v0", 3])
def test_make_and_replay_refuse_foreign_ids(env_id):
    for call in (rds_gym.envs.make, replay_reference):
        with pytest.raises(ValueError, match="rds_gym/JointReshape-v0") as err:
            call(env_id)
        assert LASA in str(err.value)


def test_replay_refuses_a_foreign_environment_and_bad_arguments():
    cartpole = gym.make("CartPole-v1")
    try:
        with pytest.raises(ValueError, match="rds_gym/LasaDraw-v0"):
            replay_reference(cartpole)
    finally:
        cartpole.close()
    with pytest.raises(ValueError) as err:
        replay_reference(LASA, shape="Circle")
    assert all(name in str(err.value) for name in lasa.NAMES)
    with pytest.raises(ValueError, match="kuka_iiwa"):
        replay_reference(JOINT, robot="ur5")
    with pytest.raises(TypeError, match="shape"):
        replay_reference(JOINT, shape="Sshape")  # JointReshape has no shape
    env = gym.make(LASA)
    try:
        with pytest.raises(TypeError, match="id"):
            replay_reference(env, shape="Sshape")
    finally:
        env.close()


def test_replay_of_sshape_succeeds_with_the_known_sea():
    res = replay_reference(LASA, shape="Sshape", render_mode="rgb_array", render_size=(64, 48))
    assert res.is_success and res.steps < 700
    # mm², what `rds-gym replay --shape Sshape` reports (102 before episodes ran to the reference's end)
    assert res.sea == pytest.approx(93.8, abs=1.0)
    assert res.frame is not None and res.frame.shape == (48, 64, 3)


@pytest.mark.parametrize("env_id", IDS)
def test_gui_drawing_path_runs_in_real_time(env_id, monkeypatch):
    """The human-mode code (debug lines of the reference and the path, real-time pacing), on a
    headless client: PyBullet keeps debug items in DIRECT mode too."""
    monkeypatch.delenv("DISPLAY", raising=False)  # no window: Sim falls back to DIRECT
    env = gym.make(env_id, render_mode="human")
    u = env.unwrapped
    try:
        assert not u.sim.gui
        u.sim.gui = True  # take the GUI branches
        env.reset(seed=0)
        n_reference = len(u._view._gui_items)
        assert 50 <= n_reference <= 200
        t0 = time.perf_counter()
        for _ in range(8):
            env.step(np.zeros(env.action_space.shape))
        assert time.perf_counter() - t0 >= 7 * u.control_dt  # paced to real time
        assert len(u._view._gui_items) == n_reference + 8
        env.reset(seed=1)
        assert len(u._view._gui_items) == n_reference  # the old episode's lines are removed
    finally:
        env.close()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_substeps": 10**9}, "n_substeps must be an integer in \\[1, 1000\\]"),
        ({"max_steps": 10**12}, "max_steps"),
    ],
)
def test_huge_step_counts_are_refused_at_once(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(LASA, **kwargs)


@pytest.mark.parametrize("name", ["frame.txt", "frame", "frame.npz"])
def test_saving_a_frame_with_an_unsupported_suffix_names_the_supported_ones(tmp_path, name):
    from rds_gym.envs.replay import save_frame

    with pytest.raises(ValueError, match=r"\.png, \.jpg"):
        save_frame(tmp_path / name, np.zeros((4, 4, 3), np.uint8))
    assert list(tmp_path.iterdir()) == []


def test_saving_a_frame_is_atomic_and_readable(tmp_path):
    import matplotlib.pyplot as plt

    from rds_gym.envs.replay import save_frame

    out = tmp_path / "f.png"
    out.write_bytes(b"old")
    img = np.zeros((6, 5, 3), np.uint8)
    img[2, 3] = (255, 0, 0)
    save_frame(out, img)
    back = (plt.imread(out)[..., :3] * 255).round().astype(np.uint8)
    np.testing.assert_array_equal(back, img)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f.png"]  # no temporary file left


def test_cli_replay_to_a_txt_file_is_a_usage_error(tmp_path, capsys):
    from rds_gym.cli import main

    assert main(["replay", "--out", str(tmp_path / "frame.txt")]) == 2
    assert ".png" in capsys.readouterr().err
