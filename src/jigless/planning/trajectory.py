"""Time-parameterised joint trajectories, sampled at the control rate."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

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
