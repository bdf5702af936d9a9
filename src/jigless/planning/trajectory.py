"""Time-parameterised joint trajectories, sampled at the control rate.

Two kinds: the quintic blends of the cell's first motion profile (one peak speed for every joint, rest to
rest, :func:`quintic`, :func:`through`), and time-optimal jerk-limited moves within each joint's speed,
acceleration and jerk limits (:func:`jerk_limited`). The latter use Ruckig rather than TOPP-RA: a transfer
is one straight joint-space segment between rests (the collision checker clears exactly that segment),
whose time-optimal jerk-limited timing Ruckig gives in closed form and in microseconds; TOPP-RA
parameterises a path time-optimally under velocity and acceleration limits only (no jerk), and needs a
smooth path through the waypoints, which would leave the cleared segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from ruckig import InputParameter, Result, Ruckig, Trajectory

from jigless.errors import ConfigError
from jigless.planning.motion import PlanningError

QUINTIC_PEAK = 1.875
"""Peak speed of a quintic blend relative to the mean speed [-]."""
MIN_DURATION_S = 0.05


def quintic(
    q0: NDArray[np.float64],
    q1: NDArray[np.float64],
    max_speed: float,
    dt: float,
    min_duration: float = MIN_DURATION_S,
) -> NDArray[np.float64]:
    """A rest-to-rest quintic from ``q0`` to ``q1`` whose peak joint speed is ``max_speed`` [rad/s],
    sampled every ``dt`` [s]; returns (n, dof), the last row equal to ``q1``."""
    span = float(np.max(np.abs(q1 - q0))) if q0.size else 0.0
    duration = max(min_duration, QUINTIC_PEAK * span / max_speed)
    n = max(1, int(np.ceil(duration / dt)))
    s = np.arange(1, n + 1) / n
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    return q0 + blend[:, None] * (q1 - q0)


def through(waypoints: NDArray[np.float64], durations: NDArray[np.float64], dt: float) -> NDArray[np.float64]:
    """Piecewise-linear joint path through ``waypoints`` (k, dof), segment i lasting ``durations[i]`` [s],
    with a smooth start and stop over the whole path; sampled every ``dt``."""
    total = float(np.sum(durations))
    n = max(1, int(np.ceil(total / dt)))
    s = np.arange(1, n + 1) / n
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    knots = np.concatenate([[0.0], np.cumsum(durations)]) / total
    out = np.empty((n, waypoints.shape[1]))
    for j in range(waypoints.shape[1]):
        out[:, j] = np.interp(blend, knots, waypoints[:, j])
    return out


def ramped_path(
    way: NDArray[np.float64], speed: float, hold_s: float, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], int]:
    """A Cartesian reference through the points ``way`` (k, 3) [m] at ``speed`` [m/s] (at least 0.05 s),
    then held at the last point for ``hold_s`` [s]; sampled every ``dt`` [s] from ``dt`` on. Returns the
    positions (n, 3), the progress s ∈ (0, 1] per row (1 once arrived) and the rows until arrival."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(way, axis=0), axis=1))])
    dist = float(arc[-1])
    n_ramp = max(1, math.ceil(max(dist / speed, MIN_DURATION_S) / dt))
    n_total = n_ramp + math.ceil(hold_s / dt)
    s = np.minimum(1.0, np.arange(1, n_total + 1) / n_ramp)
    if dist > 0:
        targets = np.stack([np.interp(s * dist, arc, way[:, k]) for k in range(way.shape[1])], axis=1)
    else:
        targets = np.repeat(way[-1][None, :], n_total, axis=0)
    return targets, s, n_ramp


@dataclass(frozen=True)
class JointLimits:
    """Per-joint kinematic limits of a joint trajectory: speed [rad/s], acceleration [rad/s²] and jerk
    [rad/s³], each (dof,)."""

    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    jerk: NDArray[np.float64]

    def scaled(self, fraction: float) -> JointLimits:
        """The limits with speed × ``fraction``, acceleration × ``fraction``² and jerk × ``fraction``³ (the
        same motion played ``fraction`` times as fast)."""
        if not 0.0 < fraction <= 1.0:
            raise ConfigError(f"a speed fraction lies in (0, 1], got {fraction}")
        return JointLimits(self.velocity * fraction, self.acceleration * fraction**2, self.jerk * fraction**3)

    def capped(self, speed: float) -> JointLimits:
        """The limits with every joint's speed at most ``speed`` [rad/s]."""
        return JointLimits(np.minimum(self.velocity, speed), self.acceleration, self.jerk)


def jerk_limited(
    q0: NDArray[np.float64], q1: NDArray[np.float64], limits: JointLimits, dt: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The time-optimal rest-to-rest move from ``q0`` to ``q1`` [rad] along the straight joint-space segment
    between them (the one the collision checker cleared) within ``limits``; sampled every ``dt`` [s] from
    ``dt`` on. Returns positions, velocities [rad/s] and accelerations [rad/s²], each (n, dof); the last row
    is ``q1`` at rest.

    The path is q0 + s·(q1 − q0); each joint's limits bound ṡ, s̈ and s⃛ by limit / |q1 − q0| for that
    joint, the tightest of which Ruckig's one-dimensional solution meets exactly (time-optimal on the
    segment)."""
    delta = q1 - q0
    span = np.abs(delta)
    moving = span > 1e-12
    if not np.any(moving):
        return q1[None, :].copy(), np.zeros((1, q0.size)), np.zeros((1, q0.size))
    inp = InputParameter(1)
    inp.current_position, inp.current_velocity, inp.current_acceleration = [0.0], [0.0], [0.0]
    inp.target_position, inp.target_velocity, inp.target_acceleration = [1.0], [0.0], [0.0]
    inp.max_velocity = [float(np.min(limits.velocity[moving] / span[moving]))]
    inp.max_acceleration = [float(np.min(limits.acceleration[moving] / span[moving]))]
    inp.max_jerk = [float(np.min(limits.jerk[moving] / span[moving]))]
    traj = Trajectory(1)
    result = Ruckig(1).calculate(inp, traj)
    if result not in (Result.Working, Result.Finished):
        raise PlanningError(f"no jerk-limited trajectory ({result.name}) from {q0} to {q1}")
    n = max(1, math.ceil(traj.duration / dt - 1e-9))
    path = np.empty((n, 3))
    for k in range(n - 1):
        p, v, a = traj.at_time((k + 1) * dt)
        path[k] = p[0], v[0], a[0]
    path[-1] = 1.0, 0.0, 0.0
    pos = q0 + path[:, :1] * delta
    pos[-1] = q1
    return pos, path[:, 1:2] * delta, path[:, 2:3] * delta
