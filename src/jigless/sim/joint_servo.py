"""The arm's joint position servos as the Cell drives them: trajectories played at the control rate, and the
settling between moves.

Two motion profiles (``ControlConfig.motion``):

- ``"time_optimal"``: transfers are time-optimal jerk-limited moves within the robot's joint speed,
  acceleration and jerk limits (:func:`jigless.planning.trajectory.jerk_limited`), played with velocity and
  acceleration feedforward: the command leads the reference by kd/kp × its speed (so that the PD's damping
  of the joint speed does not make the arm trail behind it) and by M q̈/kp, the torque its acceleration
  takes (M: the arm's joint-space inertia where the move starts). A free move ends when the arm is within
  :data:`PASS_TOL_RAD` of its goal; the settle is left to what comes next and paid only where needed: a move
  that starts from there starts from the reference (a blend, no stop), a picture waits until the arm is
  still (:meth:`JointServo.still`), gripping, contact and letting a part go wait for the fine settle
  (:meth:`JointServo.hold`: jaws that close on a thin shaft's top while the arm still moves by 0.1 mm
  squeezed it up 1.7 mm in 3 of 120 development trials).
- ``"quintic"``: the first profile (configurations written before the field existed): quintic blends at
  one peak joint speed, and every move settles finely at its end.
"""

from __future__ import annotations

from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.planning.trajectory import JointLimits, jerk_limited, quintic
from jigless.sim.config import ControlConfig
from jigless.sim.ft import WristFT
from jigless.sim.timeline import Observer

SETTLE_TOL_RAD = 5e-5
"""The fine settle: every joint within this of its goal [rad] (≈ 40 µm at the UR5e's reach) ..."""
SETTLE_MAX_S = 0.6
"""... or after this long [s] (the same bound for every criterion)."""
PASS_TOL_RAD = 2e-3
"""A free move of the time-optimal profile has arrived when every joint is within this of its goal [rad]."""
STILL_SPEED_RADPS = 0.01
"""The arm is still enough for a picture when every joint turns slower than this [rad/s] (≈ 5 mm/s at the
camera: under 0.1 mm of blur in a 10 ms exposure)."""


class PayloadCarrier:
    """The joint-command offset [rad] that makes position servos of gain ``kp`` carry the payload declared
    to the wrist sensor ``ft`` (τ = Jᵀ·m·g at its centre of mass, divided by the gains), so a held part
    does not sag; zero without one."""

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        ft: WristFT,
        ft_site: int,
        tcp_site: int,
        dof: NDArray[np.int64],
    ) -> None:
        self._m, self._d, self._ft = model, data, ft
        self._ft_site, self._body = ft_site, int(model.site_bodyid[tcp_site])
        self._dof = dof
        self._jac = np.zeros((3, model.nv))
        self.zero = np.zeros(dof.size)

    def __call__(self, kp: NDArray[np.float64]) -> NDArray[np.float64]:
        pl = self._ft.payload
        if pl.mass == 0.0:
            return self.zero
        d = self._d
        rot = d.site_xmat[self._ft_site].reshape(3, 3)
        point = d.site_xpos[self._ft_site] + rot @ np.asarray(pl.com)
        mujoco.mj_jac(self._m, d, self._jac, None, point, self._body)
        tau = -self._jac[:, self._dof].T @ (pl.mass * self._ft.gravity)
        return np.asarray(tau / kp)


class JointServo:
    """Plays joint trajectories on the arm's PD servos (τ = kp (u − q) − kd q̇) and settles them.

    Args:
        model, data: the cell's MuJoCo model and data.
        act: the arm's actuators; q: its joints' qpos addresses; dof: their dof addresses.
        kp, kd: the servo gains [N·m/rad], [N·m·s/rad].
        limits: the robot's joint limits for planned moves.
        control: the motion profile, the speed fraction and the control rate.
        payload: what carries the declared payload.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        act: slice,
        q: slice,
        dof: NDArray[np.int64],
        kp: NDArray[np.float64],
        kd: NDArray[np.float64],
        limits: JointLimits,
        control: ControlConfig,
        payload: PayloadCarrier,
    ) -> None:
        self._m, self._d = model, data
        self._act, self._q, self._dof = act, q, dof
        self._sub = control.control_substeps
        self.dt = control.timestep_s * control.control_substeps
        self.time_optimal = control.motion == "time_optimal"
        self._lead = kd / kp
        self.limits = limits.scaled(control.speed_fraction)
        self._max_speed = control.max_joint_speed
        self._payload = payload
        self._kp = kp
        self._vec, self._res = np.zeros(model.nv), np.zeros(model.nv)
        self.pending: NDArray[np.float64] | None = None
        """The goal of the last free move while the arm has not finely settled on it (time-optimal)."""
        self.observer: Observer | None = None
        self.watched: Any = None
        """What the observer is told has stepped (the cell)."""

    def payload_offset(self) -> NDArray[np.float64]:
        """The joint-command offset [rad] that carries the declared payload now."""
        return self._payload(self._kp)

    def start(self) -> NDArray[np.float64]:
        """Where a new move starts [rad]: the last move's goal while the arm is still arriving there (the
        reference stays continuous), else where the joints are."""
        return self.pending.copy() if self.pending is not None else self._d.qpos[self._q].copy()

    def move(self, q0: NDArray[np.float64], q1: NDArray[np.float64], speed: float | None) -> bool:
        """The straight joint-space move ``q0`` → ``q1`` [rad], at most ``speed`` [rad/s] per joint where
        given; whether it arrived."""
        if self.time_optimal:
            limits = self.limits if speed is None else self.limits.capped(speed)
            self.play(*jerk_limited(q0, q1, limits, self.dt))
        else:
            self.play(quintic(q0, q1, speed or self._max_speed, self.dt))
        return self.arrive(q1)

    def play(
        self,
        traj: NDArray[np.float64],
        vel: NDArray[np.float64] | None = None,
        acc: NDArray[np.float64] | None = None,
    ) -> None:
        """Command the rows of ``traj`` (n, dof) [rad], one per control step; with the time-optimal profile,
        each command leads by kd/kp × ``vel`` [rad/s] and M·``acc``/kp (``acc`` [rad/s²]) where given."""
        m, d, act, sub = self._m, self._d, self._act, self._sub
        if vel is not None and self.time_optimal:
            traj = traj + vel * self._lead
        if acc is not None and self.time_optimal:
            traj = traj + self._inertia_torques(acc) / self._kp
        off = self.payload_offset()
        carrying = off is not self._payload.zero
        for k, row in enumerate(traj):
            if carrying and k % 10 == 0:
                off = self.payload_offset()
            d.ctrl[act] = row + off
            mujoco.mj_step(m, d, sub)
            if self.observer is not None:
                self.observer.on_step(self.watched)

    def _inertia_torques(self, acc: NDArray[np.float64]) -> NDArray[np.float64]:
        """M·q̈ [N·m] per row of ``acc`` (n, dof) [rad/s²], M the joint-space inertia where the arm is now."""
        m, d, vec, res = self._m, self._d, self._vec, self._res
        mass = np.empty((acc.shape[1], acc.shape[1]))
        for j in range(acc.shape[1]):  # M's arm block, a column at a time
            vec[:] = 0.0
            vec[self._dof[j]] = 1.0
            mujoco.mj_mulM(m, d, res, vec)
            mass[:, j] = res[self._dof]
        return np.asarray(acc @ mass.T)

    def arrive(self, goal: NDArray[np.float64]) -> bool:
        """End a free move at ``goal`` [rad]: settle finely (quintic), or until within :data:`PASS_TOL_RAD`
        and leave the fine settle to the next primitive that needs it (time-optimal)."""
        if not self.time_optimal:
            return self.settle(goal, SETTLE_TOL_RAD)
        self.pending = goal.copy()
        return self.settle(goal, PASS_TOL_RAD)

    def hold(self, tol: float = SETTLE_TOL_RAD) -> None:
        """Before contact, gripping or releasing: settle within ``tol`` [rad] of the last move's goal if not
        yet done (a looser ``tol`` leaves the fine settle to whatever needs it next)."""
        if self.pending is not None:
            self.settle(self.pending, tol)
            if tol <= SETTLE_TOL_RAD:
                self.pending = None

    def still(self) -> None:
        """Before a picture: wait until every joint turns slower than :data:`STILL_SPEED_RADPS` (the quintic
        profile's moves have settled already)."""
        if not self.time_optimal:
            return
        d = self._d
        t_end = d.time + SETTLE_MAX_S
        while d.time < t_end and np.max(np.abs(d.qvel[self._dof])) >= STILL_SPEED_RADPS:
            self.step()

    def step(self) -> None:
        """One control step with the commands as they are."""
        mujoco.mj_step(self._m, self._d, self._sub)
        if self.observer is not None:
            self.observer.on_step(self.watched)

    def settle(self, goal: NDArray[np.float64], tol: float) -> bool:
        """Hold the command at ``goal`` [rad] until every joint is within ``tol`` [rad] of it (at most
        :data:`SETTLE_MAX_S`); whether it got there."""
        d = self._d
        d.ctrl[self._act] = goal + self.payload_offset()
        t_end = d.time + SETTLE_MAX_S
        while d.time < t_end:
            if np.max(np.abs(d.qpos[self._q] - goal)) < tol:
                return True
            self.step()
        return bool(np.max(np.abs(d.qpos[self._q] - goal)) < tol)

    def release_reference(self) -> None:
        """Another controller has moved the arm: moves start from where the joints are."""
        self.pending = None
