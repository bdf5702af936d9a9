"""A DIGIT-like vision-based tactile sensor on a finger pad (seed 002 §3.5): a grid of taxels on the pad's
inner face, read through MuJoCo's native tactile sensor, and a compliant gel.

Each taxel reports how deep the touching geom reaches at its point on the pad face [m] (MuJoCo's
``mjSENS_TACTILE``: the penetration of every geom in contact with the finger's body, measured at each
taxel), and the sliding speed of that geom past it along the two tangents [m/s]. The pad geom gets the
gel's contact softness (``TactileConfig.solref`` / ``solimp``), so a held block sinks into it by a fraction
of a millimetre and the depths form an imprint of the contact patch. :mod:`jigless.sim.tactile_render`
turns the depths into DIGIT-style RGB images.

Image convention (both fingers): **row** r runs along tool +z (row 0 nearest the palm, the last row at the
fingertip: for a top-down grasp the image is upright), **column** c along tool +y. Both fingers index their
face by the same tool (z, y), so the two images are mirror images of each other about the jaws' mid-plane:
the left finger's (tool +x) image is the pad as seen from the held object, the right finger's is mirrored.
A block whose two gripped faces are alike (any prism gripped across its faces) gives the same image on both
fingers; a shift along tool y moves both imprints the same way, a turn about tool z moves them apart.

Defaults (the Robotiq 2F-85-like pad, 22 × 36 mm face): 24 × 16 taxels over 32 × 20 mm (1.33 × 1.25 mm
pitch), depth range 2 mm, depth noise σ 20 µm per taxel, 2 image pixels per taxel (48 × 32 images). The gel
(``solref`` (5 ms, 1), ``solimp`` (0.9, 0.97, 1 mm); the pad gets contact priority, so its contacts take
the gel's softness rather than the mean with the other geom's) is ~100 N/mm against a flat block face: an
SL block held with 60 N sinks 0.5–0.65 mm into each pad (``tests/test_tactile.py`` measures 95–125 N/mm).

Cost: each tactile sensor evaluates every taxel against every geom touching its finger, ~15 µs a physics
step; :class:`~jigless.sim.block_cell.BlockCell` runs the sensor stage on the last physics step of a
control step only.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError

GEL_SOLREF = (0.005, 1.0)
"""The gel's contact time constant [s] and damping ratio [-] (MuJoCo ``solref``)."""
GEL_SOLIMP = (0.9, 0.97, 0.001, 0.5, 2.0)
"""The gel's contact impedance (MuJoCo ``solimp``: d0, d_width [-], width [m], midpoint, power [-])."""
GEL_PRIORITY = 1
"""The pad's contact priority: above the default 0, so the gel's softness (and the pad's friction) set its
contacts' instead of the mean with the other geom's."""
TAXEL_GROUP = 5
"""The visual group of the (invisible, non-colliding) taxel geoms."""


@dataclass(frozen=True)
class TactileConfig:
    """One finger's DIGIT-like sensor.

    Attributes:
        rows: taxels along the pad's height (tool z) [-].
        cols: taxels along the pad's width (tool y) [-].
        extent_m: the grid's (height, width) on the pad face [m]; must fit on the face.
        solref: the gel's MuJoCo ``solref`` for the pad geom (time constant [s], damping ratio [-]).
        solimp: the gel's MuJoCo ``solimp`` for the pad geom (d0, d_width [-], width [m], midpoint, power).
        range_m: readings are clipped to [0, range_m] [m] (the gel's usable indentation).
        noise_m: Gaussian depth noise σ per taxel [m] (drawn only when a generator is passed).
        upsample: image pixels per taxel along each axis [-] (the images are rows·upsample × cols·upsample).
        spread_m: σ of the gel's elastic spreading of an indentation [m] (the renderer's Gaussian blur).
    """

    rows: int = 24
    cols: int = 16
    extent_m: tuple[float, float] = (0.032, 0.020)
    solref: tuple[float, float] = GEL_SOLREF
    solimp: tuple[float, float, float, float, float] = GEL_SOLIMP
    range_m: float = 0.002
    noise_m: float = 2e-5
    upsample: int = 2
    spread_m: float = 0.0008

    def __post_init__(self) -> None:
        if self.rows < 2 or self.cols < 2:
            raise ConfigError(f"the taxel grid needs at least 2 × 2 taxels, got {self.rows} × {self.cols}")
        if len(self.extent_m) != 2 or min(self.extent_m) <= 0:
            raise ConfigError(f"extent_m must be a (height, width) > 0 [m], got {self.extent_m}")
        if len(self.solref) != 2 or self.solref[0] <= 0 or self.solref[1] <= 0:
            raise ConfigError(f"solref must be (time constant > 0 [s], damping ratio > 0), got {self.solref}")
        if len(self.solimp) != 5:
            raise ConfigError(f"solimp must have 5 numbers, got {self.solimp}")
        d0, d1, width = self.solimp[:3]
        if not (0 < d0 < 1 and 0 < d1 < 1 and width > 0):
            raise ConfigError(f"solimp needs 0 < d0, d_width < 1 and width > 0, got {self.solimp}")
        if self.range_m <= 0:
            raise ConfigError(f"range_m must be > 0 [m], got {self.range_m}")
        if self.noise_m < 0:
            raise ConfigError(f"noise_m must be >= 0 [m], got {self.noise_m}")
        if self.upsample < 1:
            raise ConfigError(f"upsample must be >= 1 pixel per taxel, got {self.upsample}")
        if self.spread_m < 0:
            raise ConfigError(f"spread_m must be >= 0 [m], got {self.spread_m}")

    @property
    def image_shape(self) -> tuple[int, int, int]:
        """One finger's image shape (height, width, 3) [px]."""
        return self.rows * self.upsample, self.cols * self.upsample, 3

    @property
    def pitch_m(self) -> tuple[float, float]:
        """Taxel spacing along the rows and the columns [m]."""
        return self.extent_m[0] / self.rows, self.extent_m[1] / self.cols


def taxel_grid(cfg: TactileConfig) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The taxel centres' (tool z, tool y) offsets from the face centre [m]: (rows,), (cols,)."""
    u = ((np.arange(cfg.rows) + 0.5) / cfg.rows - 0.5) * cfg.extent_m[0]
    v = ((np.arange(cfg.cols) + 0.5) / cfg.cols - 0.5) * cfg.extent_m[1]
    return u, v


def _grid_faces(rows: int, cols: int) -> NDArray[np.int64]:
    """Two triangles per grid cell (the mesh only carries the taxels; its faces are never collided)."""
    idx = np.arange(rows * cols).reshape(rows, cols)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[:-1, 1:], idx[1:, 1:]
    return np.stack([np.stack([a, b, c], -1), np.stack([d, c, b], -1)])


def add_tactile(spec: mujoco.MjSpec, pad_geom_name: str, name: str, cfg: TactileConfig) -> str:
    """Put a taxel grid on the face of the box pad ``pad_geom_name`` that faces the other finger, give the
    pad the gel's softness, and add the tactile sensor ``name``; returns the sensor's name.

    The pad gets contact priority :data:`GEL_PRIORITY`: its contacts take the gel's ``solref``/``solimp``
    and the pad's own friction (MuJoCo otherwise averages the softness with the other geom's and takes
    the larger friction of the two; the pad's torsional friction is then its own 1 mm, not the blocks'
    5 mm).

    The inner face is the one facing the tool axis: the finger body sits at tool x = ±(half opening + pad
    half thickness), so its inner face's normal is tool ∓x. The taxels' frames are (that normal, tool +z,
    tool +y): the depth image's rows run along tool +z and its columns along tool +y (see the module).

    Raises:
        ConfigError: no such geom, the pad is not a box aligned with its finger's frame, the finger lies on
            the tool axis, or the grid does not fit on the pad's face.
    """
    try:
        pad = spec.geom(pad_geom_name)
    except (KeyError, ValueError) as e:
        raise ConfigError(f"no pad geom {pad_geom_name!r} in the spec") from e
    if pad is None:
        raise ConfigError(f"no pad geom {pad_geom_name!r} in the spec")
    if pad.type != mujoco.mjtGeom.mjGEOM_BOX:
        raise ConfigError(f"the tactile pad {pad_geom_name!r} must be a box")
    if not np.allclose(pad.quat, [1.0, 0.0, 0.0, 0.0]):
        raise ConfigError(f"the tactile pad {pad_geom_name!r} must be aligned with its finger's frame")
    body = pad.parent
    side = float(np.sign(body.pos[0]))
    if side == 0.0:
        raise ConfigError(f"the finger of {pad_geom_name!r} lies on the tool axis; which face is inner?")
    half = np.asarray(pad.size, dtype=float)
    height, width = cfg.extent_m
    if height > 2.0 * half[2] + 1e-12 or width > 2.0 * half[1] + 1e-12:
        raise ConfigError(
            f"the taxel grid ({height * 1e3:.1f} × {width * 1e3:.1f} mm) does not fit on the pad face "
            f"({2e3 * half[2]:.1f} × {2e3 * half[1]:.1f} mm)"
        )
    u, v = taxel_grid(cfg)
    zz, yy = np.meshgrid(u, v, indexing="ij")
    centre = np.asarray(pad.pos, dtype=float)
    pts = np.empty((cfg.rows * cfg.cols, 3))
    pts[:, 0] = centre[0] - side * half[0]
    pts[:, 1] = centre[1] + yy.ravel()
    pts[:, 2] = centre[2] + zz.ravel()
    frame = np.array([[-side, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    frames = np.broadcast_to(frame, (len(pts), 3, 3))
    mesh = f"{name}_taxels"
    spec.add_mesh(
        name=mesh,
        uservert=pts.ravel().tolist(),
        usernormal=frames.ravel().tolist(),
        userface=_grid_faces(cfg.rows, cfg.cols).ravel().tolist(),
        inertia=mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL,
    )
    body.add_geom(
        name=mesh,
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=mesh,
        contype=0,
        conaffinity=0,
        density=0,
        mass=0,
        group=TAXEL_GROUP,
        rgba=[0.0, 0.0, 0.0, 0.0],
    )
    pad.solref = list(cfg.solref)
    pad.solimp = list(cfg.solimp)
    pad.priority = GEL_PRIORITY
    sensor = spec.add_sensor(
        name=name,
        type=mujoco.mjtSensor.mjSENS_TACTILE,
        objtype=mujoco.mjtObj.mjOBJ_MESH,
        objname=mesh,
        reftype=mujoco.mjtObj.mjOBJ_GEOM,
        refname=mesh,
    )
    return str(sensor.name)


class TactileReader:
    """The two fingers' taxel readings, from a compiled model's tactile sensors (one per finger).

    ``read`` gathers both sensors' data in one indexed copy (the caller owns the arrays it returns).
    """

    def __init__(self, model: mujoco.MjModel, sensors: tuple[str, ...], cfg: TactileConfig) -> None:
        """``sensors``: the sensors' names (left finger first, as :func:`add_tactile` returned them).

        Raises:
            ConfigError: a sensor is missing, not tactile, or its size is not the grid's.
        """
        self.cfg = cfg
        n = cfg.rows * cfg.cols
        adrs = []
        for s in sensors:
            sid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, s)
            if sid < 0:
                raise ConfigError(f"no sensor {s!r} in the model")
            if model.sensor_type[sid] != mujoco.mjtSensor.mjSENS_TACTILE or model.sensor_dim[sid] != 3 * n:
                raise ConfigError(f"sensor {s!r} is not a {cfg.rows} × {cfg.cols} tactile sensor")
            adrs.append(int(model.sensor_adr[sid]))
        self.sensors = tuple(sensors)
        # sensordata holds, per sensor, [depth (n), slip along tool z (n), slip along tool y (n)]
        self._idx = np.asarray(adrs)[:, None, None, None] + np.arange(3 * n).reshape(1, 3, cfg.rows, cfg.cols)
        self._noise = np.empty((len(adrs), cfg.rows, cfg.cols))

    def read(
        self, data: mujoco.MjData, rng: np.random.Generator | None = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Depths (k, rows, cols) [m], clipped to [0, range_m] (with Gaussian noise of σ ``noise_m`` when
        ``rng`` is given), and slip speeds (k, rows, cols, 2) [m/s] (magnitudes, ≥ 0) along (tool z,
        tool y); k sensors (2 fingers in the cell). The values are those of the last sensor stage (the
        last physics step's, or ``mj_forward``'s)."""
        raw = data.sensordata[self._idx]
        depth = raw[:, 0]
        if rng is not None and self.cfg.noise_m > 0:
            rng.standard_normal(out=self._noise)
            depth += self.cfg.noise_m * self._noise
        np.clip(depth, 0.0, self.cfg.range_m, out=depth)
        return depth, np.moveaxis(raw[:, 1:], 1, -1)


__all__ = ["GEL_SOLIMP", "GEL_SOLREF", "TactileConfig", "TactileReader", "add_tactile", "taxel_grid"]
