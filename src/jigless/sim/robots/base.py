"""What the cell needs to know about a robot arm: :class:`RobotModel`, and the names of an arm in a model.

A robot is one module under ``jigless.sim.robots`` that builds its arm with MjSpec from the robot's published
kinematic, inertial and limit data, and one :class:`RobotModel` entry in ``jigless.sim.robots.ROBOTS``.
Everything outside the robot's module sizes itself by :attr:`RobotModel.dof` and uses the model's joint
ranges, home posture, gains and the names :meth:`RobotModel.add` returns; nothing else assumes a particular
arm.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from jigless.errors import ConfigError
from jigless.planning.trajectory import JointLimits


@dataclass(frozen=True)
class ArmNames:
    """The names an arm got in an MjSpec, base to tip.

    Attributes:
        joints: the arm's hinge joints.
        actuators: one joint-PD actuator per joint, in joint order.
        flange: the flange body (tool axis = its +z); the gripper is attached to it.
        links: the moving link bodies; ``links[0]`` stands on the table.
    """

    joints: tuple[str, ...]
    actuators: tuple[str, ...]
    flange: str
    links: tuple[str, ...]


Builder = Callable[["RobotModel", mujoco.MjSpec, mujoco.MjsBody, str], ArmNames]
"""Adds the arm of a robot model to a spec under a parent body, names prefixed; returns its names."""


@dataclass(frozen=True)
class RobotModel:
    """A robot arm as the cell uses it.

    Attributes:
        name: registry name (e.g. ``"ur5e"``).
        joint_names: the arm's joints, base to tip (without prefix).
        joint_ranges: (low, high) per joint [rad]: the range the cell allows, narrowed from the robot's own
            limits to one IK branch for top-down work over the table in front of the robot (+x).
        home_q: home posture [rad]: tool pointing down above the table, the TCP roughly over the workspace.
        kp: joint position gains of the joint-PD actuators [N·m/rad].
        kd: joint damping gains of the joint-PD actuators [N·m·s/rad].
        torque_limits: joint torque limits [N·m] (the actuators saturate there).
        speed_limits: joint speed limits [rad/s] (the data sheet's).
        accel_limits: joint acceleration limits of planned trajectories [rad/s²] (a choice where the data
            sheet gives none: what the torque limits allow with the heaviest payload, with margin).
        jerk_limits: joint jerk limits of planned trajectories [rad/s³].
        flange: name of the flange body (without prefix).
        build: the robot module's builder; use :meth:`add`.
        base_pos: where the cell mounts the robot's base on the table, world frame [m]. The table's layout
            (feeders, assembly area) is the same for every robot; a robot whose work envelope lies further
            out stands further back.
        rest_weights: a redundant arm's IK pull towards :attr:`home_q`, a weight [-] per joint, nonzero on
            at most ``dof − 6`` joints (the joints that parametrise its self-motion, e.g. a 7-joint arm's
            elbow joint); empty for a six-joint arm.
    """

    name: str
    joint_names: tuple[str, ...]
    joint_ranges: tuple[tuple[float, float], ...]
    home_q: tuple[float, ...]
    kp: tuple[float, ...]
    kd: tuple[float, ...]
    torque_limits: tuple[float, ...]
    speed_limits: tuple[float, ...]
    accel_limits: tuple[float, ...]
    jerk_limits: tuple[float, ...]
    flange: str
    build: Builder = field(repr=False, compare=False)
    base_pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rest_weights: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.joint_names)
        for what, v in (
            ("joint_ranges", self.joint_ranges),
            ("home_q", self.home_q),
            ("kp", self.kp),
            ("kd", self.kd),
            ("torque_limits", self.torque_limits),
            ("speed_limits", self.speed_limits),
            ("accel_limits", self.accel_limits),
            ("jerk_limits", self.jerk_limits),
        ):
            if len(v) != n:
                raise ConfigError(f"robot {self.name!r}: {what} has {len(v)} entries for {n} joints")
        for j, q, (lo, hi) in zip(self.joint_names, self.home_q, self.joint_ranges, strict=True):
            if not lo <= q <= hi:
                raise ConfigError(f"robot {self.name!r}: home angle of {j} ({q} rad) outside [{lo}, {hi}]")
        if self.rest_weights and (
            len(self.rest_weights) != n or sum(w > 0 for w in self.rest_weights) > n - 6
        ):
            raise ConfigError(f"robot {self.name!r}: rest_weights need {n} entries, at most {n - 6} nonzero")

    @property
    def limits(self) -> JointLimits:
        """The joint speed, acceleration and jerk limits of planned trajectories."""
        return JointLimits(
            np.array(self.speed_limits), np.array(self.accel_limits), np.array(self.jerk_limits)
        )

    @property
    def dof(self) -> int:
        """Number of arm joints [-]."""
        return len(self.joint_names)

    def add(self, spec: mujoco.MjSpec, parent: mujoco.MjsBody, prefix: str = "") -> ArmNames:
        """Add the arm under ``parent`` (its base frame), every name prefixed with ``prefix``.

        Each joint gets one general actuator that acts as a joint PD (gains :attr:`kp` [N·m/rad],
        :attr:`kd` [N·m·s/rad]) whose torque saturates at :attr:`torque_limits` [N·m]; the controllers may
        retune it into a torque motor. The link bodies are gravity-compensated, as a robot controller does.
        """
        return self.build(self, spec, parent, prefix)


def add_joint_pd(
    spec: mujoco.MjSpec, joint: str, kp: float, kd: float, torque_limit: float
) -> mujoco.MjsActuator:
    """A general actuator ``<joint>_act`` on ``joint``: τ = kp (u − q) − kd q̇ [N·m], saturated at
    ±``torque_limit`` [N·m] (``u`` the joint command [rad])."""
    act = spec.add_actuator(name=f"{joint}_act", target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
    act.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    act.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    act.gainprm = [kp] + [0.0] * 9
    act.biasprm = [0.0, -kp, -kd] + [0.0] * 7
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = [-torque_limit, torque_limit]
    return act
