"""Seed 002's block placer as a Gymnasium environment, ``jigless/BlockPlace-v0`` (§3.4).

An episode: the first block lies at the structure's place in a 60 cm square; the robot holds the second
block, spawned uniformly in a 2 cm cube 30 cm above the square's centre, its orientation the goal's
perturbed by Euler angles in ±5°, the grasp drawn along the block's ridges and up-axis
(:mod:`jigless.envs.block_grasp`). Every 50 ms (20 Hz) the policy sets six joint velocities (a in [−1, 1] ×
``max_joint_speed``) and the gripper closure in [0, 1]. The episode ends after 3 s (60 steps) or when the
gripper is more than 10 cm from the block.

Observation (what a real cell could give the policy): the joint encoders, the gripper, the time left, the
TCP pose from forward kinematics, the goal pose (the design), and the blocks' poses **as the optical
tracker reports them** (:mod:`jigless.sim.tracker`: noise, one step of latency, dropouts), with the
tracked block's vertex errors to its goal. The simulator's block poses never enter the observation; they
enter the reward (as for every training reward here) and ``info["final"]``, the evaluation.

Reward: the negative of the paper's cost (:mod:`jigless.learning.block_costs`). With ``reward="final"`` the
pose cost comes at the last step, as in the paper; with ``reward="dense"`` (the default) it comes as the
step-by-step change of the same pose cost, so an episode's return is the paper's objective minus a constant
of the start state (potential-based shaping: the same optimal policy, a denser signal).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_grasp import draw_grasp, first_block_cells, grasp_rows
from jigless.errors import ConfigError, IKError
from jigless.learning.block_costs import (
    RELEASE_DISTANCE_M,
    CostWeights,
    acc_cost,
    intermediate_cost,
    pose_cost,
    release_cost,
    vertex_d2,
)
from jigless.planning.ik import ArmIK
from jigless.pose import Pose, quat_angle, quat_mul, quats_to_mats
from jigless.samples.blocks import Block, block
from jigless.sim.block_cell import BlockCell, BlockCellConfig
from jigless.sim.config import CellConfig, GripperConfig
from jigless.sim.robots import ROBOTS
from jigless.sim.structures import (
    TEST_SEED,
    TRAIN_SEED,
    VAL_SEED,
    Placement,
    Structure,
    draw_structures,
)
from jigless.sim.tracker import OpticalTracker, TrackerConfig
from jigless.sim.world import robot_spec

ACTION_LOW = np.array([-1.0] * 6 + [0.0], dtype=np.float32)
ACTION_HIGH = np.ones(7, dtype=np.float32)
"""The action's bounds: six joint velocities as fractions of ``max_joint_speed``, the gripper closure."""
OBS_DIM = 83
"""Length of the observation vector."""
POS_SCALE = 3.0
"""Positions in the observation are scaled by this [1/m] (the work space becomes ~±1)."""
FINE_SCALE = 30.0
"""The tracked block's centre error is also given at this scale [1/m], clipped to ±1 (fine resolution)."""


REST_LIN = 0.01
"""A released block below this speed [m/s] (and :data:`REST_ANG`) rests."""
REST_ANG = 0.1
"""... and below this angular speed [rad/s]."""


@dataclass(frozen=True)
class BlockPlaceConfig:
    """One episode's set-up (the paper's values unless said).

    Attributes:
        cell: the robot cell.
        block: the blocks' name in ``jigless.samples.blocks.BLOCKS`` (used when no structures are given).
        clearance_m: the joint clearance of the drawn structures [m]: 8 mm, the tolerance at which the paper's
            TD3 placer succeeds (1 mm is the tactile case).
        n_structures: how many training structures to draw when none are given.
        area_centre: centre of the 60 cm spawn square of the first block, world (x, y) [m].
        spawn_height_m: height of the second block's spawn cube centre above the table [m].
        spawn_cube_m: side of that cube [m].
        spawn_euler_deg: the orientation perturbation, each Euler angle uniform in ± this [°].
        episode_s: the time limit [s].
        far_m: the episode ends when the TCP is farther than this from the second block's centre [m].
        settle_s: the grasp settles this long at the start [s] (before the first observation).
        rest_s: at the end of an episode whose block was released, the arm stops and the block is simulated
            until it rests (below 1 cm/s and 0.1 rad/s) or for at most this long [s]; the final cost and
            ``info["final"]`` are of that state, and its motion adds to φ_rel. 0: the state at termination,
            which for a dropped block is mid-air (the episode ends as the TCP passes 10 cm from it).
        tracker: the optical tracker's error model.
        weights: the cost's weights.
        reward: "dense" (the pose cost's change each step) or "final" (the pose cost at the end).
    """

    cell: BlockCellConfig = field(default_factory=BlockCellConfig)
    block: str = "sl"
    clearance_m: float = 0.008
    n_structures: int = 10_000
    area_centre: tuple[float, float] = (0.45, 0.0)
    spawn_height_m: float = 0.30
    spawn_cube_m: float = 0.02
    spawn_euler_deg: float = 5.0
    episode_s: float = 3.0
    far_m: float = 0.10
    settle_s: float = 0.05
    rest_s: float = 1.0
    tracker: TrackerConfig = field(default_factory=TrackerConfig)
    weights: CostWeights = field(default_factory=CostWeights)
    reward: Literal["dense", "final"] = "dense"

    def __post_init__(self) -> None:
        if self.reward not in ("dense", "final"):
            raise ConfigError(f"reward must be 'dense' or 'final', got {self.reward!r}")
        if self.episode_s <= 0 or self.far_m <= 0:
            raise ConfigError("episode_s and far_m must be > 0")

    @property
    def steps(self) -> int:
        """Control steps of a full episode [-] (60)."""
        return round(self.episode_s * self.cell.control_hz)


def graspable(blk: Block, stroke_m: float) -> Callable[[Placement], bool]:
    """The predicate "the gripper (``stroke_m`` [m]) can hold block 2 from above in this placement's goal
    orientation and let go of it there, its fingers clear of block 1"
    (:func:`~jigless.envs.block_grasp.grasp_rows`): structures are drawn with it, since an episode starts
    with the block in the hand at the goal orientation."""

    def keep(p: Placement) -> bool:
        rot = np.asarray(p.rotation, dtype=float)
        return bool(grasp_rows(blk, rot, stroke_m, first_block_cells(blk, blk, p)))

    return keep


def task_structures(
    n: int, seed: int, config: BlockPlaceConfig | None = None, exclude: Sequence[Structure] = ()
) -> list[Structure]:
    """``n`` structures of the configured block and clearance that the task can start from, drawn from
    ``seed`` (uniform over the stable placements the gripper can hold), none equal to one in ``exclude``.
    Training uses :data:`~jigless.sim.structures.TRAIN_SEED`, the test set
    :data:`~jigless.sim.structures.TEST_SEED` excluding the training set (:func:`train_test_structures`)."""
    c = config or BlockPlaceConfig()
    blk = block(c.block).with_clearance(c.clearance_m)
    keep = graspable(blk, GripperConfig().stroke_m)
    return draw_structures(n, seed, block=c.block, clearance_m=c.clearance_m, exclude=exclude, keep=keep)


def train_test_structures(
    config: BlockPlaceConfig | None = None, n_train: int = 10_000, n_test: int = 1_000
) -> tuple[list[Structure], list[Structure]]:
    """The training set (10 000) and the disjoint test set (1 000) of the paper's protocol."""
    train = task_structures(n_train, TRAIN_SEED, config)
    return train, task_structures(n_test, TEST_SEED, config, exclude=train)


def validation_structures(
    config: BlockPlaceConfig | None = None, n: int = 200, exclude: Sequence[Structure] = ()
) -> list[Structure]:
    """``n`` validation structures (:data:`~jigless.sim.structures.VAL_SEED`) for the evaluations during
    training, none equal to one in ``exclude`` (pass the training and the test sets)."""
    return task_structures(n, VAL_SEED, config, exclude=exclude)


def _rot6(mat: NDArray[np.float64]) -> NDArray[np.float64]:
    """The first two columns of a rotation matrix (3, 3), one after the other: a continuous 6-D code."""
    return mat[:, :2].T.ravel()


def _euler_quat(r: NDArray[np.float64]) -> NDArray[np.float64]:
    q = np.array([1.0, 0.0, 0.0, 0.0])
    for axis, a in enumerate(r):
        e = np.zeros(4)
        e[0], e[1 + axis] = math.cos(0.5 * a), math.sin(0.5 * a)
        q = quat_mul(q, e)
    return q


class BlockPlaceEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """Place the held block onto the first one in the structure's goal configuration (see the module)."""

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (Gymnasium's class attribute)

    def __init__(
        self, structures: Sequence[Structure] | None = None, config: BlockPlaceConfig | None = None
    ) -> None:
        self.cfg = c = config or BlockPlaceConfig()
        if structures is None:
            structures = task_structures(c.n_structures, TRAIN_SEED, c)
        if not structures:
            raise ConfigError("BlockPlace-v0 needs at least one structure")
        kinds = {(s.block, round(s.clearance_m, 9)) for s in structures}
        if len(kinds) != 1:
            raise ConfigError(f"structures mix blocks or clearances: {sorted(kinds)}")
        self.structures = list(structures)
        s0 = self.structures[0]
        self.block: Block = block(s0.block).with_clearance(s0.clearance_m)
        self.cell = BlockCell(self.block, c.cell)
        self.tracker = OpticalTracker(2, c.tracker)
        cell_cfg = CellConfig(robot=c.cell.robot)
        keep = graspable(self.block, GripperConfig().stroke_m)
        bad = [i for i, s in enumerate(self.structures) if not keep(s.placement)]
        if bad:
            raise ConfigError(
                f"{len(bad)} structures (first: #{bad[0]}) put block 2 in an orientation the gripper cannot "
                "hold from above; draw them with jigless.envs.block_place.task_structures"
            )
        self._ik = ArmIK(robot_spec(cell_cfg).compile(), self.cell.dof)
        self._home = np.asarray(ROBOTS[c.cell.robot].home_q, dtype=float)
        self._centre3 = np.array([*c.area_centre, 0.0])
        self._verts = self.block.vertices()
        self.action_space = gym.spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        # a step gains at most the whole pose cost (φ_pose ∈ [0, 1]); φ_acc (eq. 3) has no upper clip
        self.reward_range = (-math.inf, self.cfg.weights.pose)
        self._t = 0
        self._structure = s0
        self._goals: tuple[Pose, Pose] = (Pose(), Pose())
        self._goal_verts = np.zeros((2, 8, 3))
        self._goal_rot6 = np.zeros(6)
        self._phi_pose = 0.0
        self._sum_phi_i = 0.0
        self._ee_vel = np.zeros(6)
        self._grip_cmd = 1.0
        self._done = True

    # ---- the Gymnasium interface --------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        rng = self.np_random
        opts = options or {}
        i = int(opts["structure"]) if "structure" in opts else int(rng.integers(len(self.structures)))
        if not 0 <= i < len(self.structures):
            raise ConfigError(f"structure index {i} outside 0..{len(self.structures) - 1}")
        self._structure = s = self.structures[i]
        c = self.cfg
        first = s.first_pose(c.area_centre)
        goal2 = s.second_goal(c.area_centre)
        self._goals = (first, goal2)
        self._goal_verts = np.stack([g.apply(self._verts) for g in self._goals])
        self._goal_rot6 = _rot6(goal2.rotation)
        spawn_p = np.array([*c.area_centre, c.spawn_height_m]) + rng.uniform(-0.5, 0.5, 3) * c.spawn_cube_m
        euler = np.radians(rng.uniform(-c.spawn_euler_deg, c.spawn_euler_deg, 3))
        spawn = Pose.from_arrays(spawn_p, quat_mul(goal2.quat, _euler_quat(euler)))
        rotation = np.asarray(s.placement.rotation, dtype=float)
        obstacles = first_block_cells(self.block, self.block, s.placement)
        grasp, width = draw_grasp(self.block, rotation, 2.0 * self.cell.half_open, rng, obstacles)
        try:
            q = self._ik.solve(spawn @ grasp, self._home)
        except IKError as e:
            raise ConfigError(f"structure {i}: the spawn grasp is out of reach ({e})") from e
        self.cell.set_state(q, (first, spawn), width)
        self.cell.settle(c.settle_s)
        pos, quat = self.cell.block_poses()
        self.tracker.reset(pos, quat, rng)
        self._t, self._sum_phi_i, self._grip_cmd, self._done = 0, 0.0, 1.0, False
        self._ee_vel = self.cell.tcp_velocity()
        self._phi_pose = self._pose_cost(pos, quat)
        return self._obs(), {"structure": i}

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        if self._done:
            raise gym.error.ResetNeeded("call reset() before step()")
        c, w = self.cfg, self.cfg.weights
        a = np.clip(np.asarray(action, dtype=float), ACTION_LOW, ACTION_HIGH)
        self._grip_cmd = float(a[6])
        self.cell.step(a[:6] * c.cell.max_joint_speed, self._grip_cmd)
        self._t += 1
        pos, quat = self.cell.block_poses()
        self.tracker.observe(pos, quat)
        v_lin, v_ang = self.cell.block_velocity(1)
        ee = self.cell.tcp_velocity()
        phi_i = intermediate_cost(
            release_cost(self.cell.finger_distance(1), v_lin, v_ang, w), acc_cost(ee, self._ee_vel, w), w
        )
        self._ee_vel = ee
        self._sum_phi_i += phi_i
        phi_pose = self._pose_cost(pos, quat)
        tcp, _ = self.cell.tcp()
        terminated = self._t >= c.steps or float(np.linalg.norm(tcp - pos[1])) > c.far_m
        if terminated and c.rest_s > 0 and self.cell.finger_distance(1) > RELEASE_DISTANCE_M:
            rest_phi, pos, quat = self._rest()
            phi_i += rest_phi
            self._sum_phi_i += rest_phi
            phi_pose = self._pose_cost(pos, quat)
        reward = -phi_i / c.steps
        if c.reward == "dense":
            reward -= w.pose * (phi_pose - self._phi_pose)
        elif terminated:
            reward -= w.pose * phi_pose
        self._phi_pose = phi_pose
        info: dict[str, Any] = {}
        if terminated:
            self._done = True
            info["final"] = self._final(pos, quat, phi_pose)
            info["is_success"] = info["final"]["position_error_m"] < 0.008
        return self._obs(), float(reward), terminated, False, info

    # ---- internals ----------------------------------------------------------------------------------
    def _rest(self) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
        """Hold the arm still until the released block rests (or ``rest_s``): (its α_rel·φ_rel summed over
        those steps, the blocks' positions, quaternions)."""
        w, hold = self.cfg.weights, np.zeros(6)
        phi = 0.0
        for _ in range(max(1, round(self.cfg.rest_s * self.cfg.cell.control_hz))):
            self.cell.step(hold, self._grip_cmd)
            v_lin, v_ang = self.cell.block_velocity(1)
            phi += w.release * release_cost(self.cell.finger_distance(1), v_lin, v_ang, w)
            if float(v_lin @ v_lin) < REST_LIN**2 and float(v_ang @ v_ang) < REST_ANG**2:
                break
        pos, quat = self.cell.block_poses()
        return phi, pos, quat

    def _pose_cost(self, pos: NDArray[np.float64], quat: NDArray[np.float64]) -> float:
        verts = np.einsum("kij,vj->kvi", quats_to_mats(quat), self._verts) + pos[:, None, :]
        return pose_cost([vertex_d2(verts[k], self._goal_verts[k]) for k in range(2)], self.cfg.weights)

    def _final(
        self, pos: NDArray[np.float64], quat: NDArray[np.float64], phi_pose: float
    ) -> dict[str, float]:
        first, goal2 = self._goals
        w = self.cfg.weights
        return {
            "cost": w.pose * phi_pose + self._sum_phi_i / self.cfg.steps,
            "pose_cost": phi_pose,
            "position_error_m": float(np.linalg.norm(pos[1] - goal2.p)),
            "lateral_error_m": float(np.hypot(*(pos[1, :2] - goal2.p[:2]))),
            "height_error_m": float(pos[1, 2] - goal2.p[2]),
            "orientation_error_deg": math.degrees(quat_angle(quat[1], goal2.quat)),
            "first_block_displacement_m": float(np.linalg.norm(pos[0] - first.p)),
            "steps": float(self._t),
        }

    def _obs(self) -> NDArray[np.float32]:
        c = self.cfg
        q, qd = self.cell.joint_state()
        tcp, rot = self.cell.tcp()
        pos, quat, valid = self.tracker.reading()
        goal2 = self._goals[1]
        mats = quats_to_mats(quat)
        tracked2 = self._verts @ mats[1].T + pos[1]
        err = goal2.p - pos[1]
        parts = [
            (q - self._home) / math.pi,
            qd / c.cell.max_joint_speed,
            [self.cell.finger_opening() / (2.0 * self.cell.half_open), self._grip_cmd, self._t / c.steps],
            (tcp - self._centre3) * POS_SCALE,
            rot[:, :2].T.ravel(),
            (pos[0] - self._centre3) * POS_SCALE,
            _rot6(mats[0]),
            (pos[1] - self._centre3) * POS_SCALE,
            _rot6(mats[1]),
            valid.astype(float),
            (goal2.p - self._centre3) * POS_SCALE,
            self._goal_rot6,
            ((self._goal_verts[1] - tracked2) * POS_SCALE).ravel(),
            (tcp - pos[1]) * POS_SCALE,
            np.clip(err * FINE_SCALE, -1.0, 1.0),
        ]
        return np.concatenate([np.asarray(p, dtype=float).ravel() for p in parts]).astype(np.float32)


__all__ = [
    "OBS_DIM",
    "BlockPlaceConfig",
    "BlockPlaceEnv",
    "graspable",
    "task_structures",
    "train_test_structures",
    "validation_structures",
]
