"""Seed 002's tactile joining task as a Gymnasium environment, ``jigless/BlockJoin-v0`` (§3.5–3.6).

The last centimetres of a placement, at the paper's ~1 mm precision: two SL-blocks with a 1 mm total joint
clearance; the robot holds the second block (a drawn grasp, as in :mod:`jigless.envs.block_place`) above
its goal, its lowest point :attr:`BlockJoinConfig.lift_m` above everything it must slide past, shifted
sideways by up to ±4 mm per axis and turned by up to ±2° about the vertical. Every 1/15 s (the paper's
15 Hz) the controller commands the TCP's Cartesian velocity (vx, vy, vz, ωz) as fractions of
:attr:`~BlockJoinConfig.speed_m_s` and :attr:`~BlockJoinConfig.yaw_rate_rad_s` and whether to release;
the cell's controller holds the TCP's tilt and resolves the twist to joint velocities through the arm's
Jacobian at the encoder angles (what a robot's ``speedl`` does). The episode ends at the release or after
:attr:`~BlockJoinConfig.episode_s` (then the block is released where it is).

Observation (a dict, what a real cell gives): ``tactile`` — the two fingers' DIGIT-like images
(:mod:`jigless.sim.tactile`), ``robot`` — the TCP's position relative to the held block's goal [m], its yaw
relative to the start [rad] and the jaw opening [m]; ``blocks`` — the optical tracker's readings
(:mod:`jigless.sim.tracker`: noise, latency, dropouts) of the held block's position error to its goal [m]
and rotation error (rotation vector, [rad]) and of the first block's displacement from its design pose [m].
The simulator's poses enter only ``info["final"]``, the evaluation: *joined* — after the release the block
rests within 0.5 mm of its goal height, 1.5 mm sideways (the joint's 1 mm clearance on both axes) and 2°
(what that clearance lets a 25–50 mm block turn), the first block moved < 1 mm; *jammed* — not joined and,
when released, held above its seat by more than 0.5 mm (stuck on the first block).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, SupportsFloat

import gymnasium as gym
import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_grasp import draw_grasp, first_block_cells
from jigless.envs.block_place import BlockPlaceConfig, graspable, task_structures
from jigless.envs.block_servo import rot_log
from jigless.errors import ConfigError, IKError
from jigless.planning.ik import ArmIK
from jigless.pose import Pose, axis_angle_quat, quat_angle, quats_to_mats
from jigless.samples.blocks import Block, block
from jigless.sim.block_cell import BlockCell, BlockCellConfig
from jigless.sim.config import CellConfig, GripperConfig
from jigless.sim.robots import ROBOTS
from jigless.sim.structures import TRAIN_SEED, Structure
from jigless.sim.tactile import TactileConfig
from jigless.sim.tracker import OpticalTracker, TrackerConfig
from jigless.sim.world import robot_spec

ROBOT_CHANNELS = ("tcp_dx", "tcp_dy", "tcp_dz", "tcp_yaw", "opening")
BLOCK_CHANNELS = ("b_dx", "b_dy", "b_dz", "b_rx", "b_ry", "b_rz", "a_dx", "a_dy", "a_dz")
"""The names of the ``robot`` and ``blocks`` observation channels (m and rad)."""
ACTION_DIM = 5
"""vx, vy, vz, ωz in [−1, 1] and the release in [0, 1] (> 0.5 releases)."""
ACTION_LOW = np.array([-1.0] * 4 + [0.0], dtype=np.float32)
ACTION_HIGH = np.ones(ACTION_DIM, dtype=np.float32)
REACH_M = (0.30, 0.70)
"""The joining's structures put block 2's goal this far from the robot's base, horizontally [m]."""
FIRST_MOVED_M = 0.001
"""A joining that moves the first block farther than this fails [m]."""


def _join_cell() -> BlockCellConfig:
    return BlockCellConfig(control_hz=15.0, timestep_s=1.0 / 450.0, tactile=TactileConfig())


@dataclass(frozen=True)
class BlockJoinConfig:
    """One joining's set-up.

    Attributes:
        cell: the cell (15 Hz control, 30 physics steps each, the tactile sensors on).
        block: the blocks' registry name; clearance_m: their total joint clearance [m] (1 mm).
        area_centre: centre of the area block 1 lies in, world (x, y) [m].
        lift_m: at the start the held block's lowest point is this far above the top of every part of the
            first block it could meet [m].
        start_xy_m: the start's sideways error, each axis uniform in ± this [m].
        start_yaw_deg: the start's error about the vertical, uniform in ± this [°].
        episode_s: the time limit [s].
        speed_m_s: TCP speed of a full action per axis [m/s]; yaw_rate_rad_s: of the yaw action [rad/s].
        tilt_gain: the tilt hold's proportional gain [1/s].
        settle_s: the grasp settles this long before the first observation [s].
        rest_s: after the release the arm backs off and the block rests at most this long [s].
        tracker: the optical tracker's error model.
        seat_tol_m, lateral_tol_m, yaw_tol_deg: the tolerances of a joining [m, m, °].
    """

    cell: BlockCellConfig = field(default_factory=_join_cell)
    block: str = "sl"
    clearance_m: float = 0.001
    area_centre: tuple[float, float] = (0.45, 0.0)
    lift_m: float = 0.002
    start_xy_m: float = 0.004
    start_yaw_deg: float = 2.0
    episode_s: float = 10.0
    speed_m_s: float = 0.02
    yaw_rate_rad_s: float = 0.1
    tilt_gain: float = 2.0
    settle_s: float = 0.2
    rest_s: float = 1.0
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    seat_tol_m: float = 0.0005
    lateral_tol_m: float = 0.0015
    yaw_tol_deg: float = 2.0

    def __post_init__(self) -> None:
        if self.cell.tactile is None:
            raise ConfigError("the joining task needs the tactile sensors (BlockCellConfig.tactile)")
        if min(self.episode_s, self.speed_m_s, self.yaw_rate_rad_s, self.clearance_m) <= 0:
            raise ConfigError("episode_s, speed_m_s, yaw_rate_rad_s and clearance_m must be > 0")
        if min(self.lift_m, self.start_xy_m, self.start_yaw_deg, self.rest_s) < 0:
            raise ConfigError("lift_m, start_xy_m, start_yaw_deg and rest_s must be >= 0")

    @property
    def steps(self) -> int:
        """Control steps of a full episode [-]."""
        return round(self.episode_s * self.cell.control_hz)

    def joined(self, height_m: float, lateral_m: float, angle_deg: float, first_moved_m: float) -> bool:
        """Whether a resting block 2 with these errors to its goal (height [m], sideways [m], angle [°]) is
        joined, block 1 having moved ``first_moved_m`` [m]: the tolerances above and :data:`FIRST_MOVED_M`."""
        return (
            abs(height_m) < self.seat_tol_m
            and lateral_m < self.lateral_tol_m
            and angle_deg < self.yaw_tol_deg
            and first_moved_m < FIRST_MOVED_M
        )


def join_structures(
    n: int, seed: int, config: BlockJoinConfig | None = None, exclude: Sequence[Structure] = ()
) -> list[Structure]:
    """``n`` joining structures (the configured block at the configured clearance, the gripper able to hold
    block 2 at its goal orientation, block 2's goal within :data:`REACH_M` of the robot's base horizontally:
    the joining starts a few millimetres above the table, which the arm cannot reach near its base),
    drawn from ``seed``, none equal to one in ``exclude``."""
    c = config or BlockJoinConfig()
    base = np.asarray(ROBOTS[c.cell.robot].base_pos, dtype=float)[:2]
    place = BlockPlaceConfig(block=c.block, clearance_m=c.clearance_m)

    def reachable(s: Structure) -> bool:
        r = float(np.linalg.norm(s.second_goal(c.area_centre).p[:2] - base))
        return REACH_M[0] <= r <= REACH_M[1]

    out: list[Structure] = []
    for k in range(1, 5):  # the draw is a prefix-stable sequence: draw more until n are reachable
        out = [s for s in task_structures(3 * k * n, seed, place, exclude) if reachable(s)][:n]
        if len(out) == n:
            return out
    raise ConfigError(f"fewer than {n} reachable joining structures in {12 * n} draws of seed {seed}")


def box_sets(blk: Block, s: Structure) -> tuple[NDArray[np.float64], ...]:
    """The two blocks' boxes in block 1's frame with block 2 at its goal: (centres_1 (n, 3), halves_1,
    centres_2 (n, 3), halves_2) [m]. The placements turn the blocks by quarter turns, so the boxes stay
    aligned with block 1's axes (what the contact penalty and the start's lift use)."""
    c1, h1 = blk.boxes()
    rel = s.placement.relative_pose(blk, blk)
    r = np.round(rel.rotation, 9)
    return c1, h1, c1 @ r.T + rel.p, h1 @ np.abs(r).T


def engagement_m(blk: Block, s: Structure, slack_m: float) -> float:
    """How far block 2 must slide down beside block 1 to reach its goal [m]: the largest height by which a
    box of block 1 rises above the bottom of a box of block 2 whose footprint it meets when block 2 is
    displaced sideways by up to ``slack_m`` (0 for a block that simply rests on top)."""
    c1, h1, c2, h2 = box_sets(blk, s)
    near = np.all(np.abs(c1[:, None, :2] - c2[None, :, :2]) < h1[:, None, :2] + h2[None, :, :2] + slack_m, -1)
    rise = (c1[:, None, 2] + h1[:, None, 2]) - (c2[None, :, 2] - h2[None, :, 2])
    return float(max(0.0, np.max(np.where(near, rise, 0.0))))


class BlockJoinEnv(gym.Env[dict[str, NDArray[Any]], NDArray[np.float32]]):
    """Join the held block onto the first one at 1 mm clearance (see the module)."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (Gymnasium's class attribute)

    def __init__(
        self, structures: Sequence[Structure] | None = None, config: BlockJoinConfig | None = None
    ) -> None:
        self.cfg = c = config or BlockJoinConfig()
        self.structures = list(structures) if structures is not None else join_structures(200, TRAIN_SEED, c)
        if not self.structures:
            raise ConfigError("BlockJoin-v0 needs at least one structure")
        kinds = {(s.block, round(s.clearance_m, 9)) for s in self.structures}
        if len(kinds) != 1:
            raise ConfigError(f"structures mix blocks or clearances: {sorted(kinds)}")
        s0 = self.structures[0]
        self.block: Block = block(s0.block).with_clearance(s0.clearance_m)
        keep = graspable(self.block, GripperConfig().stroke_m)
        bad = [i for i, s in enumerate(self.structures) if not keep(s.placement)]
        if bad:
            raise ConfigError(
                f"{len(bad)} structures (first: #{bad[0]}) cannot start with block 2 in the hand"
            )
        self.cell = BlockCell(self.block, c.cell)
        self.tracker = OpticalTracker(2, c.tracker)
        self._ik = ArmIK(robot_spec(CellConfig(robot=c.cell.robot)).compile(), self.cell.dof)
        self._home = np.asarray(ROBOTS[c.cell.robot].home_q, dtype=float)
        shape = self.cell.tactile_images().shape
        self.action_space = gym.spaces.Box(ACTION_LOW, ACTION_HIGH)
        self.observation_space = gym.spaces.Dict(  # type: ignore[assignment]
            {
                "tactile": gym.spaces.Box(0, 255, shape=shape, dtype=np.uint8),
                "robot": gym.spaces.Box(-np.inf, np.inf, shape=(len(ROBOT_CHANNELS),), dtype=np.float32),
                "blocks": gym.spaces.Box(-np.inf, np.inf, shape=(len(BLOCK_CHANNELS),), dtype=np.float32),
            }
        )
        self.reward_range = (-math.inf, 0.0)  # minus the held block's distance to its goal [m]
        self._rng_sensor = np.random.default_rng(0)
        self._jp = np.zeros((3, self.cell.model.nv))
        self._jr = np.zeros((3, self.cell.model.nv))
        self._goals: tuple[Pose, Pose] = (Pose(), Pose())
        self._tcp0 = np.eye(3)
        self._t = 0
        self._done = True
        self.structure_index = 0

    # ---- the Gymnasium interface --------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, NDArray[Any]], dict[str, Any]]:
        super().reset(seed=seed)
        rng, c = self.np_random, self.cfg
        opts = options or {}
        i = int(opts["structure"]) if "structure" in opts else int(rng.integers(len(self.structures)))
        if not 0 <= i < len(self.structures):
            raise ConfigError(f"structure index {i} outside 0..{len(self.structures) - 1}")
        self.structure_index = i
        s = self.structures[i]
        first, goal = s.first_pose(c.area_centre), s.second_goal(c.area_centre)
        self._goals = (first, goal)
        lift = engagement_m(self.block, s, c.start_xy_m * math.sqrt(2.0) + c.clearance_m) + c.lift_m
        dxy = rng.uniform(-c.start_xy_m, c.start_xy_m, 2)
        yaw = math.radians(float(rng.uniform(-c.start_yaw_deg, c.start_yaw_deg)))
        start = Pose.from_arrays(
            goal.p + np.array([dxy[0], dxy[1], lift]),
            (Pose.from_arrays(np.zeros(3), axis_angle_quat((0.0, 0.0, 1.0), yaw)) @ goal).quat,
        )
        rotation = np.asarray(s.placement.rotation, dtype=float)
        obstacles = first_block_cells(self.block, self.block, s.placement)
        grasp, width = draw_grasp(self.block, rotation, 2.0 * self.cell.half_open, rng, obstacles)
        try:
            q = self._ik.solve(start @ grasp, self._home)
        except IKError as e:
            raise ConfigError(f"structure {i}: the start grasp is out of reach ({e})") from e
        self.cell.set_state(q, (first, start), width)
        self.cell.settle(c.settle_s)
        self._rng_sensor = np.random.default_rng(int(rng.integers(2**63)))
        pos, quat = self.cell.block_poses()
        self.tracker.reset(pos, quat, self._rng_sensor)
        self._tcp0 = self.cell.tcp()[1]
        self._t, self._done = 0, False
        return self._obs(), {"structure": i, "lift_m": lift}

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[dict[str, NDArray[Any]], SupportsFloat, bool, bool, dict[str, Any]]:
        if self._done:
            raise gym.error.ResetNeeded("call reset() before step()")
        c = self.cfg
        a = np.clip(np.asarray(action, dtype=float), ACTION_LOW, ACTION_HIGH)
        release = bool(a[4] > 0.5)
        if not release:
            self.cell.step(self._joint_velocity(a[:4]), 1.0)
            self._t += 1
            pos, quat = self.cell.block_poses()
            self.tracker.observe(pos, quat)
        truncated = not release and self._t >= c.steps
        info: dict[str, Any] = {}
        if release or truncated:
            self._done = True
            info["final"] = self._release()
            info["is_success"] = info["final"]["joined"]
        reward = -self._error_now()
        return self._obs(), reward, release, truncated, info

    # ---- internals ----------------------------------------------------------------------------------
    def _joint_velocity(self, a: NDArray[np.float64]) -> NDArray[np.float64]:
        """The joint velocities [rad/s] that give the TCP the commanded twist (tilt held)."""
        c, cell = self.cfg, self.cell
        mujoco.mj_jacSite(cell.model, cell.data, self._jp, self._jr, cell.tcp_site)
        rot = cell.tcp()[1]
        tilt = rot_log(self._tcp0 @ rot.T)
        w = np.array([c.tilt_gain * tilt[0], c.tilt_gain * tilt[1], a[3] * c.yaw_rate_rad_s])
        j = np.vstack([self._jp[:, cell.arm_dofadr], self._jr[:, cell.arm_dofadr]])
        qd = np.linalg.lstsq(j, np.concatenate([a[:3] * c.speed_m_s, w]), rcond=None)[0]
        return np.clip(qd, -c.cell.max_joint_speed, c.cell.max_joint_speed)

    def _error_now(self) -> float:
        pos, _ = self.cell.block_poses()
        return float(np.linalg.norm(pos[1] - self._goals[1].p))

    def _release(self) -> dict[str, Any]:
        """Open the jaws, back off upwards, let the block rest; the evaluation (simulator truth)."""
        c, cell = self.cfg, self.cell
        first, goal = self._goals
        pos, quat = cell.block_poses()
        held_height = float(pos[1, 2] - goal.p[2])
        zero = np.zeros(4)
        for _ in range(max(1, round(0.3 * c.cell.control_hz))):
            cell.step(self._joint_velocity(zero), 0.0)
        up = np.array([0.0, 0.0, 1.0, 0.0])
        for _ in range(max(1, round(c.rest_s * c.cell.control_hz))):
            cell.step(self._joint_velocity(up), 0.0)
        pos, quat = cell.block_poses()
        err = pos[1] - goal.p
        lateral, height = float(np.hypot(err[0], err[1])), float(err[2])
        ang = math.degrees(quat_angle(quat[1], goal.quat))
        moved = float(np.linalg.norm(pos[0] - first.p))
        joined = c.joined(height, lateral, ang, moved)
        return {
            "joined": bool(joined),
            "jammed": bool(not joined and held_height > c.seat_tol_m),
            "position_error_m": float(np.linalg.norm(err)),
            "lateral_error_m": lateral,
            "height_error_m": height,
            "held_height_error_m": held_height,
            "orientation_error_deg": ang,
            "first_block_displacement_m": moved,
            "time_s": self._t / c.cell.control_hz,
            "steps": self._t,
        }

    def _obs(self) -> dict[str, NDArray[Any]]:
        cell = self.cell
        first, goal = self._goals
        tcp, rot = cell.tcp()
        yaw = rot_log(rot @ self._tcp0.T)[2]
        robot = np.array([*(tcp - goal.p), yaw, cell.finger_opening()], dtype=np.float32)
        pos, quat, _ = self.tracker.reading()
        mats = quats_to_mats(quat)
        rot_err = rot_log(goal.rotation @ mats[1].T)
        blocks = np.concatenate([pos[1] - goal.p, rot_err, pos[0] - first.p]).astype(np.float32)
        return {"tactile": cell.tactile_images(self._rng_sensor), "robot": robot, "blocks": blocks}


__all__ = [
    "ACTION_DIM",
    "BLOCK_CHANNELS",
    "ROBOT_CHANNELS",
    "BlockJoinConfig",
    "BlockJoinEnv",
    "box_sets",
    "engagement_m",
    "join_structures",
]
