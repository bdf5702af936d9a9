"""The gripper's jaw servo as the Cell drives it: the command ramped at a speed, stopping where the jaws
stall on a part."""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.sim.grippers.base import GripperModel
from jigless.sim.timeline import Observer
from jigless.sim.world import World

JAW_ARRIVED_M = 1e-3
"""Opened jaws have arrived when the first finger is within this of its command [m]."""
JAW_STALL_M = 2e-4
"""The jaws have stalled on a part when their command leads them by this much [m]: a squeeze of
``FINGER_KP`` × this (10 N); moving freely, or pushing a part across the table, they lag by microns."""


class JawServo:
    """Ramps the jaw actuators' command (finger travel [m]) one control step at a time.

    Args:
        model, data: the cell's MuJoCo model and data; world: its world (the jaw actuators and joints).
        gripper: the gripper model (its full jaw speed, whether it stops on an object).
        dt: the control step [s]; substeps: physics steps per control step.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        world: World,
        gripper: GripperModel,
        dt: float,
        substeps: int,
    ) -> None:
        self._m, self._d = model, data
        self._act: NDArray[np.int64] = world.grip_act
        self._jaw = int(world.finger_qadr[0])
        self._full_speed, self._stops_on_object = gripper.jaw_speed_mps, gripper.stops_on_object
        self._dt, self._sub = dt, substeps
        self.observer: Observer | None = None
        self.watched: Any = None
        """What the observer is told has stepped (the cell)."""

    def closing(self, target: float) -> bool:
        """Whether a command to ``target`` (finger travel [m]) closes the jaws."""
        return target > float(self._d.qpos[self._jaw])

    def staged(self) -> bool:
        """Whether the command already leads the jaws onto a part (a grasp staged by ``hold_in_gripper``)."""
        return float(self._d.ctrl[self._act[0]]) > float(self._d.qpos[self._jaw]) + 1e-5

    def drive(
        self, target: float, approach: float | None, close_speed: float, contact_speed: float | None = None
    ) -> None:
        """Drive the command to ``target`` (finger travel [m]): at full speed to ``approach`` (travel [m]) if
        given, then closing at ``contact_speed`` [m/s] until the pads meet the part, if given, and on at
        ``close_speed`` (stopping there where the gripper stops on an object); opening at full speed."""
        start = float(self._d.qpos[self._jaw])
        closing = target > start
        if closing and self._stops_on_object:
            # a command already ahead of the jaws (a grasp staged by ``hold_in_gripper``) is kept
            start = max(start, float(self._d.ctrl[self._act[0]]))
        if approach is not None and start < approach < target:
            start = self.ramp(start, approach, self._full_speed)
        if not closing:
            self.ramp(start, target, self._full_speed)
            return
        if contact_speed is not None:  # gently onto the part, then on as configured
            start = self.ramp(start, target, contact_speed, on_stall="return")
        self.ramp(start, target, close_speed, on_stall="jump" if self._stops_on_object else "go")

    def ramp(self, start: float, target: float, speed: float, on_stall: str = "go") -> float:
        """Move the jaw command from ``start`` to ``target`` (finger travel [m]) at ``speed`` [m/s]. Once the
        jaws stall on a part (the command leads them by :data:`JAW_STALL_M`: the squeeze has begun),
        ``on_stall`` "jump" sets the command to ``target`` (raising the squeeze to the grip force at once) and
        "return" stops the ramp there; "go" ramps on. Returns the last command."""
        d, a, sub = self._d, self._act, self._sub
        n = max(1, math.ceil(abs(target - start) / (speed * self._dt)))
        for k in range(1, n + 1):
            cmd = start + (target - start) * k / n
            d.ctrl[a] = cmd
            mujoco.mj_step(self._m, d, sub)
            if self.observer is not None:
                self.observer.on_step(self.watched)
            if on_stall != "go" and cmd - float(d.qpos[self._jaw]) > JAW_STALL_M:
                if on_stall == "return":
                    return cmd
                d.ctrl[a] = target
                return target
        return target

    def arrive(self, target: float, max_s: float) -> None:
        """Hold the command at ``target`` until the first finger is within :data:`JAW_ARRIVED_M` of it (at
        most ``max_s`` [s])."""
        d, sub = self._d, self._sub
        t_end = d.time + max_s
        while d.time < t_end and abs(float(d.qpos[self._jaw]) - target) > JAW_ARRIVED_M:
            mujoco.mj_step(self._m, d, sub)
            if self.observer is not None:
                self.observer.on_step(self.watched)
