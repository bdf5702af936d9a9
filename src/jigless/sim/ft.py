"""The wrist force/torque sensor's signal chain: bias, gravity compensation, frame transfer.

The simulated sensor (MuJoCo force/torque sensors at the flange site) reads the force and torque that the
flange exerts on everything beyond it. In static balance that support plus the weight of the tool (and of
a held payload) plus the external contact wrench is zero, so the contact wrench is recovered as

    F_c = −F_s − F_b − m·gₛ,        T_c = −T_s − T_b − c × (m·gₛ)

with gₛ the gravity vector in the sensor frame (from the robot's kinematics), m and c the tool's mass and
centre of mass (the gripper's, from the robot model: calibration, not ground truth of any part) plus the
payload's (from CAD), and (F_b, T_b) a bias set by taring. This is the "calibrated and gravity
compensated" wrench of seed 001 §4. Inertial forces of accelerating masses are not compensated (quasi-
static, as in the paper).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

GRAVITY = np.array([0.0, 0.0, -9.81])
"""Gravity in the world frame [m/s^2] (MuJoCo's default)."""


TARE_WINDOW_S = 0.05
"""A steady tare averages the raw wrench over windows this long [s] ..."""
TARE_STEADY_N = 0.02
TARE_STEADY_NM = 0.002
"""... until two consecutive windows' means agree within this force [N] and torque [N·m] ..."""
TARE_MAX_S = 0.6
"""... or for at most this long [s]."""


def steady_wrench(
    read: Callable[[], NDArray[np.float64]], step: Callable[[], None], dt: float
) -> NDArray[np.float64]:
    """The raw wrench (6,) to tare with once the reading is steady: means of ``read()`` over windows of
    :data:`TARE_WINDOW_S` (one ``step()`` of ``dt`` [s] per sample) until two consecutive means agree within
    :data:`TARE_STEADY_N` and :data:`TARE_STEADY_NM` (a held part that still swings after a fast move reads
    its inertial forces), the last mean after :data:`TARE_MAX_S` at most."""
    n = max(1, round(TARE_WINDOW_S / dt))
    last: NDArray[np.float64] | None = None
    mean = np.zeros(6)
    for _ in range(max(2, round(TARE_MAX_S / TARE_WINDOW_S))):
        mean = np.zeros(6)
        for _k in range(n):
            step()
            mean += read()
        mean /= n
        change = np.abs(mean - last) if last is not None else None
        if change is not None and np.all(change[:3] < TARE_STEADY_N) and np.all(change[3:] < TARE_STEADY_NM):
            break
        last = mean
    return mean


@dataclass
class Payload:
    """A mass [kg] with its centre of mass [m] in the sensor frame."""

    mass: float = 0.0
    com: tuple[float, float, float] = (0.0, 0.0, 0.0)


class WristFT:
    """Gravity-compensated contact wrench from raw sensor readings.

    Args:
        tool: the tool beyond the sensor (the gripper), mass [kg] and COM in the sensor frame [m].
        tcp_in_sensor: position of the tool centre point in the sensor frame [m] (same orientation).
        gravity: gravity in the world frame [m/s^2].
    """

    def __init__(
        self, tool: Payload, tcp_in_sensor: tuple[float, float, float], gravity: NDArray[np.float64] = GRAVITY
    ) -> None:
        self.tool = tool
        self.payload = Payload()
        self.tcp = np.asarray(tcp_in_sensor, dtype=float)
        self.gravity = np.asarray(gravity, dtype=float)
        self.bias = np.zeros(6)

    def gravity_wrench(self, sensor_rot: NDArray[np.float64]) -> NDArray[np.float64]:
        """Weight of tool and payload as a wrench (force, torque about the sensor) in the sensor frame."""
        g = sensor_rot.T @ self.gravity
        out = np.zeros(6)
        for p in (self.tool, self.payload):
            if p.mass:
                f = p.mass * g
                out[:3] += f
                out[3:] += np.cross(np.asarray(p.com), f)
        return out

    def contact(self, raw: NDArray[np.float64], sensor_rot: NDArray[np.float64]) -> NDArray[np.float64]:
        """The contact wrench (force [N], torque about the sensor [N·m]) in the sensor frame."""
        return -raw - self.gravity_wrench(sensor_rot) - self.bias

    def tare(self, raw: NDArray[np.float64], sensor_rot: NDArray[np.float64]) -> None:
        """Make the current contact wrench read zero (remove residual offsets)."""
        self.bias = -raw - self.gravity_wrench(sensor_rot)

    def to_tool(self, wrench: NDArray[np.float64]) -> NDArray[np.float64]:
        """A sensor-frame wrench transferred to the tool centre point (same axes, torque about the TCP)."""
        f, t = wrench[:3], wrench[3:]
        return np.concatenate([f, t - np.cross(self.tcp, f)])


def calibrated_ft(m: mujoco.MjModel, d: mujoco.MjData, ft_site: int, tcp_site: int) -> WristFT:
    """The sensor's calibration from the robot model: the tool's mass and centre of mass beyond the flange
    (the gripper, jaws open) and the TCP, in the sensor frame (``ft_site``, ``tcp_site``: site ids)."""
    scratch = mujoco.MjData(m)
    scratch.qpos[:] = d.qpos
    mujoco.mj_kinematics(m, scratch)
    mujoco.mj_comPos(m, scratch)
    site = ft_site
    body = int(m.site_bodyid[site])
    rot = scratch.site_xmat[site].reshape(3, 3)
    origin = scratch.site_xpos[site]
    com = rot.T @ (scratch.subtree_com[body] - origin)
    tcp = rot.T @ (scratch.site_xpos[tcp_site] - origin)
    tool = Payload(float(m.body_subtreemass[body]), (float(com[0]), float(com[1]), float(com[2])))
    return WristFT(tool, (float(tcp[0]), float(tcp[1]), float(tcp[2])), np.array(m.opt.gravity))
