"""The env core's parts on their own: task frame, velocity controller, perturbations, robot registry."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rds_gym.envs import robot
from rds_gym.envs.controllers import LEAD_STEPS, Perturbation, VelocityController, parse_perturbation
from rds_gym.envs.frame import TaskFrame

finite = st.floats(-100.0, 100.0, allow_nan=False)


def rotated_frame(angle: float) -> TaskFrame:
    """A plane tilted by ``angle`` about world x, its axes (1, 0, 0) and (0, cos, sin)."""
    c, s = np.cos(angle), np.sin(angle)
    return TaskFrame(origin=(0.3, -0.1, 0.2), x_axis=(1.0, 0.0, 0.0), y_axis=(0.0, c, s), scale=0.004)


@settings(max_examples=60, deadline=None)
@given(x=finite, y=finite, angle=st.floats(-3.0, 3.0))
def test_frame_maps_like_its_rotation_matrix(x, y, angle):
    frame = rotated_frame(angle)
    c, s = np.cos(angle), np.sin(angle)
    world = np.array([0.3, -0.1, 0.2]) + 0.004 * (x * np.array([1.0, 0, 0]) + y * np.array([0, c, s]))
    np.testing.assert_allclose(frame.to_world([x, y]), world, atol=1e-12)
    np.testing.assert_allclose(frame.point_to_world(x, y), world, atol=1e-12)
    np.testing.assert_allclose(frame.to_task(world), [x, y], atol=1e-9)
    # a velocity maps without the origin; out-of-plane parts are dropped
    normal = frame.normal
    np.testing.assert_allclose(frame.vel_to_task(world - frame.origin + 0.7 * normal), [x, y], atol=1e-9)
    p, v = frame.state_to_task(world + 0.01 * normal, 0.004 * np.array([0, c, s]))
    np.testing.assert_allclose(p, [x, y], atol=1e-9)
    np.testing.assert_allclose(v, [0.0, 1.0], atol=1e-12)


def test_frame_array_and_float_paths_agree_exactly():
    frame, rng = TaskFrame(), np.random.default_rng(0)
    pts = rng.uniform(-60, 60, (50, 2))
    world = frame.to_world(pts)
    assert world.shape == (50, 3)
    for p, w in zip(pts, world, strict=True):
        assert frame.point_to_world(*p.tolist()) == tuple(w.tolist())
        assert frame.state_to_task(w.tolist(), (0.0, 0.0, 0.0))[0].tolist() == frame.to_task(w).tolist()


def test_frame_rejects_bad_axes_and_scale():
    with pytest.raises(ValueError, match="orthonormal"):
        TaskFrame(x_axis=(1.0, 0.0, 0.0), y_axis=(1.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="scale"):
        TaskFrame(scale=0.0)
    with pytest.raises(ValueError, match="origin"):
        TaskFrame(origin=(0.0, 0.0))


class StuckArm:
    """An arm that never moves: records joint commands, stays at ``q``."""

    def __init__(self, q: np.ndarray) -> None:
        self.q, self.commands = q, []

    def joint_state(self):
        return self.q.copy(), np.zeros_like(self.q)

    def command(self, q) -> None:
        self.commands.append(list(q))


class Direct(VelocityController):
    """Joint-like control of the stuck arm: the set-point goes to the arm as it is."""

    def _place(self, start):
        self.arm.q = np.array(start, dtype=float)

    def _send(self, setpoint):
        self.arm.command(setpoint)

    def state(self):
        self._x, v = self.arm.joint_state()
        return self._x, v


def controller(perturbation=None, bounds=((-1.0, 1.0), (-1.0, 1.0))) -> Direct:
    c = Direct(
        StuckArm(np.zeros(2)), np.array(bounds), max_speed=2.0, control_dt=0.1, perturbation=perturbation
    )
    c.reset(np.array([0.0, 0.5]))
    return c


def test_set_point_integrates_velocity_then_clamps_and_stays_within_the_lead():
    c = controller()
    c.act([0.25, -0.5], 0.0)
    assert c.arm.commands[-1] == pytest.approx([0.05, 0.4])  # 0.25 * 2 * 0.1, 0.5 - 0.1
    lead = LEAD_STEPS * 2.0 * 0.1
    for k in range(30):  # the arm is stuck: the set-point may lead it by four full-speed steps only
        c.act([1.0, 1.0], 0.1 * (k + 1))
    x, y = c.arm.commands[-1]
    assert x == pytest.approx(lead) and y == pytest.approx(1.0)  # y: the bound (0.5 + lead > 1)
    c.act([-1.0, -1.0], 4.0)
    assert c.arm.commands[-1] == pytest.approx([lead - 0.2, 0.8])


def test_push_adds_its_velocity_during_its_interval_only():
    push = {"kind": "push", "start": 0.2, "duration": 0.2, "velocity": (1.0, 0.0)}
    c = controller(push)
    targets = []
    for k in range(6):
        c.act([0.0, 0.0], 0.1 * k)
        targets.append(c.arm.commands[-1][0])
    np.testing.assert_allclose(np.diff([0.0, *targets]), [0, 0, 0.1, 0.1, 0, 0], atol=1e-12)
    # the lead grows by the push speed, so a push is not cut short by the anti-windup
    assert c._lead == pytest.approx([LEAD_STEPS * 3.0 * 0.1, LEAD_STEPS * 2.0 * 0.1])


def test_hold_freezes_the_joints_once_then_restarts_from_the_arm():
    c = controller({"kind": "hold", "start": 0.1, "duration": 0.2})
    c.act([1.0, 0.0], 0.0)
    assert c.arm.commands[-1] == pytest.approx([0.2, 0.5])
    c.arm.q = np.array([0.1, 0.5])  # the arm moved a little
    c.state()
    for t in (0.1, 0.2):
        c.act([1.0, 1.0], t)
    assert c.arm.commands[-2:] == [[0.2, 0.5], [0.1, 0.5]]  # one hold command, at the joints
    c.act([0.0, 0.0], 0.3)  # released: the set-point starts from where the arm is
    assert c.arm.commands[-1] == pytest.approx([0.1, 0.5])


def test_perturbation_boundaries():
    p = parse_perturbation({"kind": "hold", "start": 0.5, "duration": 0.25}, 2)
    assert isinstance(p, Perturbation)
    # steps at k * 0.025 s: a summed-up time a hair below the start still counts
    assert [p.active(t) for t in (0.4999999999, 0.5, 0.725, 0.75 - 1e-12, 0.75)] == [
        True,
        True,
        True,
        False,
        False,
    ]
    assert parse_perturbation(p, 2) == p and parse_perturbation(None, 2) is None
    with pytest.raises(ValueError, match="shape"):
        parse_perturbation(Perturbation("push", 0.0, 1.0, np.zeros(3)), 2)


def test_every_registered_robot_is_complete_and_loads():
    from rds_gym.envs.sim import Sim
    from rds_gym.envs.tasks.joint_reshape import JointReshapeTask
    from rds_gym.envs.tasks.lasa_draw import LasaDrawTask

    assert set(robot.ROBOTS) == {"panda", "kuka_iiwa"} and robot.ARMS is robot.ROBOTS
    for name, model in robot.ROBOTS.items():
        assert model.name == name and len(model.arm_joints) == 7
        # what the tasks need of every arm is in the tasks, not in the ArmModel
        start_deg, goal_deg = JointReshapeTask.START_GOAL_DEG[name]
        assert len(start_deg) == len(goal_deg) == 7 and len(LasaDrawTask.BASE_POSITIONS[name]) == 3
        sim = Sim()
        try:
            assert {"loadURDF", "getJointState", "close", "step"} <= set(dir(sim))  # pybullet's, bound
            arm = robot.Arm(sim, model)
            start = np.deg2rad(start_deg)
            assert np.all((arm.lower < start) & (start < arm.upper))
        finally:
            sim.close()
    with pytest.raises(ValueError, match="panda"):
        robot.arm_model("ur5")


def test_a_new_arm_without_task_data_gets_a_clear_error():
    from rds_gym.envs.tasks.joint_reshape import default_start_goal
    from rds_gym.envs.tasks.lasa_draw import LasaDrawTask

    new_arm = dataclasses.replace(robot.PANDA, name="panda_copy")
    with pytest.raises(ValueError, match="START_GOAL_DEG"):
        default_start_goal(new_arm)
    with pytest.raises(ValueError, match="BASE_POSITIONS"):
        LasaDrawTask("Sshape").base_position(new_arm)


def test_every_task_declares_its_perturbation_scales():
    import gymnasium as gym

    from rds_gym.envs import ENV_IDS, perturbations

    for env_id in ENV_IDS:
        table = perturbations(env_id)
        assert set(table) == {"noise", "push", "hold"}
        table["noise"]["start_noise"] = -1.0  # a copy: the task's table is untouched
        assert perturbations(env_id)["noise"]["start_noise"] > 0
        env = gym.make(env_id)
        dim = env.action_space.shape[0]
        env.close()
        push = perturbations(env_id)["push"]["perturbation"]["velocity"]
        assert len(push) == dim
    # the scales follow the task's units: millimetres for drawing, radians for the joints
    assert perturbations("rds_gym/LasaDraw-v0")["noise"]["start_noise"] == 3.0
    assert perturbations("rds_gym/JointReshape-v0")["noise"]["start_noise"] == 0.05
    with pytest.raises(ValueError, match="LasaDraw"):
        perturbations("CartPole-v1")


@pytest.mark.parametrize("dim", [2, 3, 7])
def test_the_per_step_tetragon_area_agrees_with_segment_areas(dim):
    from rds_gym import metrics

    rng = np.random.default_rng(dim)
    for scale in (1e-3, 1.0, 50.0):
        pts = rng.normal(0.0, scale, size=(200, 4, dim))
        pts[:20, 1] = pts[:20, 0] + 1e-9 * scale * rng.normal(size=(20, dim))  # near-degenerate steps
        path, ref = pts[:, [0, 1]], pts[:, [3, 2]]
        expected = np.array([metrics.segment_areas(p, r)[0] for p, r in zip(path, ref, strict=True)])
        got = np.array([metrics.tetragon_area(*(q.tolist() for q in t)) for t in pts])
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-15 * scale**2)
        # the written-out 2-D and 7-D forms are the general loop's operations in its order: same bits
        tri = metrics._triangle_area
        loop = np.array([tri(a, b, c) + tri(a, c, d) for a, b, c, d in pts.tolist()])
        np.testing.assert_array_equal(got, loop)
