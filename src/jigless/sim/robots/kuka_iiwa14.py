"""A KUKA LBR iiwa 14 R820 (seven joints) generated from its kinematic, inertial and limit data with MjSpec:
:data:`KUKA_IIWA14`.

Sources of the numbers (quoted, not copied files):

- Kinematics: the joint frames of Drake's ``iiwa14_no_collision.urdf``
  (RobotLocomotion/drake, ``manipulation/models/iiwa_description``; the same chain as mujoco_menagerie's
  ``kuka_iiwa_14``). Joint origins in the parent link [m]: A1 (0, 0, 0.1575), A2 (0, 0, 0.2025),
  A3 (0, 0.2045, 0), A4 (0, 0, 0.2155), A5 (0, 0.1845, 0), A6 (0, 0, 0.2155), A7 (0, 0.081, 0), flange
  (0, 0, 0.045) in link 7; rotations rpy [rad] A2 (π/2, 0, π), A3 (π/2, 0, π), A4 (π/2, 0, 0),
  A5 (−π/2, π, 0), A6 (π/2, 0, 0), A7 (−π/2, π, 0). Every joint turns about its frame's z. This is KUKA's
  data sheet geometry: shoulder (A2) 0.360 m above the base, 0.420 m shoulder to elbow (A4), 0.400 m elbow
  to wrist (A6), 0.126 m wrist to flange; 820 mm reach.
- Masses [kg], centres of mass and principal inertias [kg·m²] in the link frames: the same URDF
  (link 1 5.76, link 2 6.35, link 3 3.5, link 4 3.5, link 5 3.5, link 6 1.8, link 7 1.2; base 5). The
  URDF notes KUKA's CAD masses of links 2–7 as 3.95, 3.18, 2.74, 1.69, 1.8, 0.31 kg; its values, also
  mujoco_menagerie's, include the drives and are the ones in common use. Gravity is compensated, so the
  masses shape the dynamics only.
- Joint limits: ±170°, ±120°, ±170°, ±120°, ±170°, ±120°, ±175° (the URDF: ±2.96706, ±2.0944, ...,
  ±3.05433 rad). Torque limits: 320, 320, 176, 176, 110, 40, 40 N·m (Drake's README, from KUKA's LBR iiwa
  brochure, axis data table: max. torque per axis).

Links are capsules between the joint origins; the looks are not the robot's. The cell's joint ranges are
narrowed inside the robot's limits to one IK branch for top-down work over the table in front of the
robot (+x): A1 facing the table, shoulder leaning forward (A2 > 0), elbow bent one way (A4 < 0), wrist bent
the other (A6 > 0), the elbow up, and the arm's roll joints A3 and A5 near zero; the IK holds A3, the
seventh DoF's elbow swing, at its home angle (:data:`REST_WEIGHTS`), so every tool-down pose has one
solution, elbow up in the vertical plane of A1.
"""

from __future__ import annotations

import math

import mujoco

from jigless.pose import axis_angle_quat, quat_mul
from jigless.sim.contacts import Bit, geom_class
from jigless.sim.robots.base import ArmNames, RobotModel, add_joint_pd

JOINT_NAMES = ("iiwa_a1", "iiwa_a2", "iiwa_a3", "iiwa_a4", "iiwa_a5", "iiwa_a6", "iiwa_a7")
_PI = math.pi
JOINT_POS = (
    (0.0, 0.0, 0.1575),
    (0.0, 0.0, 0.2025),
    (0.0, 0.2045, 0.0),
    (0.0, 0.0, 0.2155),
    (0.0, 0.1845, 0.0),
    (0.0, 0.0, 0.2155),
    (0.0, 0.081, 0.0),
)
"""Origin of each joint's frame in its parent link's frame [m] (A1 in the base)."""
JOINT_RPY = (
    (0.0, 0.0, 0.0),
    (_PI / 2, 0.0, _PI),
    (_PI / 2, 0.0, _PI),
    (_PI / 2, 0.0, 0.0),
    (-_PI / 2, _PI, 0.0),
    (_PI / 2, 0.0, 0.0),
    (-_PI / 2, _PI, 0.0),
)
"""Rotation of each joint's frame in its parent link's frame, roll-pitch-yaw about the fixed x, y, z [rad]."""
FLANGE_POS = (0.0, 0.0, 0.045)
"""The flange in link 7 [m] (tool axis = link 7's +z)."""
FLANGE_QUAT = (0.0, 0.0, 0.0, 1.0)
"""The tool's mounting on the flange: turned by π about the tool axis, so that with the tool down over the
table and A7 = 0 the tool's x axis points away from the robot, as ``tool_down(0)`` asks; A7's ±175° then
cover every tool yaw in ±π/2 with room to spare."""
MASSES = (5.76, 6.35, 3.5, 3.5, 3.5, 1.8, 1.2)
"""Link masses [kg]."""
COMS = (
    (0.0, -0.03, 0.12),
    (0.0003, 0.059, 0.042),
    (0.0, 0.03, 0.13),
    (0.0, 0.067, 0.034),
    (0.0001, 0.021, 0.076),
    (0.0, 0.0006, 0.0004),
    (0.0, 0.0, 0.02),
)
"""Centres of mass in the link frames [m]."""
INERTIAS = (
    (0.033, 0.0333, 0.0123),
    (0.0305, 0.0304, 0.011),
    (0.025, 0.0238, 0.0076),
    (0.017, 0.0164, 0.006),
    (0.01, 0.0087, 0.00449),
    (0.0049, 0.0047, 0.0036),
    (0.001, 0.001, 0.001),
)
"""Principal moments of inertia about the centres of mass, link axes [kg·m²]."""
LIMITS_DEG = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0)
"""The robot's joint limits, ± [deg]."""
TORQUE_LIMITS = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)
"""Joint torque limits [N·m]."""
LINK_RADII = (0.07, 0.07, 0.065, 0.065, 0.06, 0.055, 0.045)
"""Capsule radii of the links [m] (looks and arm collisions)."""
BASE_RADIUS_M = 0.09
"""Radius of the fixed base (link 0), drawn only [m]."""
ARMATURE = (0.5, 0.5, 0.3, 0.3, 0.1, 0.1, 0.1)
"""Reflected rotor inertia per joint [kg·m²] (as the UR5e's: the drives are of the same kind)."""
CELL_RANGES = (
    (-0.5 * _PI, 0.5 * _PI),
    (-0.3, math.radians(120.0)),
    (-1.0, 1.0),
    (-math.radians(120.0), -0.1),
    (-1.2, 1.2),
    (0.1, math.radians(120.0)),
    (-math.radians(175.0), math.radians(175.0)),
)
"""Joint ranges the cell allows [rad], inside :data:`LIMITS_DEG`: A1 faces the table (+x), the shoulder leans
forward, the elbow (A4) and the wrist (A6) each bend one way only, A3 stays within ±57° and A5 within ±69°."""
HOME_Q = (0.0, 0.238, 0.0, -1.833, 0.0, 1.07, 0.0)
"""A tool-down configuration above the table [rad] (the TCP at (0.38, 0, 0.30) m, elbow up)."""
BASE_POS = (-0.07, 0.0, 0.0)
"""Where the cell mounts the iiwa [m]: 70 mm behind the UR5e's place. With the tool down, the elbow's ±120°
keeps the wrist (0.276 m above the TCP) at least 0.41 m from the shoulder (0.36 m up), and the arm reaches
at most 0.82 m: from the origin, the TCP could not go nearer the base axis than about 0.41 m at the
shoulder's height, and the wrist camera's look at the nearest feeder slot puts the TCP 0.39 m from it. From
here that look is 0.45 m out and the grasp at the farthest slot 0.76 m (the elbow still bent 42°)."""
REST_WEIGHTS = (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)
"""The IK holds A3 (the upper arm's roll, which swings the elbow about the shoulder–wrist line) at its home
angle where the target allows: with A3 = 0 the arm works in the vertical plane of A1, elbow up."""
SPEED_LIMITS = tuple(math.radians(v) for v in (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0))
"""Joint speed limits [rad/s]: A1–A7 85, 85, 100, 75, 130, 135, 135 °/s (LBR iiwa 14 R820 data sheet)."""
ACCEL_LIMITS = (5.0,) * 7
"""Joint acceleration limits of planned moves [rad/s²] (KUKA publishes none; tested against the torque
limits as the UR5e's)."""
JERK_LIMITS = (50.0,) * 7
"""Joint jerk limits of planned moves [rad/s³]: full acceleration within 0.1 s."""
KP = (6000.0, 5000.0, 3000.0, 3300.0, 500.0, 500.0, 300.0)
"""Joint position gains [N·m/rad]. With :data:`KD` they give the joint servos the UR5e's settle behaviour:
at home, with the effective joint inertias I (1.89, 3.11, 1.23, 1.38, 0.16, 0.17, 0.10 kg·m²), the natural
frequencies √(kp/I) are 56, 40, 49, 49, 56, 55, 54 rad/s and the damping ratios 1.03, 0.76, 0.82, 0.81,
0.84, 0.82, 0.72 (UR5e at its home: 62, 41, 49, 56, 59, 54 rad/s; 1.16, 0.77, 0.81, 0.84, 0.89, 0.72).
Measured over 30 random tool-down moves: settling 0.059 s mean, 0.17 s at most (UR5e 0.053 s, 0.11 s),
peak torques at most 10 % of the limits."""
KD = (220.0, 190.0, 100.0, 110.0, 15.0, 15.0, 8.0)
"""Joint damping gains [N·m·s/rad] (kd × 1.2 rad/s, the planned speed limit, stays below each torque
limit)."""


def _rpy_quat(rpy: tuple[float, float, float]) -> list[float]:
    """Quaternion (w, x, y, z) of R = Rz(yaw) · Ry(pitch) · Rx(roll)."""
    q = quat_mul(
        axis_angle_quat((0.0, 0.0, 1.0), rpy[2]),
        quat_mul(axis_angle_quat((0.0, 1.0, 0.0), rpy[1]), axis_angle_quat((1.0, 0.0, 0.0), rpy[0])),
    )
    return [float(v) for v in q]


def add_iiwa14(robot: RobotModel, spec: mujoco.MjSpec, parent: mujoco.MjsBody, prefix: str = "") -> ArmNames:
    """Add an LBR iiwa 14 R820 under ``parent``; returns the names of its joints, actuators, links and
    flange (the builder of :data:`KUKA_IIWA14`: call ``KUKA_IIWA14.add``). Joint ranges, gains and torque
    limits come from ``robot``."""
    parent.add_geom(  # link 0, fixed on the table: drawn, not collided
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        size=[BASE_RADIUS_M, 0.5 * JOINT_POS[0][2], 0],
        pos=[0, 0, 0.5 * JOINT_POS[0][2]],
        rgba=[0.45, 0.45, 0.48, 1],
        group=1,
        contype=0,
        conaffinity=0,
    )
    body = parent
    joints, acts, links = [], [], []
    n = len(JOINT_NAMES)
    for i in range(n):
        name = f"{prefix}{JOINT_NAMES[i]}"
        body = body.add_body(name=f"{name}_link", pos=list(JOINT_POS[i]), quat=_rpy_quat(JOINT_RPY[i]))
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
        body.explicitinertial = True
        body.mass = MASSES[i]
        body.ipos = list(COMS[i])
        body.inertia = list(INERTIAS[i])
        end = JOINT_POS[i + 1] if i + 1 < n else FLANGE_POS
        body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0, *end],
            size=[LINK_RADII[i], 0, 0],
            rgba=[0.95, 0.5, 0.15, 1] if i % 2 else [0.6, 0.6, 0.62, 1],
            group=1,
            mass=0,
            **geom_class(Bit.ARM),
        )
        act = add_joint_pd(spec, name, robot.kp[i], robot.kd[i], robot.torque_limits[i])
        joints.append(name)
        acts.append(act.name)
        links.append(body.name)
    flange = body.add_body(name=f"{prefix}{robot.flange}", pos=list(FLANGE_POS), quat=list(FLANGE_QUAT))
    return ArmNames(tuple(joints), tuple(acts), flange.name, tuple(links))


KUKA_IIWA14 = RobotModel(
    name="kuka-iiwa14",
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
    build=add_iiwa14,
    base_pos=BASE_POS,
    rest_weights=REST_WEIGHTS,
)
"""The LBR iiwa 14 R820 as the cell uses it (``ROBOTS["kuka-iiwa14"]``)."""
