"""The geometry of the jamming-state insertion strategy (seed 001 §4).

A shaft of diameter d tilted by α in a hole of diameter D touches it at two points (bidirectional jamming)
when its insertion depth is h = (D − d·cos α)/sin α. Equation (15) gives the robot's vertical and lateral
increments (Δh, Δl) that keep the two-point contact while the tilt changes by Δα; inverting the contact
relation gives the axis angle from a recorded jamming depth h′ (Step 5).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


def two_point_depth(hole_d: float, shaft_d: float, alpha: float) -> float:
    """Insertion depth [m] at which a shaft tilted by ``alpha`` [rad] jams at two points."""
    return (hole_d - shaft_d * math.cos(alpha)) / math.sin(alpha)


def jam_angle(hole_d: float, shaft_d: float, depth: float) -> float:
    """The axis angle α [rad] of a two-point jam at insertion depth ``depth`` [m] (Step 5: from h′).

    Solves D = d·cos α + h·sin α: with R = √(d² + h²) and φ = atan2(h, d), α = φ − acos(D / R) — the root
    below acos(d / D), the largest tilt at which the shaft fits in the hole at all (the depth of a two-point
    jam falls with the tilt up to there).
    """
    r = math.hypot(shaft_d, depth)
    if hole_d > r:
        raise ValueError("no two-point contact: the hole is wider than the shaft's diagonal at that depth")
    return math.atan2(depth, shaft_d) - math.acos(hole_d / r)


def jam_increments(
    hole_d: float, shaft_d: float, lever_m: float, alpha: float, d_alpha: float
) -> tuple[float, float]:
    """Equation (15): the vertical Δh and horizontal Δl [m] moves that keep a two-point jam while the tilt
    goes from α to α + Δα [rad]; ``lever_m`` is H, the distance from the contact to the rotation centre."""
    a1 = alpha + d_alpha
    if a1 <= 0.0 or alpha <= 0.0:
        raise ValueError("equation (15) needs tilts above zero (the two-point depth is infinite at 0)")
    dh = (hole_d - shaft_d * math.cos(a1)) / math.sin(a1) - (hole_d - shaft_d * math.cos(alpha)) / math.sin(
        alpha
    )
    dl = 0.5 * shaft_d * (math.cos(a1) - math.cos(alpha)) + lever_m * (math.sin(a1) - math.sin(alpha))
    return dh, dl


def bidirectional_jam(moments_xy: NDArray[np.float64], threshold_nm: float) -> int | None:
    """Condition 2: the first sample at which the lateral moment (M_X, M_Y) [N·m] changes from the previous
    sample by more than ``threshold_nm`` — the step into a two-point jam; None if it never does."""
    m = np.asarray(moments_xy, dtype=float)
    if len(m) < 2:
        return None
    jumps = np.linalg.norm(np.diff(m, axis=0), axis=1)
    hit = np.nonzero(jumps > threshold_nm)[0]
    return int(hit[0]) + 1 if hit.size else None
