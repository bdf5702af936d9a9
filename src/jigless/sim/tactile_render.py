"""DIGIT-style RGB images from the taxel depths of :mod:`jigless.sim.tactile` (seed 002 §3.5, Figs. 10–11).

A DIGIT's camera looks through an opaquely coated gel lit from inside by three LEDs (red, green, blue)
from three sides; a contact deforms the gel and changes how the coating reflects each LED's light. The
rendering follows the GelSight simulations of Gomes et al. (Phong shading of a Gaussian-smoothed height
map, added to a real background) and TACTO/Taxim/TacSL (the touch image as the background plus the
change the deformed gel makes):

1. the depths (rows, cols) [m] are upsampled to the image and spread by the gel (a Gaussian blur of
   σ ``TactileConfig.spread_m``; the gel is held by the sensor's frame, so the indentation is zero
   beyond the grid's edges) — both linear, one precomputed matrix per axis;
2. the deformed gel's normals follow from the height map's gradient;
3. each LED k lights the gel from azimuth 90° + 120°·k (image plane, 0° = along the columns) at a grazing
   elevation of :data:`LED_ELEVATION_DEG`, stronger near its side of the frame; the image is the
   no-contact reference plus, per LED, its colour × (Lambertian + a little Blinn-Phong specular) of the
   deformed gel minus that of the flat gel.

With no contact the image is exactly the reference (a smooth, vignetted background with the LEDs' colour
gradients). Resolution, gel stiffness, range and noise are :class:`~jigless.sim.tactile.TactileConfig`'s
(defaults: 24 × 16 taxels over 32 × 20 mm, 48 × 32 px images, a gel of ~100 N/mm against a flat face,
a 2 mm depth range, 20 µm depth noise). Both fingers' images are rendered in one vectorised pass (about
0.2 ms per pair at 48 × 32 px on one core).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError
from jigless.sim.tactile import TactileConfig

LED_ELEVATION_DEG = 25.0
"""The LEDs' elevation above the gel's plane [°] (grazing light: slopes change the shading strongly)."""
LED_AZIMUTH_DEG = (90.0, 210.0, 330.0)
"""The red, green and blue LEDs' azimuths in the image plane [°] (0° = +columns, 90° = +rows)."""
LED_RGB = ((0.95, 0.15, 0.10), (0.10, 0.90, 0.20), (0.15, 0.25, 0.95))
"""Each LED's colour as seen by the camera (R, G, B) [-] (a little cross-talk between channels)."""
BACKGROUND_RGB = (70.0, 66.0, 72.0)
"""The coated gel's ambient grey at the image centre [0–255]."""
LED_LEVEL = 150.0
"""An LED's contribution to its colour at the flat gel's centre [0–255]."""
LED_FALLOFF = 0.6
"""How much an LED's light drops from its side of the frame to the opposite side [-]."""
VIGNETTE = 0.25
"""Darkening of the image corners relative to its centre [-]."""
CONTRAST = 2.5
"""Gain of the contact's shading change over the flat gel's lighting [-] (the camera's exposure)."""
DIFFUSE = 1.0
"""Weight of the Lambertian term [-]."""
SPECULAR = 0.15
"""Weight of the Blinn-Phong specular term [-] (the coating's sheen)."""
SHININESS_LOG2 = 4
"""The Blinn-Phong exponent is 2 ** this [-] (16: a broad sheen)."""


def _blur_matrix(n_taxels: int, upsample: int, sigma_px: float) -> NDArray[np.float64]:
    """(n·upsample, n): nearest-neighbour upsampling then a Gaussian blur of ``sigma_px`` [px], zero
    beyond the edges (the gel is pinned by the frame)."""
    n_px = n_taxels * upsample
    up = np.repeat(np.eye(n_taxels), upsample, axis=0)
    if sigma_px <= 0:
        return up
    i = np.arange(n_px)
    g = np.exp(-0.5 * ((i[:, None] - i[None, :]) / sigma_px) ** 2)
    total = np.exp(-0.5 * (np.arange(-n_px, n_px + 1) / sigma_px) ** 2).sum()
    return (g / total) @ up


def _difference_matrix(n_px: int, px_m: float) -> NDArray[np.float64]:
    """(n, n): the central difference along an axis [1/m], zero beyond the edges."""
    return (np.eye(n_px, k=1) - np.eye(n_px, k=-1)) / (2.0 * px_m)


class DigitRenderer:
    """Depth images (rows, cols) [m] to DIGIT-like RGB images (rows·upsample, cols·upsample, 3) uint8."""

    def __init__(self, cfg: TactileConfig | None = None) -> None:
        self.cfg = c = cfg or TactileConfig()
        h, w, _ = c.image_shape
        px_row, px_col = c.extent_m[0] / h, c.extent_m[1] / w  # pixel size [m]
        ky = _blur_matrix(c.rows, c.upsample, c.spread_m / px_row)  # (h, rows)
        kx = _blur_matrix(c.cols, c.upsample, c.spread_m / px_col).T.copy()  # (cols, w)
        self._ky, self._kx = ky, kx
        self._ky_d = _difference_matrix(h, px_row) @ ky  # the height map's slope along the rows [-]
        self._kx_d = kx @ _difference_matrix(w, px_col).T  # ... and along the columns
        el = math.radians(LED_ELEVATION_DEG)
        az = np.radians(LED_AZIMUTH_DEG)
        # light directions in (row, col, out-of-gel) coordinates; the camera looks along the gel's normal
        light = np.stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.full(3, np.sin(el))], 1)
        half = light + np.array([0.0, 0.0, 1.0])
        self._light, self._half = light, half / np.linalg.norm(half, axis=1, keepdims=True)
        self._flat = [float(v[0]) for v in self._shade(np.zeros(1), np.zeros(1))]  # the flat gel, per LED
        # each LED's light over the image: brighter near its side of the frame
        y = (np.arange(h) + 0.5) / h * 2.0 - 1.0
        x = (np.arange(w) + 0.5) / w * 2.0 - 1.0
        yy, xx = np.meshgrid(y, x, indexing="ij")
        toward = np.cos(az)[:, None, None] * xx + np.sin(az)[:, None, None] * yy  # (3, h, w)
        gain = LED_LEVEL * (1.0 + 0.5 * LED_FALLOFF * toward)  # (3, h, w)
        rgb = np.asarray(LED_RGB, dtype=float)  # (3 LEDs, 3 channels)
        vignette = 1.0 - VIGNETTE * 0.5 * (xx**2 + yy**2)
        lit = np.einsum("khw,kc->chw", gain, rgb) * 0.5
        self._ref = (np.asarray(BACKGROUND_RGB)[:, None, None] + lit) * vignette  # (3 channels, h, w)
        self._ref_u8 = self._quantise(self._ref[:, None])[0]
        # LED k's contribution to channel c per unit change of its shading: weight[c][k] (h, w)
        self._weight = [[CONTRAST * gain[k] * vignette * rgb[k, ch] for k in range(3)] for ch in range(3)]

    @staticmethod
    def _quantise(img: NDArray[np.float64]) -> NDArray[np.uint8]:
        """(3 channels, k, h, w) float to (k, h, w, 3) uint8."""
        return np.moveaxis(np.clip(np.rint(img), 0.0, 255.0).astype(np.uint8), 0, -1)

    def _shade(self, gr: NDArray[np.float64], gc: NDArray[np.float64]) -> list[NDArray[np.float64]]:
        """Each LED's shading (...) of the gel whose surface slopes are ``gr``, ``gc`` (...) [-] along the
        rows and the columns (normal ∝ (gr, gc, 1)): Lambertian plus Blinn-Phong specular."""
        inv = 1.0 / np.sqrt(1.0 + gr * gr + gc * gc)
        out = []
        for (lr, lc, lz), (hr, hc, hz) in zip(self._light, self._half, strict=True):
            lam = np.maximum((gr * lr + gc * lc + lz) * inv, 0.0)
            spec = np.maximum((gr * hr + gc * hc + hz) * inv, 0.0)
            for _ in range(SHININESS_LOG2):
                spec *= spec
            out.append(DIFFUSE * lam + SPECULAR * spec)
        return out

    def reference(self) -> NDArray[np.uint8]:
        """The no-contact image (H, W, 3) uint8: the lit, vignetted gel."""
        return self._ref_u8.copy()

    def height(self, depth: NDArray[np.float64]) -> NDArray[np.float64]:
        """The gel's indentation (..., H, W) [m] for taxel depths (..., rows, cols) [m]: upsampled and
        spread by the gel."""
        return np.asarray(self._ky @ np.asarray(depth, dtype=float) @ self._kx)

    def render_pair(self, depth: NDArray[np.float64]) -> NDArray[np.uint8]:
        """Images (k, H, W, 3) uint8 for depths (k, rows, cols) [m] (k fingers, e.g. 2).

        Raises:
            ConfigError: the depths are not (k, rows, cols).
        """
        depth = np.asarray(depth, dtype=float)
        if depth.ndim != 3 or depth.shape[1:] != (self.cfg.rows, self.cfg.cols):
            raise ConfigError(
                f"depths must be (k, {self.cfg.rows}, {self.cfg.cols}) [m], got {tuple(depth.shape)}"
            )
        # the indentation z pushes the gel's surface to -z: its normal is ∝ (∂z/∂row, ∂z/∂col, 1)
        gr = self._ky_d @ depth @ self._kx
        gc = self._ky @ depth @ self._kx_d
        change = [s - f for s, f in zip(self._shade(gr, gc), self._flat, strict=True)]  # 0 on the flat gel
        img = np.empty((3, *gr.shape))
        for ch, weights in enumerate(self._weight):
            img[ch] = self._ref[ch] + change[0] * weights[0] + change[1] * weights[1] + change[2] * weights[2]
        return np.ascontiguousarray(self._quantise(img))

    def render(self, depth: NDArray[np.float64]) -> NDArray[np.uint8]:
        """The image (H, W, 3) uint8 for one finger's depths (rows, cols) [m].

        Raises:
            ConfigError: the depths are not (rows, cols).
        """
        return self.render_pair(np.asarray(depth, dtype=float)[None])[0]


__all__ = ["DigitRenderer"]
