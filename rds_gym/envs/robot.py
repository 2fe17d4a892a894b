"""A 7-DoF arm in a :class:`~rds_gym.envs.sim.Sim`: loading, inverse kinematics, joint limits, state.

Two arms from ``pybullet_data`` are known (:data:`ROBOTS`): the Franka Panda (``franka_panda/panda.urdf``,
default) and the KUKA LBR iiwa (``kuka_iiwa/model.urdf``). Adding an arm is one :class:`ArmModel` entry
in :data:`ROBOTS`: everything the environments need to know about the arm itself. What a task needs
of an arm (where it stands for drawing, its default joint-reshaping start and goal) is the task's:
``LasaDrawTask.BASE_POSITIONS``, ``JointReshapeTask.START_GOAL_DEG``.

The arm is driven by joint position control (``POSITION_CONTROL`` motors with the URDF's effort
limits); Cartesian targets go through one call of PyBullet's damped-least-squares IK per control step
with the end-effector orientation held fixed.

Joint limits are respected by clipping every joint target into ``[lower, upper]``. PyBullet's IK takes
limits only in its null-space mode, which ignores the joint damping and converges slowly (3 iterations
close about 40 % of a 1 cm step, so the arm would lag by about one step), and with fixed rest poses
keeps a 2 mm bias and loses most of the Panda's workspace with the gripper down. The plain solver with
a small joint damping converges in 3 iterations (0.04 mm left of a 1 cm step) and the clip keeps its
result admissible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rds_gym import validation
from rds_gym.envs.sim import Sim, bullet


@dataclass(frozen=True)
class ArmModel:
    """What the code needs to know about one arm's URDF.

    Attributes
    ----------
    name : key in :data:`ROBOTS`.
    urdf : path relative to ``pybullet_data``.
    ee_link : link index of the end-effector frame used for IK and state.
    arm_joints : indices of the 7 arm joints.
    rest : a comfortable configuration (rad) that IK starts from at reset.
    ee_euler : fixed end-effector orientation (roll, pitch, yaw) in the world frame; both defaults point
        the tool straight down (-z).
    finger_joints, finger_position, finger_force : gripper joints held at a fixed opening (Panda).
    """

    name: str
    urdf: str
    ee_link: int
    arm_joints: tuple[int, ...]
    rest: tuple[float, ...]
    ee_euler: tuple[float, float, float]
    finger_joints: tuple[int, ...] = ()
    finger_position: float = 0.0
    finger_force: float = 20.0


PANDA = ArmModel(
    name="panda",
    urdf="franka_panda/panda.urdf",
    ee_link=11,  # panda_grasptarget: the point between the fingertips
    arm_joints=(0, 1, 2, 3, 4, 5, 6),
    rest=(0.0, 0.41, 0.0, -1.85, 0.0, 2.26, 0.79),
    ee_euler=(np.pi, 0.0, 0.0),
    finger_joints=(9, 10),
    finger_position=0.02,
)

KUKA_IIWA = ArmModel(
    name="kuka_iiwa",
    urdf="kuka_iiwa/model.urdf",
    ee_link=6,  # lbr_iiwa_link_7: the flange
    arm_joints=(0, 1, 2, 3, 4, 5, 6),
    rest=(0.0, 0.6, 0.0, -1.6, 0.0, 0.95, 0.0),
    ee_euler=(0.0, np.pi, 0.0),
)

ROBOTS: dict[str, ArmModel] = {m.name: m for m in (PANDA, KUKA_IIWA)}
"""Known arms by name (``"panda"``, ``"kuka_iiwa"``): the one place to add an arm."""
ARMS = ROBOTS
"""Former name of :data:`ROBOTS`."""

IK_DAMPING = 0.01
"""Joint damping of PyBullet's DLS IK: converges in 3 iterations, still damped near singularities."""
IK_ITERATIONS = 3
"""IK iterations per control step (the target moves at most a few cm between steps)."""
POSITION_GAIN = 0.4
"""``positionGain`` of the joint position motors: on every LASA demonstration the end effector stays
within 0.11 mm (of data) of the set-point's path; higher gains ring after velocity jumps."""


@dataclass(frozen=True, eq=False)
class JointLimits:
    """An arm's joint limits as its URDF states them, read without a simulation (:func:`joint_limits`):
    what a task needs of an arm before one is loaded (the ``dof``, ``lower`` and ``upper`` of
    :class:`Arm`, equal to what PyBullet reads from the same file)."""

    lower: np.ndarray
    upper: np.ndarray

    @property
    def dof(self) -> int:
        """Number of arm joints."""
        return int(self.lower.size)


def joint_limits(robot: str | ArmModel) -> JointLimits:
    """The limits (rad) of the arm joints of ``robot`` read from its URDF in ``pybullet_data``, without
    importing PyBullet. Joints are numbered as PyBullet numbers them, depth first from the root link in
    the file's order (a serial arm's first joints are its chain), so ``arm_joints`` index them; a
    joint without ``<limit lower= upper=>`` raises ``ValueError``."""
    import xml.etree.ElementTree as ET
    from pathlib import Path

    import pybullet_data  # type: ignore[import-untyped]

    model = arm_model(robot)
    root = ET.parse(Path(pybullet_data.getDataPath()) / model.urdf).getroot()

    def link(joint: ET.Element, end: str) -> str:
        return str(joint.find(end).get("link"))  # type: ignore[union-attr]

    joints = root.findall("joint")
    children: dict[str, list[ET.Element]] = {}
    for j in joints:
        children.setdefault(link(j, "parent"), []).append(j)
    (base,) = {str(x.get("name")) for x in root.findall("link")} - {link(j, "child") for j in joints}
    ordered: list[ET.Element] = []
    stack = children.get(base, [])[::-1]
    while stack:
        ordered.append(stack.pop())
        stack.extend(children.get(link(ordered[-1], "child"), [])[::-1])
    bounds = []
    for i in model.arm_joints:
        lim = ordered[i].find("limit")
        if lim is None or lim.get("lower") is None or lim.get("upper") is None:
            raise ValueError(f"{model.urdf}: joint {ordered[i].get('name')!r} has no <limit lower= upper=>")
        bounds.append((float(str(lim.get("lower"))), float(str(lim.get("upper")))))
    lower, upper = np.array(bounds).T
    return JointLimits(lower.copy(), upper.copy())


def arm_model(robot: str | ArmModel) -> ArmModel:
    """Look an arm up by name in :data:`ROBOTS`; unknown names raise ``ValueError`` listing the known ones."""
    if isinstance(robot, ArmModel):
        return robot
    return ROBOTS[validation.choice("robot", robot, tuple(ROBOTS))]


class Arm:
    """One fixed-base 7-DoF arm under joint position control.

    Parameters
    ----------
    sim : the simulation to load the arm into.
    robot : an :class:`ArmModel` or its name in :data:`ROBOTS`.
    base_position : world position of the base.

    Every PyBullet call goes through ``sim`` (whose bound functions are cached there): once the
    simulation is closed, the arm raises instead of reaching a later client that got the same id.
    """

    def __init__(
        self, sim: Sim, robot: str | ArmModel = "panda", base_position: Sequence[float] = (0, 0, 0)
    ) -> None:
        pybullet = bullet()
        self._position_control = pybullet.POSITION_CONTROL
        self.sim = sim
        self.model = arm_model(robot)
        m = self.model
        self.body = sim.load_urdf(m.urdf, base_position=base_position, fixed_base=True)
        infos = [sim.getJointInfo(self.body, j) for j in range(sim.getNumJoints(self.body))]
        movable = [i for i, info in enumerate(infos) if info[2] != pybullet.JOINT_FIXED]
        self.n_dofs = len(movable)
        """Number of movable joints of the URDF (the length of PyBullet's IK result)."""
        self.joints = list(m.arm_joints)
        self._ik_index = np.array([movable.index(j) for j in self.joints])
        self.lower = np.array([infos[j][8] for j in self.joints])
        self.upper = np.array([infos[j][9] for j in self.joints])
        self._ik_limits: list[tuple[int, float, float]] = list(
            zip(self._ik_index.tolist(), self.lower.tolist(), self.upper.tolist(), strict=True)
        )
        """(index in the IK result, lower, upper) per arm joint, as plain numbers for the per-step clip."""
        self.max_velocity = np.array([infos[j][11] for j in self.joints])
        self.forces = [float(infos[j][10]) for j in self.joints]
        self.rest = np.clip(np.asarray(m.rest, dtype=float), self.lower, self.upper)
        self.orientation = tuple(pybullet.getQuaternionFromEuler(m.ee_euler))
        self._fingers = list(m.finger_joints)
        self._damping = [IK_DAMPING] * self.n_dofs
        self._kp = [POSITION_GAIN] * len(self.joints)
        # No default velocity motors: every joint is driven by the position motors set in reset().
        sim.setJointMotorControlArray(
            self.body, self.joints, pybullet.VELOCITY_CONTROL, forces=[0.0] * len(self.joints)
        )
        self.reset(self.rest)

    @property
    def dof(self) -> int:
        """Number of arm joints (7)."""
        return len(self.joints)

    # -- state -------------------------------------------------------------------------------------
    def reset(self, q: np.ndarray) -> None:
        """Put the arm exactly at ``q`` (clipped to the limits) at rest, and hold it there.

        Positions and velocities are overwritten (``resetJointState``), the motors target ``q``; the
        fingers are set to their fixed opening. Nothing of the previous motion survives.
        """
        q = np.clip(np.asarray(q, dtype=float), self.lower, self.upper)
        for j, v in zip(self.joints, q, strict=True):
            self.sim.resetJointState(self.body, j, float(v), 0.0)
        for j in self._fingers:
            self.sim.resetJointState(self.body, j, self.model.finger_position, 0.0)
        if self._fingers:
            self.sim.setJointMotorControlArray(
                self.body,
                self._fingers,
                self._position_control,
                targetPositions=[self.model.finger_position] * len(self._fingers),
                forces=[self.model.finger_force] * len(self._fingers),
            )
        self.command(q, np.zeros_like(q))

    def joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Arm joint positions (rad) and velocities (rad/s), fresh arrays."""
        states = self.sim.getJointStates(self.body, self.joints)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def ee_state(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """World position (m) and linear velocity (m/s) of the end-effector frame."""
        s = self.sim.getLinkState(
            self.body, self.model.ee_link, computeLinkVelocity=1, computeForwardKinematics=1
        )
        return s[4], s[6]

    def ee_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """World position (m) and orientation quaternion (x, y, z, w) of the end-effector frame."""
        s = self.sim.getLinkState(self.body, self.model.ee_link, computeForwardKinematics=1)
        return np.array(s[4]), np.array(s[5])

    # -- kinematics --------------------------------------------------------------------------------
    def ik(self, position: npt.ArrayLike, iterations: int = IK_ITERATIONS) -> np.ndarray:
        """Joint targets that put the end effector at ``position`` (world, m) with the fixed orientation.

        One IK call, started from the arm's current configuration; the result is clipped into the joint
        limits. A target out of reach gives the configuration that comes closest; if the solver returns
        anything non-finite the current configuration is returned.
        """
        sol = self.sim.calculateInverseKinematics(
            self.body,
            self.model.ee_link,
            position,
            self.orientation,
            jointDamping=self._damping,
            maxNumIterations=iterations,
        )
        if not math.isfinite(sum(sol)):  # a NaN or inf anywhere makes the sum non-finite
            return self.joint_state()[0]
        return np.array(self._clip_ik(sol))

    def ik_targets(self, position: Sequence[float]) -> list[float]:
        """:meth:`ik` as plain floats (the same numbers): the per-step path of Cartesian control."""
        sol = self.sim.calculateInverseKinematics(
            self.body,
            self.model.ee_link,
            position,
            self.orientation,
            jointDamping=self._damping,
            maxNumIterations=IK_ITERATIONS,
        )
        if not math.isfinite(sum(sol)):
            return self.joint_state()[0].tolist()
        return self._clip_ik(sol)

    def _clip_ik(self, sol: Sequence[float]) -> list[float]:
        """The arm joints' entries of an IK solution, clipped into the joint limits.

        ``min(max(v, lo), hi)`` written as comparisons: the same values, without two builtin calls a joint.
        """
        out = []
        for i, lo, hi in self._ik_limits:
            v = sol[i]
            v = lo if lo > v else v
            out.append(hi if hi < v else v)
        return out

    def solve_ik(
        self,
        position: npt.ArrayLike,
        start: np.ndarray | None = None,
        max_rounds: int = 100,
        tol: float = 1e-7,
    ) -> np.ndarray:
        """A configuration reaching ``position`` as closely as the arm can, found deterministically.

        The arm is put at ``start`` (default :attr:`rest`) and IK is repeated, moving the arm to each
        result, until the end effector is within ``tol`` metres or stops improving. The arm is left at
        the returned configuration (call :meth:`reset` with it to hold it there).
        """
        q = self.rest if start is None else np.asarray(start, dtype=float)
        target = np.asarray(position, dtype=float)
        self.reset(q)
        best_q, best_err = np.array(q, dtype=float), np.inf
        for _ in range(max_rounds):
            q = self.ik(target, iterations=10)
            self._set_positions(q)
            err = float(np.linalg.norm(np.asarray(self.ee_pose()[0]) - target))
            if err < best_err - 1e-12:
                best_q, best_err = q, err
            else:
                break
            if err < tol:
                break
        self._set_positions(best_q)
        return best_q

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """End-effector world positions ``(N, 3)`` of the configurations ``q`` ``(N, 7)``.

        Moves the arm through the configurations and puts back the exact joint positions and
        velocities it had; the motors are not touched, so the simulation continues as before.
        """
        q = np.atleast_2d(np.asarray(q, dtype=float))
        q0, qd0 = self.joint_state()
        out = np.empty((len(q), 3))
        for i, qi in enumerate(q):
            self._set_positions(qi)
            out[i] = self.ee_pose()[0]
        for j, v, w in zip(self.joints, q0, qd0, strict=True):
            self.sim.resetJointState(self.body, j, float(v), float(w))
        return out

    def _set_positions(self, q: np.ndarray) -> None:
        for j, v in zip(self.joints, q, strict=True):
            self.sim.resetJointState(self.body, j, float(v), 0.0)

    # -- control -----------------------------------------------------------------------------------
    def command(self, q_target: npt.ArrayLike, qd_target: npt.ArrayLike | None = None) -> None:
        """Joint position targets (clipped to the limits by the caller) and optional velocity feed-forward."""
        if qd_target is None:
            self.sim.setJointMotorControlArray(
                self.body,
                self.joints,
                self._position_control,
                targetPositions=q_target,
                forces=self.forces,
                positionGains=self._kp,
            )
        else:
            self.sim.setJointMotorControlArray(
                self.body,
                self.joints,
                self._position_control,
                targetPositions=q_target,
                targetVelocities=qd_target,
                forces=self.forces,
                positionGains=self._kp,
            )
