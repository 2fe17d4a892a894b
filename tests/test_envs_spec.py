"""The TaskSpec: complete, consistent with what the environment does, read-only, enough for an agent."""

from __future__ import annotations

import dataclasses
import warnings

import gymnasium as gym
import numpy as np
import pytest

from rds_gym.data import lasa
from rds_gym.data.demonstration import Demonstration
from rds_gym.envs import TaskSpec, task_spec
from rds_gym.envs.frame import TaskFrame
from rds_gym.envs.tasks import aligned_reference
from rds_gym.envs.tasks.joint_reshape import GOAL_TOLERANCE, JointReshapeTask

LASA = "rds_gym/LasaDraw-v0"
JOINT = "rds_gym/JointReshape-v0"


@pytest.fixture(scope="module")
def angle():
    env = gym.make(LASA, shape="Angle", demos=[0, 2, 4], n_points=100, start_noise=0.5)
    yield env
    env.close()


@pytest.fixture(scope="module")
def joint():
    env = gym.make(JOINT)
    yield env
    env.close()


def test_lasa_spec_describes_the_environment(angle):
    spec = task_spec(angle)
    assert spec is angle.unwrapped.task_spec and isinstance(spec, TaskSpec)
    assert (spec.env_id, spec.task, spec.robot, spec.shape) == (LASA, "lasa_draw", "panda", "Angle")
    assert (spec.dim, spec.units, spec.phase_index) == (2, "mm", 4)
    assert (spec.control_dt, spec.max_speed, spec.max_steps, spec.start_noise) == (0.025, 100.0, 700, 0.5)
    assert spec.goal_tolerance == 1.0 and spec.horizon == pytest.approx(17.5)
    np.testing.assert_array_equal(spec.goal, [0.0, 0.0])
    data = lasa.load("Angle").demos
    assert len(spec.demonstrations) == 7 and spec.train_indices == (0, 2, 4)
    for d, ref, start, original in zip(spec.demonstrations, spec.references, spec.starts, data, strict=True):
        np.testing.assert_array_equal(d.pos, original.subsample(100).pos)
        np.testing.assert_array_equal(ref.pos, d.pos)
        np.testing.assert_array_equal(start, d.pos[0])
    assert [d.n_samples for d in spec.train_demonstrations] == [100] * 3
    np.testing.assert_array_equal(spec.train_demonstrations[1].pos, spec.demonstrations[2].pos)
    np.testing.assert_array_equal(spec.position_bounds, [[-60, 60], [-60, 60]])
    assert isinstance(spec.frame, TaskFrame) and spec.ds_gain is None
    # the low and high of the observation space are the bounds the spec gives
    space = angle.observation_space
    np.testing.assert_array_equal(space.low[spec.position_slice], spec.position_bounds[:, 0])
    np.testing.assert_array_equal(space.high[spec.velocity_slice], [3 * spec.max_speed] * 2)


def test_joint_spec_describes_the_environment(joint):
    spec = task_spec(joint)
    u = joint.unwrapped
    assert (spec.env_id, spec.task, spec.shape, spec.frame, spec.units) == (
        JOINT,
        "joint_reshape",
        None,
        None,
        "rad",
    )
    assert (spec.dim, spec.max_steps, spec.max_speed, spec.ds_gain) == (7, 300, 2.0, 3.0)
    assert len(spec.demonstrations) == len(spec.references) == 7 and spec.train_indices == (0, 1, 2)
    line, ref = spec.demonstrations[0], spec.references[0]
    np.testing.assert_allclose(line.pos[0], spec.starts[0], atol=1e-15)
    assert ref.duration == pytest.approx(3.5)
    np.testing.assert_array_equal(spec.starts[6], u.start)
    np.testing.assert_allclose(ref.pos[0], spec.starts[0], atol=1e-15)
    np.testing.assert_array_equal(spec.position_bounds, np.stack([u.robot.lower, u.robot.upper], axis=1))
    np.testing.assert_array_equal(
        spec.goal, np.deg2rad(JointReshapeTask.START_GOAL_DEG[u.robot.model.name][1])
    )
    assert spec.goal_tolerance == GOAL_TOLERANCE == 0.27
    # the original motion the spec names (xdot = ds_gain (goal - x)) is the reference after the hand-over
    tail = ref.t > 1.0 + 0.5 / spec.ds_gain
    np.testing.assert_allclose(ref.vel[tail], spec.ds_gain * (spec.goal - ref.pos[tail]), rtol=1e-12)


def test_the_old_attributes_are_shortcuts_to_the_spec(angle, joint):
    for env in (angle, joint):
        u, spec = env.unwrapped, task_spec(env)
        assert u.control_dt == spec.control_dt and u.max_speed == spec.max_speed
        assert u.max_steps == spec.max_steps and u.frame is spec.frame
        np.testing.assert_array_equal(u.goal, spec.goal)
        assert [d.pos.tolist() for d in u.demonstrations] == [
            d.pos.tolist() for d in spec.train_demonstrations
        ]
    assert joint.unwrapped.gain == task_spec(joint).ds_gain


def test_the_spec_is_read_only(angle):
    spec = task_spec(angle)
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.max_speed = 1.0  # type: ignore[misc]
    for arr in (
        spec.goal,
        spec.starts,
        spec.position_bounds,
        spec.demonstrations[0].pos,
        spec.references[3].t,
    ):
        with pytest.raises(ValueError, match="read-only"):
            arr[0] = 1.0
    # the environment's own copies stay writable for it and equal to what the spec says
    obs, info = angle.reset(seed=0, options={"demo": 3})
    np.testing.assert_allclose(obs[:2], spec.starts[3], atol=0.5 + 0.05)


@pytest.mark.parametrize("demo", [0, 3, 6])
def test_reset_option_demo_starts_where_the_spec_says(angle, demo):
    spec = task_spec(angle)
    quiet = gym.make(LASA, shape="Angle", n_points=100)
    try:
        obs, info = quiet.reset(seed=1, options={"demo": demo})
        assert info["demo"] == demo
        np.testing.assert_allclose(spec.position(obs), spec.starts[demo], atol=0.05)  # mm
        assert spec.phase(obs) == 0.0 and np.all(spec.velocity(obs) == 0.0)
        np.testing.assert_array_equal(quiet.unwrapped.reference.pos, spec.references[demo].pos)
    finally:
        quiet.close()


def test_task_spec_refuses_other_objects():
    cartpole = gym.make("CartPole-v1")
    try:
        for thing in (cartpole, cartpole.unwrapped, 3, None):
            with pytest.raises(ValueError, match="rds_gym/LasaDraw-v0"):
                task_spec(thing)
    finally:
        cartpole.close()


def test_spec_action_converts_velocities():
    spec = task_spec_of(JOINT)
    a = spec.action(np.array([1.0, -1.0, 5.0, -5.0, 0.0, 2.0, -2.0]))
    assert a.dtype == np.float32
    np.testing.assert_array_equal(a, [0.5, -0.5, 1.0, -1.0, 0.0, 1.0, -1.0])


def task_spec_of(env_id: str, **kwargs) -> TaskSpec:
    env = gym.make(env_id, **kwargs)
    try:
        return task_spec(env)
    finally:
        env.close()


@pytest.mark.parametrize("env_id", [LASA, JOINT])
@pytest.mark.parametrize("policy", ["linear_ds", "tracking"])
def test_an_agent_that_reads_only_the_spec_succeeds(env_id, policy):
    """Agents built from the spec alone reach the goal, and the environment reports the success.

    ``linear_ds``: the globally stable ``xdot = -3 (x - goal)`` (it converges to the goal whatever the
    start); ``tracking``: the episode's reference velocity fed forward plus ``-3 (x - r)`` feedback.
    """
    env = gym.make(env_id, start_noise=0.01, **({"shape": "WShape"} if env_id == LASA else {}))
    try:
        spec = task_spec(env)
        obs, info = env.reset(seed=2)
        ref = aligned_reference(spec.references[info["demo"]], spec.control_dt, spec.max_steps)
        feed = np.diff(ref, axis=0) / spec.control_dt
        for k in range(spec.max_steps):
            x = spec.position(obs)
            if policy == "linear_ds":
                v = -3.0 * (x - spec.goal)
            else:
                v = feed[k] - 3.0 * (x - ref[k + 1])
            obs, reward, terminated, truncated, info = env.step(spec.action(v))
            if terminated or truncated:
                break
    finally:
        env.close()
    assert terminated and info["is_success"] and info["distance_to_goal"] <= spec.goal_tolerance
    assert np.linalg.norm(spec.position(obs) - spec.goal) <= spec.goal_tolerance + 1e-3


def test_demonstrations_in_the_spec_are_demonstrations():
    spec = task_spec_of(LASA, shape="Sine")
    assert all(isinstance(d, Demonstration) and d.dim == spec.dim for d in spec.demonstrations)
    assert all(np.linalg.norm(d.pos[-1] - spec.goal) < 1.0 for d in spec.demonstrations)  # LASA ends at 0


@pytest.mark.parametrize("env_id", ["rds_gym/LasaDraw-v0", "rds_gym/JointReshape-v0"])
def test_reference_offsets_add_the_aligned_reference_ahead_relative_to_the_position(env_id):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    offsets = (0, 5, 10, 20)
    env = gym.make(env_id, reference_offsets=offsets)
    plain = gym.make(env_id)
    try:
        spec = task_spec(env)
        d = spec.dim
        assert env.observation_space.shape == (2 * d + 1 + len(offsets) * d,)
        assert spec.reference_offsets == offsets and spec.phase_index == 2 * d
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
            sb3_check_env(env)
        obs, info = env.reset(seed=1)
        obs_plain, _ = plain.reset(seed=1)
        np.testing.assert_array_equal(obs[: 2 * d + 1], obs_plain)  # the plain observation comes first
        ref = aligned_reference(spec.references[info["demo"]], spec.control_dt, spec.max_steps + 20)
        rng = np.random.default_rng(0)
        for k in range(1, 40):
            a = rng.uniform(-1, 1, d).astype(np.float32)
            obs, *_ = env.step(a)
            obs_plain, *_ = plain.step(a)
            np.testing.assert_array_equal(obs[: 2 * d + 1], obs_plain)
            x = spec.position(obs)
            expected = np.stack([ref[k + o] for o in offsets]) - x
            np.testing.assert_allclose(spec.reference_points(obs), expected, atol=1e-4)
    finally:
        env.close()
        plain.close()


@pytest.mark.parametrize(
    "offsets, error", [((1, 1), ValueError), ((-1,), ValueError), ((2000,), ValueError), ("5", TypeError)]
)
def test_bad_reference_offsets_raise(offsets, error):
    with pytest.raises(error, match="reference_offsets"):
        gym.make("rds_gym/LasaDraw-v0", reference_offsets=offsets)


# -- the spec from the id and the arguments, without PyBullet ---------------------------------------
def assert_same_spec(a: TaskSpec, b: TaskSpec) -> None:
    """Field by field: arrays equal bit for bit, demonstrations and references too."""
    for f in dataclasses.fields(TaskSpec):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name in ("demonstrations", "references"):
            assert len(x) == len(y), f.name
            for d, e in zip(x, y, strict=True):
                for arr in ("pos", "vel", "t"):
                    np.testing.assert_array_equal(getattr(d, arr), getattr(e, arr), err_msg=f.name)
        elif isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
            assert x.dtype == y.dtype and not x.flags.writeable, f.name
        else:
            assert x == y, f.name


STATIC_CASES = [
    (LASA, {}),
    (LASA, {"shape": "Sshape", "demos": [0, 1, 2], "reference_offsets": [0, 5, 10, 20]}),
    (LASA, {"shape": "Angle", "demo": 4, "n_points": 100, "start_noise": 0.5, "max_speed": 80.0}),
    (LASA, {"shape": "Snake", "robot": "kuka_iiwa", "max_steps": 300, "reference_source": "scored"}),
    (LASA, {"shape": "GShape", "perturbation": {"kind": "hold", "start": 1.0, "duration": 1.0}}),
    (JOINT, {}),
    (JOINT, {"robot": "kuka_iiwa", "reference_offsets": [0, 5], "goal_tolerance": 0.1}),
    (JOINT, {"start_noise": 0.05, "control_dt": 0.05, "max_steps": 150, "gain": 2.0}),
]


@pytest.mark.parametrize(("env_id", "kwargs"), STATIC_CASES)
def test_the_spec_from_the_id_is_the_made_environments(env_id, kwargs):
    assert_same_spec(task_spec(env_id, **kwargs), task_spec_of(env_id, **kwargs))


def test_the_spec_from_an_id_does_not_even_import_pybullet():
    import subprocess
    import sys

    code = (
        "import sys; from rds_gym.envs import ENV_IDS, task_spec; "
        "specs = [task_spec(i) for i in ENV_IDS]; "
        "specs.append(task_spec('rds_gym/JointReshape-v0', robot='kuka_iiwa', reference_offsets=[0, 5])); "
        "specs[0].observation_space(); "
        "assert 'pybullet' not in sys.modules, 'task_spec(env_id) imported pybullet'"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_every_registered_id_has_its_spec_without_pybullet(monkeypatch):
    import pybullet

    from rds_gym.envs import ENV_IDS

    def refuse(*args, **kwargs):
        raise AssertionError("task_spec(env_id) connected to PyBullet")

    monkeypatch.setattr(pybullet, "connect", refuse)
    for env_id in ENV_IDS:
        spec = task_spec(env_id, max_episode_steps=50)  # a make-only keyword: no effect on the spec
        assert spec.env_id == env_id
    monkeypatch.undo()
    for env_id in ENV_IDS:
        assert_same_spec(task_spec(env_id), task_spec_of(env_id))


@pytest.mark.parametrize(
    ("env_id", "kwargs", "error", "match"),
    [
        (LASA, {"shape": "NoSuchShape"}, ValueError, "shape"),
        (LASA, {"colour": "red"}, TypeError, "colour"),
        (LASA, {"max_speed": -1.0}, ValueError, "max_speed"),
        (LASA, {"demos": [0, 9]}, ValueError, "demos"),
        (LASA, {"reference_offsets": [5, 5]}, ValueError, "reference_offsets"),
        (LASA, {"robot": "ur5"}, ValueError, "robot"),
        (JOINT, {"shape": "Angle"}, TypeError, "shape"),
        (JOINT, {"start": [0.0] * 8, "goal": [0.1 * i for i in range(1, 9)]}, ValueError, "joint angles"),
        ("CartPole-v1", {}, ValueError, "rds_gym/LasaDraw-v0"),
    ],
)
def test_the_spec_from_the_id_checks_the_arguments_as_make_does(env_id, kwargs, error, match):
    with pytest.raises(error, match=match):
        task_spec(env_id, **kwargs)
    if env_id != "CartPole-v1":
        with pytest.raises(error, match=match):
            gym.make(env_id, **kwargs)


def test_keyword_arguments_need_an_id(angle):
    with pytest.raises(TypeError, match="environment id"):
        task_spec(angle, shape="Sshape")


def test_the_urdf_joint_limits_are_pybullets():
    from rds_gym.envs.robot import ROBOTS, Arm, joint_limits
    from rds_gym.envs.sim import Sim

    for name in ROBOTS:
        sim = Sim()
        try:
            arm = Arm(sim, name)
            limits = joint_limits(name)
            assert limits.dof == arm.dof
            np.testing.assert_array_equal(limits.lower, arm.lower)
            np.testing.assert_array_equal(limits.upper, arm.upper)
        finally:
            sim.close()


def test_is_lasa_names_the_lasa_ids():
    from rds_gym.envs import ENV_IDS, LASA_ENV_IDS, is_lasa

    assert LASA_ENV_IDS == (LASA,) and is_lasa(LASA)
    assert not any(is_lasa(x) for x in (JOINT, "CartPole-v1", "LasaDraw", None, 3))
    assert set(LASA_ENV_IDS) <= set(ENV_IDS)


# -- the observation layout: the task's one home for it ----------------------------------------------
@pytest.mark.parametrize(("env_id", "kwargs"), STATIC_CASES)
def test_the_spec_gives_the_environments_spaces_and_layout(env_id, kwargs):
    env = gym.make(env_id, **kwargs)
    try:
        spec = task_spec(env)
        layout = spec.observation_layout
        assert layout == env.unwrapped.task.layout  # the task's own, not a copy of its arithmetic
        assert spec.observation_space() == env.observation_space
        assert spec.action_space() == env.action_space
        assert (layout.position, layout.velocity, layout.phase) == (
            spec.position_slice, spec.velocity_slice, spec.phase_index,
        )  # fmt: skip
        assert layout.reference == spec.reference_slice and layout.size == env.observation_space.shape[0]
        static = task_spec(env_id, **kwargs)
        assert static.observation_space() == env.observation_space
    finally:
        env.close()


def test_the_layout_builds_the_environments_observation():
    from rds_gym.envs.tasks.observation import ObservationLayout

    env = gym.make(LASA, shape="Sshape", reference_offsets=[0, 3, 40])
    try:
        spec = task_spec(env)
        layout = spec.observation_layout
        obs, _ = env.reset(seed=0, options={"demo": 2})
        task = env.unwrapped.task
        ahead = aligned_reference(spec.references[task.guide], spec.control_dt, spec.max_steps + 40)
        for k in range(1, 4):
            obs, *_ = env.step(np.array([0.3, -0.2], dtype=np.float32))
            x, v = spec.position(obs), spec.velocity(obs)
            built = layout.values(x, v, float(spec.phase(obs)), ahead, k)
            space = env.observation_space
            np.testing.assert_allclose(np.clip(built, space.low, space.high), obs, atol=1e-3)
            for i, off in enumerate(spec.reference_offsets):
                np.testing.assert_allclose(obs[layout.reference_point(i)], ahead[k + off] - x, atol=1e-3)
        with pytest.raises(IndexError):
            layout.reference_point(3)
        assert ObservationLayout(7).size == 15 and ObservationLayout(2, (0, 5)).size == 9
    finally:
        env.close()
