"""Hole-search paths for insertion under impedance: offsets [m] from the nominal hole position in the
plane of the hole (seed 003 §4.1 follows a Lissajous curve, Park et al. a spiral)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray


def spiral(pitch_m: float, max_radius_m: float, step_m: float) -> NDArray[np.float64]:
    """An Archimedean spiral r = pitch·θ/2π out to ``max_radius_m``, sampled every ``step_m`` of arc [m];
    neighbouring turns are ``pitch_m`` apart, so a hole whose capture radius exceeds pitch/2 is crossed."""
    if pitch_m <= 0 or step_m <= 0 or max_radius_m <= 0:
        raise ValueError("pitch, step and radius must be positive")
    b = pitch_m / (2 * math.pi)
    pts = [(0.0, 0.0)]
    theta = 0.0
    while b * theta < max_radius_m:
        r = max(b * theta, 1e-9)
        theta += step_m / math.hypot(r, b)  # ds = sqrt(r² + b²) dθ
        r = b * theta
        pts.append((r * math.cos(theta), r * math.sin(theta)))
    return np.array(pts)


def lissajous(
    amp_x_m: float, amp_y_m: float, freq_x: int, freq_y: int, points: int, phase_rad: float = math.pi / 2
) -> NDArray[np.float64]:
    """One period of the Lissajous curve (A_x sin(a·t + φ), A_y sin(b·t)), ``points`` samples [m]. With
    coprime a, b the curve is closed and sweeps the rectangle 2A_x × 2A_y ever more densely as a, b grow."""
    if math.gcd(freq_x, freq_y) != 1:
        raise ValueError("Lissajous frequencies must be coprime for a closed, covering curve")
    t = np.linspace(0.0, 2 * math.pi, points, endpoint=False)
    return np.stack([amp_x_m * np.sin(freq_x * t + phase_rad), amp_y_m * np.sin(freq_y * t)], axis=1)
