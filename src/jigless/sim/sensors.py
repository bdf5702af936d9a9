"""Sensor readings as plain values: depth images with intrinsics, and wrenches."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from jigless.pose import Pose


@dataclass(frozen=True)
class DepthImage:
    """A depth image from the wrist camera.

    Attributes:
        depth: (H, W) depth along the optical axis [m]; row 0 is the top of the image.
        fx, fy, cx, cy: pinhole intrinsics [px].
        camera_pose: camera frame in the world (x right, y up, looking along −z), from the robot's kinematics.
    """

    depth: NDArray[np.float32]
    fx: float
    fy: float
    cx: float
    cy: float
    camera_pose: Pose

    def points_world(self) -> NDArray[np.float64]:
        """Back-projected points (H·W, 3) in the world frame [m]."""
        h, w = self.depth.shape
        u, v = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
        z = self.depth.astype(np.float64)
        pc = np.stack([(u - self.cx) * z / self.fx, -(v - self.cy) * z / self.fy, -z], axis=-1).reshape(-1, 3)
        return self.camera_pose.apply(pc)


@dataclass(frozen=True)
class Wrench:
    """A contact wrench: force [N] and torque [N·m] (see ``Cell.wrench`` for frames and compensation)."""

    force: tuple[float, float, float]
    torque: tuple[float, float, float]
