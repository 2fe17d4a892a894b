"""The Gymnasium environments: API conformance, determinism, reward bookkeeping, control, rendering."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest

import rds_gym
from rds_gym import metrics
from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.envs import render as rendering
from rds_gym.envs.tasks import aligned_reference

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"
IDS = (LASA, JOINT)


def make(env_id: str, **kwargs) -> gym.Env:
    return gym.make(env_id, **kwargs)


def follow_actions(env: gym.Env) -> np.ndarray:
    """The actions that command exactly the aligned reference's velocity, step by step."""
    u = env.unwrapped
    ref = aligned_reference(u.reference, u.control_dt, u.max_steps)
    return (np.diff(ref, axis=0) / u.control_dt / u.max_speed).astype(np.float32)


def run(env: gym.Env, actions: np.ndarray, seed: int | None = 0, options: dict | None = None):
    """Reset, then step through ``actions`` until the episode ends; returns obs, rewards, infos, flags."""
    obs, _ = env.reset(seed=seed, options=options)
    observations, rewards, infos = [obs], [], []
    terminated = truncated = False
    for a in actions:
        obs, r, terminated, truncated, info = env.step(a)
        observations.append(obs)
        rewards.append(r)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(observations), np.array(rewards), infos, terminated, truncated


def test_registration_keeps_import_light():
    code = (
        "import sys, gymnasium, rds_gym; "
        "assert 'pybullet' not in sys.modules, 'import rds_gym imported pybullet'; "
        "specs = [gymnasium.spec(i) for i in rds_gym.envs.ENV_IDS]; "
        # the time limit is registered (truncation, gymnasium's TimeLimit) and no other argument is
        "assert [s.max_episode_steps for s in specs] == [700, 300] and all(s.kwargs == {} for s in specs)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
    assert set(rds_gym.envs.ENV_IDS) == set(IDS)


@pytest.mark.parametrize("env_id, limit", [(LASA, 700), (JOINT, 300)])
def test_the_time_limit_is_truncation_and_agrees_everywhere(env_id, limit):
    env = make(env_id)
    try:
        env.reset(seed=0)
        u = env.unwrapped
        assert u.max_steps == u.task.DEFAULT_MAX_STEPS == limit == gym.spec(env_id).max_episode_steps
        assert u.task_spec.max_steps == limit == env.spec.max_episode_steps
    finally:
        env.close()
    # a longer limit, through rds_gym.envs.make, is honoured by the env and gymnasium's TimeLimit alike
    longer = rds_gym.envs.make(env_id, max_steps=limit + 7)
    try:
        _, rewards, infos, terminated, truncated = run(
            longer, np.zeros((limit + 20, longer.action_space.shape[0]))
        )
    finally:
        longer.close()
    assert truncated and not terminated and len(rewards) == limit + 7
    assert "sea" in infos[-1] and "path" in infos[-1]  # the env's own end, not a wrapper's cut
    c = longer.unwrapped.reward_config
    dt = longer.unwrapped.control_dt
    # no one-off truncation penalty: the last step pays what every step after the reference pays
    assert rewards[-1] == pytest.approx(
        -infos[-1]["area"] / c.area_scale - c.distance_penalty * infos[-1]["distance_to_goal"] * dt
    )
    # a shorter limit through gymnasium.make works (the environment truncates before the TimeLimit)
    shorter = make(env_id, max_steps=20)
    try:
        _, rewards, infos, _, truncated = run(shorter, np.zeros((30, shorter.action_space.shape[0])))
        assert truncated and len(rewards) == 20 and "path" in infos[-1]
    finally:
        shorter.close()


@pytest.mark.parametrize("env_id", IDS)
def test_passes_gymnasium_and_sb3_checkers_without_warnings(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make(env_id)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
            sb3_check_env(env)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_and_actions_give_bitwise_identical_observations(env_id):
    kwargs = {"start_noise": 3.0} if env_id == LASA else {"start_noise": 0.05}
    a, b = make(env_id, **kwargs), make(env_id, **kwargs)
    actions = (
        np.random.default_rng(5).uniform(-1.5, 1.5, size=(120, a.action_space.shape[0])).astype(np.float32)
    )
    try:
        obs_a = run(a, actions, seed=11)[0]
        obs_b = run(b, actions, seed=11)[0]
        run(a, actions[::-1], seed=3)  # another episode in between must leave no trace
        obs_c = run(a, actions, seed=11)[0]
        obs_d = run(a, actions, seed=12)[0]
    finally:
        a.close()
        b.close()
    assert obs_a.dtype == np.float32
    assert np.array_equal(obs_a, obs_b)
    assert np.array_equal(obs_a, obs_c)
    assert not np.array_equal(obs_a[0], obs_d[0])  # the noise follows the seed


@pytest.mark.parametrize("env_id", IDS)
def test_summed_area_rewards_equal_minus_aligned_sea(env_id):
    env = make(env_id)
    u = env.unwrapped
    rng = np.random.default_rng(0)
    actions = np.clip(follow_actions(env) + rng.normal(0, 0.3, (u.max_steps, u.action_space.shape[0])), -1, 1)
    try:
        _, rewards, infos, terminated, truncated = run(env, actions.astype(np.float32))
    finally:
        env.close()
    assert terminated or truncated
    end = infos[-1]
    areas = np.array([i["area"] for i in infos])
    sea_aligned = metrics.swept_error_area(end["path"], end["reference"], resample=None)
    scale = u.reward_config.area_scale
    assert -areas.sum() / scale == pytest.approx(-sea_aligned / scale, rel=1e-9)
    # the rewards are exactly the area terms, the bonus on success and the cost of lingering after
    # the reference has ended
    c, n_ref = u.reward_config, u.task_spec.reference_steps(u.demo_index)
    linger = sum(
        c.distance_penalty * i["distance_to_goal"] * u.control_dt
        for k, i in enumerate(infos, start=1)
        if k >= n_ref and not i["is_success"] and i["distance_to_goal"] > c.goal_tolerance
    )
    bonus = c.success_bonus if terminated else 0.0
    assert rewards.sum() == pytest.approx(-areas.sum() / scale + bonus - linger, rel=1e-9, abs=1e-9)
    assert len(infos) >= n_ref  # nothing ends before the reference does, unless truncated
    assert len(end["path"]) == len(infos) + 1 == len(end["reference"])
    assert end["sea"] == pytest.approx(
        metrics.swept_error_area(end["path"], u.reference.pos, resample="path")
    )


@pytest.mark.parametrize("shape", ["GShape", "Zshape", "NShape", "RShape"])
def test_following_the_demonstration_reaches_the_goal_with_small_error(shape):
    env = make(LASA, shape=shape, demo=3)
    try:
        _, rewards, infos, terminated, _ = run(env, follow_actions(env))
        u = env.unwrapped
        demo = u.reference
    finally:
        env.close()
    end = infos[-1]
    assert terminated and end["is_success"] and end["distance_to_goal"] <= 1.0
    assert rewards[-1] > 9.0  # the bonus
    assert len(rewards) >= u.task_spec.reference_steps(3)  # success only once the reference has ended
    aligned = metrics.swept_error_area(end["path"], end["reference"], resample=None)
    assert aligned < 10.0  # mm², over a whole shape
    assert np.max(np.linalg.norm(end["path"] - end["reference"], axis=1)) < 0.5  # mm
    # the paper's SEA is at the floor set by the demonstration's own non-uniform sampling
    floor = metrics.swept_error_area(demo.pos, demo.pos, resample="path")
    assert end["sea"] < 1.15 * floor + 10.0
    zero = make(LASA, shape=shape, demo=3)
    try:
        zero_end = run(zero, np.zeros((u.max_steps, 2), np.float32))[2][-1]
    finally:
        zero.close()
    assert end["sea"] < 0.5 * zero_end["sea"]


def test_joint_reshape_following_the_reference_succeeds():
    env = make(JOINT)
    try:
        _, _, infos, terminated, _ = run(env, follow_actions(env))
    finally:
        env.close()
    end = infos[-1]
    assert terminated and end["is_success"]
    assert metrics.swept_error_area(end["path"], end["reference"], resample=None) < 0.1  # rad²
    zero = make(JOINT)
    try:
        zero_end = run(zero, np.zeros((300, 7), np.float32))[2][-1]
    finally:
        zero.close()
    # measured: 0.044 rad² (open loop, a step behind the time-aligned reference) against zero's 0.219
    assert metrics.swept_error_area(end["path"], end["reference"], None) < 0.3 * metrics.swept_error_area(
        zero_end["path"], zero_end["reference"], None
    )


@pytest.mark.parametrize("env_id", IDS)
def test_zero_actions_are_truncated_paying_for_the_time_away_from_the_goal(env_id):
    env = make(env_id)
    u = env.unwrapped
    try:
        _, rewards, infos, terminated, truncated = run(
            env, np.zeros((u.max_steps + 5, u.action_space.shape[0]))
        )
    finally:
        env.close()
    assert truncated and not terminated
    assert len(rewards) == u.max_steps == u.task.DEFAULT_MAX_STEPS
    end = infos[-1]
    assert not end["is_success"] and end["distance_to_goal"] > 2 * u.reward_config.goal_tolerance
    c, n_ref = u.reward_config, u.task_spec.reference_steps(u.demo_index)
    linger = c.distance_penalty * end["distance_to_goal"] * u.control_dt
    assert rewards[-1] == pytest.approx(-end["area"] / c.area_scale - linger)
    assert rewards[n_ref - 2] == pytest.approx(-infos[n_ref - 2]["area"] / c.area_scale)  # step n_ref - 1
    assert rewards[n_ref - 1] == pytest.approx(
        -infos[n_ref - 1]["area"] / c.area_scale
        - c.distance_penalty * infos[n_ref - 1]["distance_to_goal"] * u.control_dt
    )
    path = end["path"]
    assert np.max(np.linalg.norm(path - path[0], axis=1)) < 0.05  # the arm stayed where it started


@pytest.mark.parametrize("env_id", IDS)
def test_out_of_range_actions_act_like_the_clipped_action(env_id):
    a, b = make(env_id), make(env_id)
    dim = a.action_space.shape[0]
    raw = np.random.default_rng(2).uniform(-4.0, 4.0, size=(40, dim))
    try:
        obs_raw = run(a, raw, seed=1)[0]  # float64 input
        obs_clip = run(b, np.clip(raw, -1, 1), seed=1)[0]
        obs_list = run(b, [list(x) for x in raw], seed=1)[0]
        raw32 = raw.astype(np.float32)
        obs_raw32 = run(a, raw32, seed=1)[0]
        obs_clip32 = run(b, np.clip(raw32, -1, 1), seed=1)[0]
    finally:
        a.close()
        b.close()
    assert np.array_equal(obs_raw, obs_clip)
    assert np.array_equal(obs_raw, obs_list)
    assert np.array_equal(obs_raw32, obs_clip32)
    velocities = obs_raw[1:, 2:4] if env_id == LASA else obs_raw[1:, 7:14]
    assert np.max(np.abs(velocities)) > 0.9 * a.unwrapped.max_speed  # it did move at full speed


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_actions_raise(env_id, bad):
    env = make(env_id)
    try:
        env.reset(seed=0)
        action = np.zeros(env.action_space.shape, np.float32)
        action[0] = bad
        with pytest.raises(ValueError, match="finite"):
            env.step(action)
        with pytest.raises(ValueError, match="shape"):
            env.step(np.zeros(env.action_space.shape[0] + 1))
    finally:
        env.close()


def test_unknown_shape_raises_naming_the_valid_shapes():
    with pytest.raises(ValueError) as err:
        make(LASA, shape="Circle")
    assert "Circle" in str(err.value)
    assert all(name in str(err.value) for name in lasa.SINGLE_NAMES)


V, T = ValueError, TypeError
PUSH = {"kind": "push", "start": 0.5, "duration": 0.2}


@pytest.mark.parametrize(
    "env_id, kwargs, error, match",
    [
        (LASA, {"max_speed": -1.0}, V, "max_speed"),
        (LASA, {"max_speed": 0.0}, V, "max_speed"),
        (LASA, {"max_speed": float("nan")}, V, "max_speed"),
        (LASA, {"max_speed": "fast"}, T, "max_speed"),
        (LASA, {"start_noise": -0.5}, V, "start_noise"),
        (LASA, {"control_dt": "0.01"}, T, "control_dt"),
        (LASA, {"demo": 7}, V, "demo"),
        (LASA, {"demo": 1.5}, T, "demo"),
        (LASA, {"demos": [0, 0]}, V, "demos"),
        (LASA, {"demos": []}, V, "demos"),
        (LASA, {"demos": 3}, T, "demos"),
        (LASA, {"n_points": 1}, V, "n_points"),
        (LASA, {"n_points": 1001}, V, "n_points"),
        (LASA, {"robot": "ur5"}, V, "panda"),
        (LASA, {"shape": 5}, V, "GShape"),
        (LASA, {"n_substeps": 0}, V, "n_substeps"),
        (LASA, {"max_steps": 2.5}, T, "max_steps"),
        (LASA, {"goal_tolerance": 0.0}, V, "goal_tolerance"),
        (LASA, {"area_scale": "big"}, T, "area_scale"),
        (LASA, {"render_mode": "ascii"}, V, "render_mode"),
        (LASA, {"render_size": 480}, T, "render_size"),
        (LASA, {"perturbation": {"kind": "shove", "start": 0.5, "duration": 0.2}}, V, "kind"),
        (LASA, {"perturbation": {"kind": "hold", "start": -1.0, "duration": 0.2}}, V, "start"),
        (LASA, {"perturbation": {"kind": "hold", "start": 0.5, "duration": 0.0}}, V, "duration"),
        (LASA, {"perturbation": {"kind": "hold", "start": 0.5}}, V, "duration"),
        (LASA, {"perturbation": {"kind": "hold", "start": "soon", "duration": 0.2}}, T, "start"),
        (LASA, {"perturbation": PUSH}, V, "velocity"),
        (LASA, {"perturbation": {**PUSH, "velocity": (1.0, 2.0, 3.0)}}, V, "2"),
        (LASA, {"perturbation": {**PUSH, "velocity": (1.0, np.nan)}}, V, "NaN"),
        (
            LASA,
            {"perturbation": {"kind": "hold", "start": 0.5, "duration": 0.2, "velocity": (1, 1)}},
            V,
            "unknown",
        ),
        (LASA, {"perturbation": [("kind", "hold")]}, T, "dict"),
        (JOINT, {"max_speed": -2.0}, V, "max_speed"),
        (JOINT, {"start_noise": -0.1}, V, "start_noise"),
        (JOINT, {"goal": [0.0] * 6}, V, "goal"),
        (JOINT, {"start": [0.0] * 6, "goal": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6]}, V, "7 joint angles"),
        (JOINT, {"start": [0.0] * 7, "goal": [0.0] * 7}, V, "linearly independent"),
        (JOINT, {"offset": 3.0}, V, "limits"),
        (JOINT, {"offset": [0.1, 0.2]}, V, "offset"),
        (JOINT, {"gain": 0.0}, V, "gain"),
        (JOINT, {"t_window": (1.0, 0.5)}, V, "t_window"),
        (JOINT, {"robot": "ur5"}, V, "kuka_iiwa"),
        (JOINT, {"perturbation": {**PUSH, "velocity": (1.0, 2.0)}}, V, "7"),
    ],
)
def test_bad_arguments_raise(env_id, kwargs, error, match):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium.make warns about an unknown render_mode first
        with pytest.raises(error, match=match):
            make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", IDS)
def test_rgb_array_render_shows_both_paths(env_id):
    env = make(env_id, render_mode="rgb_array", render_size=(240, 200))
    try:
        env.reset(seed=0)
        for a in follow_actions(env)[:40]:
            env.step(0.7 * a)
        img = env.render()
    finally:
        env.close()
    assert isinstance(img, np.ndarray) and img.dtype == np.uint8 and img.shape == (200, 240, 3)
    for colour in (rendering.REFERENCE_RGB, rendering.PATH_RGB):
        assert np.all(img == np.array(colour, np.uint8), axis=2).sum() > 20, colour
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # the scene itself is rendered too


@pytest.mark.parametrize("env_id", IDS)
def test_close_twice_is_fine(env_id):
    env = make(env_id)
    env.reset(seed=0)
    env.close()
    env.close()
    assert env.unwrapped.sim.closed


def test_hold_keeps_the_arm_still_and_it_recovers():
    hold = {"kind": "hold", "start": 0.5, "duration": 0.5}
    env = make(LASA, shape="GShape", demo=0, perturbation=hold)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    ref = aligned_reference(u.reference, u.control_dt, u.max_steps)
    try:
        for k in range(u.max_steps):
            p = obs[:2].astype(float)
            # a tracking controller: the reference velocity plus feedback on the position error
            a = ((ref[k + 1] - ref[k]) / u.control_dt + 4.0 * (ref[k] - p)) / u.max_speed
            obs, _, terminated, truncated, info = env.step(a)
            if terminated or truncated:
                break
    finally:
        env.close()
    positions = info["path"]
    first, last = int(round(0.5 / u.control_dt)), int(round(1.0 / u.control_dt))  # held steps
    held = positions[first + 2 : last + 1]  # after the first two held steps the arm has stopped
    assert np.max(np.linalg.norm(held - held[0], axis=1)) < 0.05  # mm
    assert np.linalg.norm(positions[first + 1] - positions[first]) < 0.1
    assert np.linalg.norm(held[-1] - ref[last]) > 10.0  # the reference went on without the arm
    assert np.linalg.norm(positions[last + 1] - positions[last]) > 1.0  # moving again
    assert terminated and info["is_success"]


def test_push_displaces_the_path_during_its_interval():
    push = {"kind": "push", "start": 0.5, "duration": 0.2, "velocity": (0.0, -60.0)}
    plain, pushed = make(LASA, shape="Sine", demo=0), make(LASA, shape="Sine", demo=0, perturbation=push)
    try:
        actions = follow_actions(plain)
        a = run(plain, actions)[0]
        b = run(pushed, actions)[0]
    finally:
        plain.close()
        pushed.close()
    start, end = 20, 28  # steps 20..27 are pushed
    assert np.array_equal(a[: start + 1], b[: start + 1])
    shift = b[end, :2] - a[end, :2]
    assert shift[1] == pytest.approx(-60.0 * 0.2, abs=1.5) and abs(shift[0]) < 1.5


def test_every_lasa_demonstration_is_reachable_with_the_fixed_orientation():
    env = make(LASA)
    u = env.unwrapped
    arm, frame = u.robot, u.frame
    worst_pos = worst_orn = 0.0
    try:
        for name in lasa.SINGLE_NAMES:
            for demo in lasa.load(name).demos:
                points = frame.to_world(demo.pos[::20])
                arm.reset(arm.solve_ik(points[0]))
                for w in points:  # track the path with one IK call per point, as the controller does
                    arm._set_positions(arm.ik(w))
                    pos, orn = arm.ee_pose()
                    worst_pos = max(worst_pos, float(np.linalg.norm(pos - w)))
                    worst_orn = max(worst_orn, 1.0 - abs(float(np.dot(orn, arm.orientation))))
    finally:
        env.close()
    assert worst_pos < 1e-3  # m (0.2 dataset mm)
    assert worst_orn < 1e-6


def test_unreachable_set_points_are_handled():
    env = make(LASA, shape="RShape")
    u = env.unwrapped
    try:
        env.reset(seed=0)
        for _ in range(250):
            obs, _, _, _, info = env.step(np.array([1.0, 1.0], np.float32))  # towards the far corner
            assert np.all(np.isfinite(obs)) and obs in env.observation_space
        q, qd = u.robot.joint_state()
    finally:
        env.close()
    assert np.all((q >= u.robot.lower - 1e-3) & (q <= u.robot.upper + 1e-3))
    assert np.max(np.abs(qd)) < 0.05  # came to rest as close as it can, no oscillation
    assert np.all(np.abs(info["distance_to_goal"]) < 90.0)


def test_lasa_attributes_for_demonstration_driven_agents():
    env = make(LASA, shape="Angle", demos=[0, 2, 4], n_points=100)
    u = env.unwrapped
    try:
        assert u.control_dt == 0.025 and u.metadata["render_fps"] == 40
        assert (
            u.max_speed == 100.0 > max(np.linalg.norm(d.vel, axis=1).max() for d in lasa.load("Angle").demos)
        )
        assert np.array_equal(u.goal, np.zeros(2))
        assert len(u.demonstrations) == 3 and all(isinstance(d, Demonstration) for d in u.demonstrations)
        assert all(d.n_samples == 100 for d in u.demonstrations)
        np.testing.assert_array_equal(u.demonstrations[1].pos, lasa.load("Angle").demos[2].subsample(100).pos)
        seen = {env.reset(seed=s)[1]["demo"] for s in range(20)}
        assert seen <= {0, 2, 4} and len(seen) > 1
        obs, info = env.reset(seed=0, options={"demo": 6})
        assert info["demo"] == 6
        np.testing.assert_allclose(obs[:2], lasa.load("Angle").demos[6].pos[0], atol=0.05)
        assert obs[4] == 0.0 and np.all(obs[2:4] == 0.0)
    finally:
        env.close()
    noisy = make(LASA, shape="Angle", demo=1, start_noise=4.0)
    try:
        starts = np.array([noisy.reset(seed=s)[0][:2] for s in range(6)])
    finally:
        noisy.close()
    offsets = starts - lasa.load("Angle").demos[1].pos[0]
    assert np.all(np.abs(offsets) <= 4.0 + 0.05) and np.std(offsets) > 0.5


def test_joint_reshape_reference_and_demonstration():
    env = make(JOINT)
    u = env.unwrapped
    try:
        assert len(u.task.references) == len(u.task.demonstrations) == 7
        for i, (demo, ref) in enumerate(zip(u.task.demonstrations, u.task.references, strict=True)):
            start = u.task.starts[i]
            assert isinstance(demo, Demonstration) and demo.dim == 7 and demo.n_samples == 100
            np.testing.assert_allclose(ref.pos[0], start)
            np.testing.assert_allclose(demo.pos[0], start)
            assert np.linalg.norm(ref.pos[-1] - u.goal) < 2e-3
            # the paper's line, +20 deg per joint in 1 s from the start, until the hand-over begins
            line = ref.t <= 1.0 - 0.5 / u.gain
            np.testing.assert_allclose(
                ref.pos[line], start + ref.t[line, None] * np.deg2rad(20.0), atol=1e-12
            )
            assert np.all(ref.pos >= u.robot.lower) and np.all(ref.pos <= u.robot.upper)
            assert np.max(np.abs(ref.vel)) < u.max_speed < np.min(u.robot.max_velocity)
            assert ref.duration == pytest.approx(3.5)
        np.testing.assert_array_equal(u.task.starts[6], u.start)
        obs, info = env.reset(seed=0)
        assert info["demo"] in (0, 1, 2)
        np.testing.assert_allclose(obs[:7], u.task.starts[info["demo"]], atol=1e-6)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", IDS)
def test_kuka_iiwa_works_too(env_id):
    env = make(env_id, robot="kuka_iiwa", **({"shape": "NShape", "demo": 2} if env_id == LASA else {}))
    try:
        _, _, infos, terminated, _ = run(env, follow_actions(env))
    finally:
        env.close()
    assert terminated and infos[-1]["is_success"]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_async_vector_env(env_id):
    envs = gym.vector.AsyncVectorEnv([lambda: gym.make(env_id)] * 2)
    try:
        obs, _ = envs.reset(seed=[1, 2])
        assert obs.shape == (2, *envs.single_observation_space.shape)
        for _ in range(5):
            obs, rew, term, trunc, _ = envs.step(np.zeros((2, *envs.single_action_space.shape), np.float32))
        assert rew.shape == (2,) and np.all(np.isfinite(obs))
    finally:
        envs.close()


@pytest.mark.parametrize("env_id", IDS)
def test_sb3_subproc_vec_env(env_id):
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = make_vec_env(
        env_id, n_envs=2, seed=0, vec_env_cls=SubprocVecEnv, vec_env_kwargs={"start_method": "fork"}
    )
    try:
        obs = venv.reset()
        assert obs.shape == (2, *venv.observation_space.shape)
        for _ in range(5):
            obs, rew, done, _ = venv.step(np.zeros((2, *venv.action_space.shape), np.float32))
        assert rew.shape == (2,) and np.all(np.isfinite(obs))
    finally:
        venv.close()
