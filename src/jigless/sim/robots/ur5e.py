"""A UR5e arm generated from its kinematic and inertial facts (standard DH), with MjSpec: :data:`UR5E`.

Links are capsules along the DH segments: the kinematics, joint limits, torque limits and masses are the
real robot's; the looks are not.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from jigless.sim.contacts import Bit, geom_class
from jigless.sim.robots.base import ArmNames, RobotModel, add_joint_pd

D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
"""DH d_i [m]."""
A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
"""DH a_i [m]."""
ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)
"""DH α_i [rad]."""
MASSES = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)
"""Link masses [kg]."""
TORQUE_LIMITS = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
"""Joint torque limits [N·m]."""
SPEED_LIMITS = (math.pi,) * 6
"""Joint speed limits [rad/s]: 180°/s on every joint (UR5e data sheet)."""
ACCEL_LIMITS = (15.0,) * 6
"""Joint acceleration limits of planned moves [rad/s²] (UR publishes none). At 15 rad/s² a stack4 trial's
peak joint torques stay below 60 % of the limits (measured: 52 % on the shoulder pan); tested below them."""
JERK_LIMITS = (300.0,) * 6
"""Joint jerk limits of planned moves [rad/s³]: full acceleration within 0.05 s."""
JOINT_NAMES = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
LINK_RADII = (0.06, 0.054, 0.045, 0.04, 0.04, 0.035)
"""Capsule radii of the links [m] (looks and arm collisions)."""
ARMATURE = (0.5, 0.5, 0.3, 0.1, 0.1, 0.1)
"""Reflected rotor inertia per joint [kg·m^2]."""
CELL_RANGES = (
    (0.5 * math.pi - 0.3, 1.5 * math.pi + 0.3),
    (-math.pi, 0.0),
    (0.0, math.pi),
    (-2 * math.pi, 2 * math.pi),
    (-2 * math.pi, 2 * math.pi),
    (-2 * math.pi, 2 * math.pi),
)
"""Joint ranges the cell allows [rad]: the base faces the table (+x), shoulder above, elbow up. The UR5e
itself allows ±2π on every joint; the narrower ranges keep IK on one branch."""
HOME_Q = (math.pi, -1.9, 1.9, -1.571, -1.571, 0.0)
"""A tool-down configuration above the table [rad]."""
KP = (4000.0, 4000.0, 3000.0, 500.0, 500.0, 300.0)
"""Joint position gains [N·m/rad]."""
KD = (150.0, 150.0, 100.0, 15.0, 15.0, 8.0)
"""Joint damping gains [N·m·s/rad]."""


def _rx(alpha: float) -> list[float]:
    return [math.cos(alpha / 2), math.sin(alpha / 2), 0.0, 0.0]


def add_ur5e(robot: RobotModel, spec: mujoco.MjSpec, parent: mujoco.MjsBody, prefix: str = "") -> ArmNames:
    """Add a UR5e under ``parent``; returns the names of its joints, actuators, links and flange (the
    builder of :data:`UR5E`: call ``UR5E.add``). Joint ranges, gains and torque limits come from ``robot``."""
    body = parent
    joints, acts, links = [], [], []
    pos = [0.0, 0.0, 0.0]
    quat = [1.0, 0.0, 0.0, 0.0]
    for i in range(len(JOINT_NAMES)):
        name = f"{prefix}{JOINT_NAMES[i]}"
        body = body.add_body(name=f"{name}_link", pos=pos, quat=quat)
        body.gravcomp = 1.0
        jnt = body.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_HINGE,
            axis=[0, 0, 1],
            range=list(robot.joint_ranges[i]),
            armature=ARMATURE[i],
            damping=0.5,
        )
        jnt.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        end = np.array([A[i], 0.0, D[i]])
        length = float(np.linalg.norm(end))
        r = LINK_RADII[i]
        # Inertia: a solid cylinder of the link's mass along its segment, centred at its middle.
        body.explicitinertial = True
        body.mass = MASSES[i]
        body.ipos = (0.5 * end).tolist()
        ln = max(length, 2 * r)
        i_ax = 0.5 * MASSES[i] * r * r
        i_tr = MASSES[i] * (3 * r * r + ln * ln) / 12.0
        body.inertia = [i_tr, i_tr, i_ax] if D[i] > abs(A[i]) else [i_ax, i_tr, i_tr]
        if length > 1e-6:
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                fromto=[0, 0, 0, *end.tolist()],
                size=[r, 0, 0],
                rgba=[0.55, 0.6, 0.65, 1],
                group=1,
                mass=0,
                **geom_class(Bit.ARM),
            )
        else:
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_SPHERE,
                size=[r, 0, 0],
                rgba=[0.55, 0.6, 0.65, 1],
                group=1,
                mass=0,
                **geom_class(Bit.ARM),
            )
        act = add_joint_pd(spec, name, robot.kp[i], robot.kd[i], robot.torque_limits[i])
        joints.append(name)
        acts.append(act.name)
        links.append(body.name)
        pos = end.tolist()
        quat = _rx(ALPHA[i])
    flange = body.add_body(name=f"{prefix}{robot.flange}", pos=pos, quat=quat)
    return ArmNames(tuple(joints), tuple(acts), flange.name, tuple(links))


UR5E = RobotModel(
    name="ur5e",
    joint_names=JOINT_NAMES,
    joint_ranges=CELL_RANGES,
    home_q=HOME_Q,
    kp=KP,
    kd=KD,
    torque_limits=TORQUE_LIMITS,
    speed_limits=SPEED_LIMITS,
    accel_limits=ACCEL_LIMITS,
    jerk_limits=JERK_LIMITS,
    flange="flange",
    build=add_ur5e,
)
"""The UR5e as the cell uses it (``ROBOTS["ur5e"]``)."""


def dh_forward(q: np.ndarray) -> np.ndarray:
    """Flange pose (4×4) of the standard-DH chain at joint angles ``q`` [rad] (for tests)."""
    t = np.eye(4)
    for i in range(6):
        ct, st = math.cos(q[i]), math.sin(q[i])
        ca, sa = math.cos(ALPHA[i]), math.sin(ALPHA[i])
        t = t @ np.array(
            [
                [ct, -st * ca, st * sa, A[i] * ct],
                [st, ct * ca, -ct * sa, A[i] * st],
                [0, sa, ca, D[i]],
                [0, 0, 0, 1],
            ]
        )
    return t
