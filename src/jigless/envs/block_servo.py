"""An observation-only servo for ``jigless/BlockPlace-v0``: a hand-written placer that is not learned.

It reads only the environment's observation vector (:mod:`jigless.envs.block_place`: the joint encoders,
the tracked blocks' poses and the goal), never the simulator, so it respects the oracle wall: with the
tracker blind it fails. Each call turns one observation into one action: it drives the tracked block's
centre towards the goal with a Jacobian of its own kinematic model of the arm (the joint angles from the
observation), turns it towards the goal orientation, first to a point :data:`APPROACH_M` above the goal,
then — once the block is over the goal and turned (:data:`ALIGN_M`, :data:`ALIGN_DEG`) — straight down,
releases when the tracked centre is within :data:`RELEASE_M` of the goal and then backs off upwards.
(Driving the centre straight at the goal swept the block through the first one: on 40 development
episodes the first block moved 35 mm on average and 43 % of the placements were within 8 mm.)

It is the baseline placer of the design-tool bridge's builds (``placer="servo"``) and the oracle-wall test's
controller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_place import POS_SCALE, BlockPlaceConfig
from jigless.sim.config import CellConfig
from jigless.sim.robots import ROBOTS
from jigless.sim.world import robot_spec

RELEASE_M = 0.0008
"""The servo opens the gripper when the tracked block's centre is this close to its goal [m]."""
GAIN_POS = 2.5
"""Proportional gain of the block's centre velocity on its position error [1/s]."""
MAX_SPEED_M_S = 0.25
"""Per-axis limit of the commanded linear velocity [m/s]."""
GAIN_ROT = 2.0
"""Proportional gain of the angular velocity on the orientation error [1/s]."""
BACK_OFF_M_S = 0.15
"""Upward velocity after the release [m/s]."""
APPROACH_M = 0.04
"""The servo first brings the block's centre this far above its goal [m]..."""
ALIGN_M = 0.002
"""... until its horizontal error is below this [m] and its height error below :data:`APPROACH_TOL_M`..."""
APPROACH_TOL_M = 0.01
"""(the height tolerance of the approach point [m])..."""
ALIGN_DEG = 1.5
"""... and its orientation error below this [°]; then it descends."""

SLICE_BLOCK_POS = slice(33, 36)
SLICE_BLOCK_ROT = slice(36, 42)
SLICE_GOAL_POS = slice(44, 47)
SLICE_GOAL_ROT = slice(47, 53)
"""Where the tracked second block and its goal lie in the observation (:mod:`jigless.envs.block_place`)."""


def rot_from_6d(r6: NDArray[np.floating]) -> NDArray[np.float64]:
    """The rotation matrix (3, 3) of the observation's 6-D code (its first two columns, one after the
    other; the third is their cross product)."""
    a, b = np.asarray(r6[:3], dtype=float), np.asarray(r6[3:6], dtype=float)
    return np.column_stack([a, b, np.cross(a, b)])


def rot_log(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rotation vector (axis × angle [rad]) of the rotation matrix ``r`` (3, 3)."""
    c = float(np.clip((np.trace(r) - 1.0) / 2.0, -1.0, 1.0))
    th = math.acos(c)
    if th < 1e-9:
        return np.zeros(3)
    return th / (2.0 * math.sin(th)) * np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])


class Servo:
    """The servo placer; one instance per episode (it remembers that it has released).

    Args:
        area_centre: the environment's ``BlockPlaceConfig.area_centre`` (x, y) [m]: the observation's
            positions are relative to it.
        robot: the robot's name in :data:`jigless.sim.robots.ROBOTS` (the environment's
            ``BlockCellConfig.robot``).
    """

    def __init__(
        self, area_centre: Sequence[float] = BlockPlaceConfig().area_centre, robot: str = "ur5e"
    ) -> None:
        self.model = robot_spec(CellConfig(robot=robot)).compile()
        self.data = mujoco.MjData(self.model)
        self.home = np.asarray(ROBOTS[robot].home_q, dtype=float)
        self.site = self.model.site("tcp").id
        self.centre = np.array([float(area_centre[0]), float(area_centre[1]), 0.0])
        self.released = False
        self.descending = False
        self._jp = np.zeros((3, self.model.nv))
        self._jr = np.zeros((3, self.model.nv))

    def __call__(self, obs: NDArray[np.floating]) -> NDArray[np.float32]:
        """The action (7,): six joint velocities as fractions of the maximum, the gripper closure."""
        o = np.asarray(obs, dtype=float)
        self.data.qpos[:6] = o[:6] * math.pi + self.home
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        mujoco.mj_jacSite(self.model, self.data, self._jp, self._jr, self.site)
        block = o[SLICE_BLOCK_POS] / POS_SCALE + self.centre
        goal = o[SLICE_GOAL_POS] / POS_SCALE + self.centre
        err = goal - block
        if self.released or np.linalg.norm(err) < RELEASE_M:
            self.released = True
            v, w, grip = np.array([0.0, 0.0, BACK_OFF_M_S]), np.zeros(3), 0.0
        else:
            r_block, r_goal = rot_from_6d(o[SLICE_BLOCK_ROT]), rot_from_6d(o[SLICE_GOAL_ROT])
            rot_err = rot_log(r_goal @ r_block.T)
            if not self.descending:
                err = err + np.array([0.0, 0.0, APPROACH_M])
                self.descending = bool(
                    np.hypot(err[0], err[1]) < ALIGN_M
                    and abs(err[2]) < APPROACH_TOL_M
                    and np.linalg.norm(rot_err) < math.radians(ALIGN_DEG)
                )
            v = np.clip(GAIN_POS * err, -MAX_SPEED_M_S, MAX_SPEED_M_S)
            w, grip = GAIN_ROT * rot_err, 1.0
        j = np.vstack([self._jp[:, :6], self._jr[:, :6]])
        qd = np.linalg.lstsq(j, np.concatenate([v, w]), rcond=None)[0]
        return np.append(np.clip(qd, -1.0, 1.0), grip).astype(np.float32)


__all__ = [
    "ALIGN_DEG",
    "ALIGN_M",
    "APPROACH_M",
    "RELEASE_M",
    "SLICE_BLOCK_POS",
    "SLICE_BLOCK_ROT",
    "SLICE_GOAL_POS",
    "SLICE_GOAL_ROT",
    "Servo",
    "rot_from_6d",
    "rot_log",
]
