"""Seed 002's cell: an arm with a parallel gripper over a table, and two building blocks as free bodies.

The arm takes **target joint velocities** (the paper's action): each joint's actuator integrates its
velocity command into a position target inside the joint's range (MuJoCo's integrator dynamics, so the
integration runs inside the physics step, with no Python loop) and a joint PD servo follows that target.
The gripper takes a closure in [0, 1] (1 = fully closed) through its position-controlled jaws. One control
step is ``substeps`` physics steps in one ``mj_step`` call.

With ``BlockCellConfig.tactile`` set, each finger pad carries a DIGIT-like tactile sensor
(:mod:`jigless.sim.tactile`: a taxel grid, a compliant gel, DIGIT-style images), and a control step runs
the sensor stage on its last physics step only; without it, the model and its stepping are untouched.

The blocks are boxes per unit cube (``Block.boxes``: the joint clearance kept, never a decomposition). Only
the environment's reward, the tracker's input and the evaluation read their poses here (``# oracle-ok``).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError
from jigless.pose import Pose
from jigless.samples.blocks import Block
from jigless.sim.config import CameraConfig, GripperConfig
from jigless.sim.contacts import Bit, geom_class
from jigless.sim.gripper import add_gripper
from jigless.sim.robots import ROBOTS
from jigless.sim.structures import perturb_positions
from jigless.sim.tactile import TactileConfig, TactileReader, add_tactile
from jigless.sim.tactile_render import DigitRenderer

BLOCK_NAMES = ("block_a", "block_b")
"""Body names: the first block (on the table) and the second (in the gripper)."""
BLOCK_RGBA = ((0.8, 0.2, 0.2, 1.0), (0.2, 0.35, 0.85, 1.0))
"""The paper's red first block and blue second block."""
SENSORS_OFF = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
"""MuJoCo's disable bit for the sensor stage."""


@dataclass(frozen=True)
class BlockCellConfig:
    """The cell of the block placer.

    Attributes:
        robot: a name from ``jigless.sim.robots.ROBOTS`` (6 joints: the action is one velocity per joint).
        timestep_s: physics step [s].
        control_hz: control rate [Hz] (the paper's 20 Hz).
        max_joint_speed: joint velocity of a full action [rad/s].
        block_friction: sliding friction of block against block and table [-].
        grip_force_n: the jaws' force limit [N].
        tactile: a DIGIT-like sensor on each finger pad (:mod:`jigless.sim.tactile`; the pads become its
            gel), or None (no sensor, the pads as the gripper builds them).
    """

    robot: str = "ur5e"
    timestep_s: float = 0.002
    control_hz: float = 20.0
    max_joint_speed: float = 1.0
    block_friction: float = 0.6
    grip_force_n: float = 60.0
    tactile: TactileConfig | None = None

    def __post_init__(self) -> None:
        if self.robot not in ROBOTS:
            raise ConfigError(f"unknown robot {self.robot!r}; known: {', '.join(ROBOTS)}")
        if ROBOTS[self.robot].dof != 6:
            raise ConfigError(f"the block placer's action has 6 joint velocities; {self.robot} has more")
        n = 1.0 / (self.control_hz * self.timestep_s)
        if self.timestep_s <= 0 or n < 1 or abs(n - round(n)) > 1e-6:
            raise ConfigError("1 / (control_hz · timestep_s) must be a whole number of physics steps")

    @property
    def substeps(self) -> int:
        """Physics steps per control step [-]."""
        return round(1.0 / (self.control_hz * self.timestep_s))


class BlockCell:
    """The compiled cell, and the few operations the environment needs (set a state, step, read)."""

    def __init__(self, block: Block, cfg: BlockCellConfig | None = None) -> None:
        self.block, self.cfg = block, cfg or BlockCellConfig()
        arm_model = ROBOTS[self.cfg.robot]
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        spec.option.timestep = self.cfg.timestep_s
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.worldbody.add_geom(
            name="table",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[1.5, 1.5, 0.05],
            rgba=[0.75, 0.72, 0.68, 1],
            friction=[self.cfg.block_friction, 0.005, 0.0001],
            **geom_class(Bit.TABLE),
        )
        spec.worldbody.add_light(pos=[0.4, 0.0, 2.0], dir=[0.0, 0.0, -1.0])
        base = spec.worldbody.add_body(name="robot_base", pos=list(arm_model.base_pos))
        arm = arm_model.add(spec, base)
        self.grip = add_gripper(
            spec, spec.body(arm.flange), GripperConfig(grip_force_n=self.cfg.grip_force_n), CameraConfig()
        )
        tcfg = self.cfg.tactile
        sensors = (
            [] if tcfg is None else [add_tactile(spec, p, f"tactile_{p}", tcfg) for p in self.grip.pad_geoms]
        )
        for name, (lo, hi) in zip(arm.actuators, arm_model.joint_ranges, strict=True):
            act = spec.actuator(name)  # joint PD on an integrated velocity command
            act.dyntype = mujoco.mjtDyn.mjDYN_INTEGRATOR
            act.actlimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.actrange = [lo, hi]
            act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
            act.ctrlrange = [-self.cfg.max_joint_speed, self.cfg.max_joint_speed]
        centres, halves = block.boxes()
        for name, rgba in zip(BLOCK_NAMES, BLOCK_RGBA, strict=True):
            body = spec.worldbody.add_body(name=name, pos=[0.0, 0.0, 1.0])
            body.add_freejoint()
            for c, h in zip(centres, halves, strict=True):
                body.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    pos=c.tolist(),
                    size=h.tolist(),
                    rgba=list(rgba),
                    density=block.density_kg_m3,
                    friction=[self.cfg.block_friction, 0.005, 0.0001],
                    condim=4,
                    contype=int(Bit.SOLID),
                    conaffinity=int(Bit.SOLID | Bit.PAD | Bit.ARM | Bit.TABLE),
                )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dof = arm_model.dof
        arm_j = [m.joint(n).id for n in arm.joints]
        self.arm_qadr = np.array([m.jnt_qposadr[j] for j in arm_j])
        self.arm_dofadr = np.array([m.jnt_dofadr[j] for j in arm_j])
        self.arm_act = np.array([m.actuator(n).id for n in arm.actuators])
        self.arm_actadr = np.array([m.actuator_actadr[a] for a in self.arm_act])
        self.grip_act = np.array([m.actuator(n).id for n in self.grip.actuators])
        self.finger_qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in self.grip.finger_joints])
        self.half_open = 0.5 * GripperConfig().stroke_m
        self.tcp_site = m.site(self.grip.tcp_site).id
        self.pad_geoms = np.array([m.geom(n).id for n in self.grip.pad_geoms])
        self.block_body = np.array([m.body(n).id for n in BLOCK_NAMES])
        self.block_qadr = np.array([m.jnt_qposadr[m.body_jntadr[b]] for b in self.block_body])
        self.block_dofadr = np.array([m.jnt_dofadr[m.body_jntadr[b]] for b in self.block_body])
        self.box_centres, self.box_halves = centres, halves
        self._jac = np.zeros((6, m.nv))
        self._v6 = np.zeros(6)
        self.tactile: TactileReader | None = None
        self._digit: DigitRenderer | None = None
        if tcfg is not None:
            self.tactile = TactileReader(m, tuple(sensors), tcfg)
            self._digit = DigitRenderer(tcfg)

    # ---- state ---------------------------------------------------------------------------------------
    def set_state(self, q: NDArray[np.float64], blocks: tuple[Pose, Pose], finger_width_m: float) -> None:
        """The arm at joint angles ``q`` [rad] at rest (its targets there), the blocks at their world poses,
        the jaws closed onto ``finger_width_m`` [m] with a touch of preload and commanded fully closed
        (under ``$JIGLESS_PERTURB`` the blocks' positions and the joints moved by ~1e-9,
        :func:`jigless.sim.structures.perturb_positions`)."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self.arm_qadr] = q
        d.act[self.arm_actadr] = q
        for adr, pose in zip(self.block_qadr, blocks, strict=True):
            d.qpos[adr : adr + 3] = pose.position
            d.qpos[adr + 3 : adr + 7] = pose.quat
        moved = [*(int(a) + i for a in self.block_qadr for i in range(3)), *map(int, self.arm_qadr)]
        # keyed by the state itself: the same state (a seeded reset) gets the same perturbation
        perturb_positions(d.qpos, moved, [zlib.crc32(np.asarray(d.qpos[moved]).tobytes())])
        travel = max(0.0, self.half_open - 0.5 * finger_width_m)
        d.qpos[self.finger_qadr] = travel - 2e-4
        d.ctrl[self.grip_act] = self.half_open
        mujoco.mj_forward(m, d)

    def step(self, joint_vel: NDArray[np.float64], closure: float) -> None:
        """One control step: joint velocity targets [rad/s] (clipped to ±max_joint_speed), gripper closure in
        [0, 1] (1 = closed) held for ``substeps`` physics steps."""
        d = self.data
        d.ctrl[self.arm_act] = joint_vel
        d.ctrl[self.grip_act] = float(np.clip(closure, 0.0, 1.0)) * self.half_open
        if self.tactile is None:
            mujoco.mj_step(self.model, d, nstep=self.cfg.substeps)
        else:
            self._step_sensed(self.cfg.substeps)

    def settle(self, seconds: float) -> None:
        """Hold still (zero joint velocity, gripper as commanded) for ``seconds`` [s]."""
        d = self.data
        d.ctrl[self.arm_act] = 0.0
        n = max(1, round(seconds / self.cfg.timestep_s))
        if self.tactile is None:
            mujoco.mj_step(self.model, d, nstep=n)
        else:
            self._step_sensed(n)

    def _step_sensed(self, nstep: int) -> None:
        """``nstep`` physics steps with the sensors computed on the last one only: the readings after it
        are the same as with sensors on every step (sensors do not act on the physics), and the tactile
        sensors, ~30 µs a physics step, cost that once a control step."""
        m = self.model
        flags = m.opt.disableflags
        m.opt.disableflags = flags | SENSORS_OFF
        try:
            if nstep > 1:
                mujoco.mj_step(m, self.data, nstep=nstep - 1)
        finally:
            m.opt.disableflags = flags
        mujoco.mj_step(m, self.data)

    # ---- readings ------------------------------------------------------------------------------------
    def joint_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Arm joint angles [rad] and velocities [rad/s] (the encoders)."""
        return self.data.qpos[self.arm_qadr].copy(), self.data.qvel[self.arm_dofadr].copy()

    def finger_opening(self) -> float:
        """Distance between the jaws [m]."""
        return float(2.0 * self.half_open - np.sum(self.data.qpos[self.finger_qadr]))

    def tcp(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """TCP position [m] and rotation matrix (3, 3), world (forward kinematics of the encoders)."""
        d = self.data
        return d.site_xpos[self.tcp_site].copy(), d.site_xmat[self.tcp_site].reshape(3, 3).copy()

    def tcp_velocity(self) -> NDArray[np.float64]:
        """TCP (linear [m/s], angular [rad/s]) velocity (6,), world."""
        mujoco.mj_jacSite(self.model, self.data, self._jac[:3], self._jac[3:], self.tcp_site)
        np.matmul(self._jac, self.data.qvel, out=self._v6)
        return self._v6.copy()

    def tactile_depth(self, rng: np.random.Generator | None = None) -> NDArray[np.float64]:
        """The two fingers' taxel depths (2, rows, cols) [m] (left finger first; noisy when ``rng`` is given).

        Raises:
            ConfigError: the cell has no tactile sensors (``BlockCellConfig.tactile`` is None).
        """
        if self.tactile is None:
            raise ConfigError("the cell has no tactile sensors (set BlockCellConfig.tactile)")
        return self.tactile.read(self.data, rng)[0]

    def tactile_images(self, rng: np.random.Generator | None = None) -> NDArray[np.uint8]:
        """The two fingers' DIGIT-like images (2, H, W, 3) uint8 (:mod:`jigless.sim.tactile_render`).

        Raises:
            ConfigError: the cell has no tactile sensors (``BlockCellConfig.tactile`` is None).
        """
        if self.tactile is None or self._digit is None:
            raise ConfigError("the cell has no tactile sensors (set BlockCellConfig.tactile)")
        return self._digit.render_pair(self.tactile.read(self.data, rng)[0])

    def block_poses(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Both blocks' positions (2, 3) [m] and quaternions (2, 4), world (simulator truth)."""
        d = self.data
        return d.xpos[self.block_body].copy(), d.xquat[self.block_body].copy()  # oracle-ok

    def block_velocity(self, k: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Block ``k``'s linear [m/s] and angular [rad/s] velocity, world (simulator truth)."""
        adr = self.block_dofadr[k]
        v = self.data.qvel[adr : adr + 6]  # oracle-ok: a free joint's (linear world, angular local) velocity
        rot = self.data.xmat[self.block_body[k]].reshape(3, 3)
        return v[:3].copy(), rot @ v[3:6]

    def finger_distance(self, k: int) -> float:
        """The larger of the two pads' distances from block ``k``'s nearest box [m] (0 when both touch):
        the paper's d_fingers."""
        d = self.data
        b = self.block_body[k]
        rot, pos = d.xmat[b].reshape(3, 3), d.xpos[b]  # oracle-ok
        pads = d.geom_xpos[self.pad_geoms]
        local = (pads - pos) @ rot  # (2, 3) in the block frame
        gap = np.abs(local[:, None, :] - self.box_centres[None]) - self.box_halves[None]
        dist = np.linalg.norm(np.maximum(gap, 0.0), axis=-1).min(axis=1)
        pad_half = self.model.geom_size[self.pad_geoms[0]]
        return float(max(0.0, dist.max() - pad_half[0]))


__all__ = ["BLOCK_NAMES", "BlockCell", "BlockCellConfig"]
