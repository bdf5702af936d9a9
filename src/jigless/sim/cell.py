"""The Cell facade: what a skill may use of the robot cell — sensors, actuators and time.

A Cell hides the MuJoCo model and data. Skills read the wrist camera, the F/T sensor, the gripper width and
the joint states (and the poses the robot's own kinematics give); they never read part poses.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError, IKError, SimulationError
from jigless.planning.ik import ArmIK
from jigless.planning.motion import CollisionChecker, transfer_path
from jigless.planning.trajectory import QUINTIC_PEAK, ramped_path, through
from jigless.pose import Pose, quat_slerp
from jigless.sim.config import CellConfig
from jigless.sim.contacts import Bit
from jigless.sim.controllers import Admittance, CartesianImpedance, ControllerKinematics, JointMode
from jigless.sim.ft import Payload, calibrated_ft, steady_wrench
from jigless.sim.gripper import TCP_OFFSET_M
from jigless.sim.grippers import gripper_model
from jigless.sim.jaws import JawServo
from jigless.sim.joint_servo import JointServo, PayloadCarrier
from jigless.sim.robots import ROBOTS
from jigless.sim.sensors import DepthImage, Wrench
from jigless.sim.timeline import Observer, Timeline, timed
from jigless.sim.world import World, robot_spec
from jigless.sim.wrist_depth import WristDepth

log = logging.getLogger(__name__)

LINEAR_STEP_M = 0.005
"""Cartesian moves are IK-solved every this many metres."""
STALL_M = 5e-5
"""A push has stalled when the TCP moves less than this over its ``stall_s`` [m]."""
GRIP_SETTLE_S = 0.15
"""Time the jaws hold after their command has arrived [s]."""


@dataclass(frozen=True)
class MotionResult:
    """reached: whether the goal was reached; duration_s: simulated time taken [s]; max_force_n: the largest
    contact force seen (compliant moves) [N]; aborted: the force limit stopped the move."""

    reached: bool
    duration_s: float
    max_force_n: float = 0.0
    aborted: bool = False
    stopped: bool = False
    """A guard ended the move (its condition was met)."""
    stalled: bool = False
    """The push stalled short of the goal (``stall_s``): it ended before its timeout."""


Guard = Callable[[NDArray[np.float64], NDArray[np.float64]], bool]
"""A stop condition of a compliant move: (tool-frame wrench (6,), TCP position (3,)) -> stop now."""

_IK_CACHE: dict[tuple[object, ...], ArmIK] = {}


def _ik_for(cfg: CellConfig) -> ArmIK:
    key = (cfg.robot, cfg.gripper, cfg.camera)
    if key not in _IK_CACHE:
        arm = ROBOTS[cfg.robot]
        _IK_CACHE[key] = ArmIK(
            robot_spec(cfg).compile(), arm.dof, rest_q=np.asarray(arm.home_q), rest_weights=arm.rest_weights
        )
    return _IK_CACHE[key]


class Cell:
    """Sensors and actuators of one simulated robot cell. ``planner_seed`` seeds the motion planner's
    random sampling (plan k of this cell uses ``planner_seed + k``), so that a trial is a function of its
    seed even where a transfer needs RRTConnect."""

    def __init__(self, world: World, cfg: CellConfig, planner_seed: int = 0) -> None:
        self._w = world
        self._planner_seed = planner_seed
        self._plans = 0
        self._m, self._d = world.model, world.data
        self.cfg = cfg
        c = cfg.control
        self._sub = c.control_substeps
        self.control_dt = c.timestep_s * c.control_substeps
        self._robot = ROBOTS[cfg.robot]
        model = gripper_model(cfg.gripper.kind)
        n = self._robot.dof
        a0 = int(world.arm_act[0])
        self._act = slice(a0, a0 + n)
        q0 = int(world.arm_qadr[0])
        self._q = slice(q0, q0 + n)
        self._dof = world.arm_dofadr.astype(np.int64)
        self._joint_mode = JointMode(self._m, self._act, np.array(self._robot.kp), np.array(self._robot.kd))
        self._ik = _ik_for(cfg)
        # the controller's kinematics: the physics' own for an exact robot, else the nominal robot-only
        # model's (the IK's) at the encoder angles, which the robot as built (mastering offsets) departs from
        nominal = self._ik.model if cfg.mastering_offsets_rad else None
        self._kin = ControllerKinematics(self._d, world.tcp_site, self._q, nominal)
        self._imp = CartesianImpedance(
            self._m,
            self._d,
            world.tcp_site,
            self._dof,
            self._act,
            c.cart_stiffness,
            c.cart_damping_ratio,
            kinematics=self._kin,
        )
        self._checker = CollisionChecker(
            self._m, self._d, world.arm_qadr, int(Bit.ARM | Bit.PAD), int(Bit.TABLE)
        )
        jnt = [self._m.joint(n).id for n in world.names.arm.joints]
        self._q_low = self._m.jnt_range[jnt, 0].copy()
        self._q_high = self._m.jnt_range[jnt, 1].copy()
        self._ft = calibrated_ft(self._m, self._d, world.ft_site, world.tcp_site)
        self._depth = WristDepth(self._m, self._d, world.cam_id, cfg.camera)
        self.timeline = Timeline()
        self._servo = JointServo(
            self._m,
            self._d,
            self._act,
            self._q,
            self._dof,
            self._joint_mode.kp,
            self._joint_mode.kd,
            self._robot.limits,
            c,
            PayloadCarrier(self._m, self._d, self._ft, world.ft_site, world.tcp_site, self._dof),
        )
        self._servo.watched = self
        self._jaw_servo = JawServo(self._m, self._d, world, model, self.control_dt, self._sub)
        self._jaw_servo.watched = self
        self._observer: Observer | None = None

    @property
    def observer(self) -> Observer | None:
        """A recorder watching every control step (a replay's); None: nothing watches."""
        return self._observer

    @observer.setter
    def observer(self, obs: Observer | None) -> None:
        self._observer = obs
        self._servo.observer = self._jaw_servo.observer = obs

    @contextmanager
    def phase(self, name: str) -> Iterator[None]:
        """Name the phase of the primitives run inside (``with cell.phase("insert"): ...``): the
        timeline records their simulated time under it."""
        with self.timeline.label(name):
            yield

    def annotate(self, name: str, value: float) -> None:
        """Tell an attached observer a threshold the skill acts on (``name`` carries its unit)."""
        if self.observer is not None:
            self.observer.annotate(name, float(value), self.time, self.timeline.phase_for("contact"))

    # ---- time and state -------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self._d.time)

    def joint_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Arm joint angles [rad] and speeds [rad/s]."""
        return self._d.qpos[self._q].copy(), self._d.qvel[self._dof].copy()

    def tool_pose(self) -> Pose:
        """The TCP pose (world; position [m]) from the robot's forward kinematics of its joint encoders —
        the nominal kinematic model's, which a robot with mastering offsets does not quite follow."""
        k = self._kin
        k.update()
        return Pose.from_arrays(k.pos, _mat2quat(k.rot))

    def gripper_width(self) -> float:
        """Distance between the finger pads [m]."""
        q = self._d.qpos[self._w.finger_qadr]
        return float(self.cfg.gripper.stroke_m - q[0] - q[1])

    # ---- sensors --------------------------------------------------------------------------------------
    def _raw_wrench(self) -> NDArray[np.float64]:
        d, w = self._d, self._w
        return np.concatenate(
            [d.sensordata[w.force_adr : w.force_adr + 3], d.sensordata[w.torque_adr : w.torque_adr + 3]]
        )

    def _sensor_rot(self) -> NDArray[np.float64]:
        return self._d.site_xmat[self._w.ft_site].reshape(3, 3)

    @timed("wait")
    def zero_wrench(self) -> None:
        """Tare the F/T sensor: the contact wrench reads zero now (do it with nothing touching the tool).
        Under the time-optimal profile the arm settles first and the tare is the steady reading's mean."""
        self._servo.hold()
        raw = self._raw_wrench()
        if self._servo.time_optimal:
            raw = steady_wrench(self._raw_wrench, self._servo.step, self.control_dt)
        self._ft.tare(raw, self._sensor_rot())

    def set_payload(
        self, mass_kg: float, com_in_tool_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ) -> None:
        """Tell the gravity compensation about a held part: its mass [kg] (from CAD) and centre of mass in
        the tool frame [m]; ``set_payload(0)`` after releasing it."""
        com = self._ft.tcp + np.asarray(com_in_tool_m, dtype=float)
        self._ft.payload = Payload(float(mass_kg), (float(com[0]), float(com[1]), float(com[2])))

    def wrench(self, frame: str = "tool") -> Wrench:
        """The gravity-compensated contact wrench acting on the tool, in the ``"tool"`` frame (torque about
        the TCP) or the ``"sensor"`` frame (torque about the flange); both share the tool's axes."""
        w = self._ft.contact(self._raw_wrench(), self._sensor_rot())
        if frame == "tool":
            w = self._ft.to_tool(w)
        elif frame != "sensor":
            raise ConfigError(f"unknown wrench frame {frame!r}; valid: sensor, tool")
        return Wrench((float(w[0]), float(w[1]), float(w[2])), (float(w[3]), float(w[4]), float(w[5])))

    @timed("look")
    def capture_depth(self) -> DepthImage:
        """The wrist camera's depth image (``sim/wrist_depth.py``: rendered, or ray-cast without OpenGL). Its
        pose is the camera's as the robot knows it: for a robot with mastering offsets, its nominal
        kinematics' (the picture itself is taken from where the camera physically is)."""
        self._servo.still()
        mujoco.mj_forward(self._m, self._d)
        d, cid = self._d, self._w.cam_id
        pose = Pose.from_arrays(d.cam_xpos[cid], _mat2quat(d.cam_xmat[cid]))
        depth = self._depth.capture(pose)
        if not self._kin.exact:
            tcp = Pose.from_arrays(d.site_xpos[self._w.tcp_site], _mat2quat(d.site_xmat[self._w.tcp_site]))
            pose = self.tool_pose() @ (tcp.inverse() @ pose)
        cam, f = self.cfg.camera, self._depth.focal_px
        return DepthImage(depth, f, f, cam.width_px / 2, cam.height_px / 2, pose)

    def camera_in_tool(self) -> Pose:
        """The camera's fixed mounting pose in the tool (TCP) frame (hand–eye calibration)."""
        o = self.cfg.camera.offset_m
        return Pose.from_arrays((o[0], o[1], o[2]), (0.0, 1.0, 0.0, 0.0))

    # ---- actuators ------------------------------------------------------------------------------------
    def _check(self) -> None:
        if bad := [i for i, w in enumerate(self._d.warning) if w.number > 0]:
            raise SimulationError(f"MuJoCo warning(s) {bad} at t={self.time:.3f} s")

    @timed("wait")
    def settle(self) -> None:
        """Wait until the arm has settled on its last move's goal to 5e-5 rad (as contact does by itself)."""
        self._servo.hold()

    def ik(self, pose: Pose, seed: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
        return self._ik.solve(pose, self._d.qpos[self._q] if seed is None else seed)

    def _play_path(self, traj: NDArray[np.float64]) -> None:
        """Play a sampled joint path (its speeds and accelerations the time-optimal feedforward)."""
        if not self._servo.time_optimal:
            return self._servo.play(traj)
        vel = np.gradient(traj, self.control_dt, axis=0)
        self._servo.play(traj, vel, np.gradient(vel, self.control_dt, axis=0))

    @timed("transfer")
    def move_to(self, pose: Pose, speed: float | None = None) -> MotionResult:
        """Collision-free joint-space move to ``pose`` (TCP, world); ``speed``: peak joint speed [rad/s].

        Raises:
            PlanningError: no collision-free path exists.
            IKError: ``pose`` is unreachable from the current posture and from the home posture.
        """
        t0 = self.time
        q0 = self._servo.start()
        try:
            q1 = self.ik(pose, q0)
        except IKError:
            # a far target from a stretched posture can stall the solve on a joint limit; the home posture's
            # branch reaches the whole work area (seen: the farthest feeder slot after a displaced place)
            q1 = self.ik(pose, np.asarray(self._robot.home_q, dtype=float))
        self._plans += 1
        seed = self._planner_seed + self._plans
        way = transfer_path(self._checker, q0, q1, self._q_low, self._q_high, seed)
        self._joint_mode.engage()
        servo = self._servo
        if len(way) == 2:
            ok = servo.move(q0, q1, speed)
        else:  # RRTConnect's path: linear segments blended at their ends, at the slowest joint's speed
            slowest = float(np.min(servo.limits.velocity))
            vmax = speed or (slowest if servo.time_optimal else self.cfg.control.max_joint_speed)
            seg = np.max(np.abs(np.diff(way, axis=0)), axis=1) * QUINTIC_PEAK / vmax
            self._play_path(through(way, np.maximum(seg, 0.02), self.control_dt))
            ok = servo.arrive(q1)
        self._check()
        return MotionResult(ok, self.time - t0)

    @timed("approach")
    def move_linear(self, pose: Pose, speed_mps: float | None = None) -> MotionResult:
        """Straight-line TCP move to ``pose`` at the mean speed ``speed_mps`` [m/s] (None: the cell's free
        space speed, ``ControlConfig.free_speed_mps``), orientation interpolated."""
        t0 = self.time
        speed_mps = speed_mps or self.cfg.control.free_speed_mps
        q = self._servo.start()
        start = self.tool_pose() if self._servo.pending is None else self._ik.fk(q)
        dist = float(np.linalg.norm(pose.p - start.p))
        n = max(1, math.ceil(dist / LINEAR_STEP_M))
        wps = [q]
        for k in range(1, n + 1):
            s = k / n
            p = start.p + s * (pose.p - start.p)
            quat = quat_slerp(start.q, pose.q, s)
            q = self._ik.solve(Pose.from_arrays(p, quat), q)
            wps.append(q)
        way = np.array(wps)
        durations = np.full(n, max(dist / speed_mps, 0.05) / n)
        self._joint_mode.engage()
        self._play_path(through(way, durations, self.control_dt))
        ok = self._servo.arrive(way[-1])
        self._check()
        return MotionResult(ok, self.time - t0)

    @timed("contact")
    def move_compliant(
        self,
        pose: Pose,
        force: tuple[float, float, float] = (0.0, 0.0, 0.0),
        speed_mps: float = 0.03,
        timeout_s: float = 3.0,
        stiffness: tuple[float | tuple[float, float, float], float] | None = None,
        stop_tol_m: float = 3e-4,
        admittance: Admittance | None = None,
        force_limit_n: float | None = None,
        guard: Guard | None = None,
        trace: list[NDArray[np.float64]] | None = None,
        path: NDArray[np.float64] | None = None,
        stall_s: float | None = None,
    ) -> MotionResult:
        """Move the TCP towards ``pose`` under Cartesian impedance, pushing with ``force`` [N] (world frame)
        on top; stops when within ``stop_tol_m`` [m] of the goal or after ``timeout_s`` [s].

        With ``admittance``, the gravity-compensated contact force shifts the reference each control step
        (the tool gives way). With ``force_limit_n``, the move is aborted as soon as the contact force
        exceeds it (seed 001 §5: 50 N ends a trial as a failure). A ``guard`` sees the contact wrench in the
        tool frame (force [N], torque about the TCP [N·m]) and the TCP position [m] each control step and
        ends the move when it returns True (a guarded move: "descend until N_Z > F_Z"). With ``trace``, one
        row (time [s], TCP x, y, z [m], tool-frame wrench) is appended per control step. The TCP pose here
        (stop tolerance, guard, trace, impedance error) is the robot's own: the nominal kinematics of the
        encoder angles, as :meth:`tool_pose`. With ``path`` (k×3 TCP positions [m], world), the reference runs
        through those points at ``speed_mps`` and ends at their last one (``pose`` gives the orientation);
        ``stiffness`` may give one translational stiffness per world axis [N/m]. With ``stall_s`` [s] the move
        is a push (time-optimal profile, no ``path``): it has reached its goal once the TCP is within
        ``stop_tol_m`` of the goal's depth along the push or beyond, and ends ``stall_s`` later, or once its
        reference has arrived and the TCP has moved less than :data:`STALL_M` over ``stall_s``.
        """
        t0 = self.time
        self._servo.hold()
        start = self.tool_pose()
        imp = self._imp
        k = stiffness or self.cfg.control.cart_stiffness
        imp.set_stiffness(k[0], k[1])
        imp.engage()
        way = np.vstack([start.p, pose.p if path is None else np.asarray(path, dtype=float)])
        goal = way[-1]
        # the whole reference, precomputed: the loop below only copies rows (no allocation per step)
        targets, s, n_ramp = ramped_path(way, speed_mps, timeout_s, self.control_dt)
        n_total = len(targets)
        pushes = np.array(force)[None, :] * np.minimum(1.0, 2.0 * s)[:, None]
        # the controller carries the declared payload's weight (as a robot controller with its payload set
        # does), so the push is what the contact feels
        pushes[:, 2] -= self._ft.payload.mass * float(self._ft.gravity[2])
        imp.set_target(Pose.from_arrays(goal, pose.q))
        m, d, sub = self._m, self._d, self._sub
        kin = self._kin
        tcp = kin.pos  # a view: the controller's TCP position, refreshed by kin.update() each control step
        nominal = not kin.exact  # an exact robot's physics has already computed it
        err = np.empty(3)
        tol2 = stop_tol_m * stop_tol_m
        reached = aborted = False
        sense = admittance is not None or force_limit_n is not None or guard is not None or trace is not None
        stopped = False
        w_tool = np.empty(6)
        limit2 = (force_limit_n or math.inf) ** 2
        max_f2 = 0.0
        if admittance is not None:
            admittance.reset()
        pushing = stall_s is not None and self._servo.time_optimal and path is None
        window = max(1, math.ceil((stall_s or 0.0) / self.control_dt)) if pushing else 0
        axis = goal - start.p
        length = float(np.linalg.norm(axis))
        axis = axis / length if pushing and length > stop_tol_m else None
        depth = float(goal @ axis) - stop_tol_m if axis is not None else math.inf
        anchor = np.empty(3)
        stalled, held = False, 0
        for i in range(n_total):
            imp.target_p[:] = targets[i]
            if sense:
                rot = self._sensor_rot()
                w_tool[:] = self._ft.to_tool(self._ft.contact(self._raw_wrench(), rot))
                f_world = rot @ w_tool[:3]
                f2 = float(f_world @ f_world)
                max_f2 = max(max_f2, f2)
                if f2 > limit2:
                    aborted = True
                    break
                if trace is not None:
                    trace.append(np.concatenate([[d.time], tcp, w_tool]))
                if guard is not None and guard(w_tool, tcp):
                    stopped = True
                    break
                if admittance is not None:
                    imp.target_p += admittance.update(f_world, self.control_dt)
            imp.force_ff[:3] = pushes[i]
            imp.compute()
            mujoco.mj_step(m, d, sub)
            if self.observer is not None:
                self.observer.on_step(self)
            if nominal:
                kin.update()
            if axis is not None and (reached or float(tcp @ axis) > depth):
                reached, held = True, held + 1
                if held > window:  # held at depth for stall_s: a snap has snapped
                    break
                continue
            if i >= n_ramp:
                np.subtract(tcp, goal, out=err)
                if float(err @ err) < tol2:
                    reached = True
                    break
                if window and (i - n_ramp) % window == 0:
                    if i > n_ramp and float(np.linalg.norm(tcp - anchor)) < STALL_M:
                        stalled = True
                        break
                    anchor[:] = tcp
        # hand back to joint control where the arm now is
        self._servo.release_reference()
        q = d.qpos[self._q].copy()
        self._joint_mode.engage()
        d.ctrl[self._act] = q + self._servo.payload_offset()
        self._check()
        return MotionResult(reached, self.time - t0, math.sqrt(max_f2), aborted, stopped, stalled)

    def _jaws(
        self, target: float, approach: float | None = None, contact: float | None = None
    ) -> MotionResult:
        """Drive the jaws to ``target`` (finger travel [m]) and hold (``JawServo.drive``)."""
        t0 = self.time
        closing = self._jaw_servo.closing(target)
        # empty jaws open while the arm settles; a grasp staged in the jaws is loaded at once
        if (closing and not self._jaw_servo.staged()) or self._ft.payload.mass > 0.0:
            self._servo.hold()
        self._jaw_servo.drive(target, approach, self.cfg.gripper.jaw_speed_mps, contact)
        if closing or not self._servo.time_optimal:
            self.wait(GRIP_SETTLE_S)
        else:  # opened: the next move needs the pads clear of the part, not the jaws at rest
            self._jaw_servo.arrive(target, GRIP_SETTLE_S)
        return MotionResult(True, self.time - t0)

    @timed("grasp")
    def grip(
        self, approach_width_m: float | None = None, contact_speed_mps: float | None = None
    ) -> MotionResult:
        """Close the jaws until they stop on the part; the force saturates at the configured grip force.

        The jaws close at the configured speed (``GripperConfig.jaw_speed_mps``); with ``approach_width_m``
        [m] they first move at the gripper's full speed until the pads are that far apart (a skill that knows
        the part's width from CAD closes fast to just outside it), with ``contact_speed_mps`` [m/s] meet the
        part at that speed. A gripper that stops on an object ends the stroke when the jaws stall on it."""
        stroke = self.cfg.gripper.stroke_m
        approach = None if approach_width_m is None else 0.5 * (stroke - approach_width_m)
        return self._jaws(stroke / 2, approach, contact_speed_mps)

    @timed("release")
    def release(self) -> MotionResult:
        """Open the jaws fully."""
        return self._jaws(0.0)

    @timed("wait")
    def wait(self, seconds: float) -> None:
        """Hold the current commands for ``seconds`` [s]."""
        n = max(1, round(seconds / self.control_dt))
        if self.observer is None:
            mujoco.mj_step(self._m, self._d, n * self._sub)
        else:  # the same physics, step by step
            for _ in range(n):
                mujoco.mj_step(self._m, self._d, self._sub)
                self.observer.on_step(self)
        self._check()

    def close(self) -> None:
        self._depth.close()


def _mat2quat(mat: NDArray[np.float64]) -> NDArray[np.float64]:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(mat, dtype=float).ravel())
    return q


__all__ = ["TCP_OFFSET_M", "Cell", "IKError", "MotionResult"]
