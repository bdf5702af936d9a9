"""Settle a structure of N blocks on a table in MuJoCo: where does each block end up, is it stable?

The design-tool bridge's physics (seed 002 §3.2, Figures 6–7): the blocks are free bodies under gravity on
a table plane at z = 0, released at rest at their given poses and simulated for a while. Three kinds of
block geometry:

* :class:`BoxShape` — a box about its centre;
* :class:`HullShape` — a mesh given by its vertices. **MuJoCo collides a mesh as the convex hull of its
  vertices** (and its mass and inertia here are the hull's too), so a concave mesh behaves as its hull:
  send concave parts as several blocks, or as a library block;
* :class:`LibraryShape` — a block of :data:`jigless.samples.blocks.BLOCKS` (the SL-block, the module):
  its collision geometry is one box per cell (:meth:`~jigless.samples.blocks.Block.boxes`), with the joint
  clearance kept, as :mod:`jigless.sim.structures` builds it.

The physics constants are :mod:`jigless.sim.structures`' (time step, friction, contact stiffness) and so is
the stability rule: every block's frame origin moves less than
:data:`~jigless.sim.structures.STABLE_MOVE_M` and turns less than
:data:`~jigless.sim.structures.STABLE_TURN_DEG` during :data:`~jigless.sim.structures.SETTLE_S`.

Besides the dynamic test, :func:`settle` reports a static **support margin** read from the contacts at the
design poses (:func:`support_contacts`): per block, the signed horizontal distance of its own centre of mass
from the convex hull of the points where it rests on what lies below it; for the whole, that of the
structure's centre of mass from the hull of its table contacts. Both are necessary conditions of static
balance, not sufficient ones (a sub-stack can tip as one piece while every block and the whole lie inside
their hulls): the settle is the judge, the margin says by how much a design is inside (or outside).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
from numpy.typing import NDArray

from jigless.errors import ConfigError, SimulationError
from jigless.pose import Pose, quat_angle
from jigless.samples.blocks import Block
from jigless.samples.blocks import block as library_block
from jigless.sim.structures import (
    CONTACT_TIMECONST_S,
    FRICTION,
    SETTLE_S,
    STABLE_MOVE_M,
    STABLE_TURN_DEG,
    TIMESTEP_S,
    hull_margin,
    perturb_positions,
)

SUPPORT_GAP_M = 1e-3
"""A block rests on what lies within this distance below it at its design pose [m] (the support test)."""
SUPPORT_COS = math.cos(math.radians(45.0))
"""… through a contact whose normal is within 45° of vertical (side contacts support nothing)."""
DEFAULT_DENSITY_KG_M3 = 600.0
"""Density of a box or mesh block when none is given [kg/m³] (the library blocks' wood)."""
TABLE = -1
"""The support index of the table."""


@dataclass(frozen=True)
class BoxShape:
    """A box about its frame's origin, edges along the frame's axes.

    Attributes:
        size_m: edge lengths (x, y, z) [m], all positive.
    """

    size_m: tuple[float, float, float]

    def points(self) -> NDArray[np.float64]:
        """The 8 corners (8, 3) in the block frame [m]."""
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        return np.asarray(signs * 0.5 * np.asarray(self.size_m, dtype=float))


@dataclass(frozen=True)
class HullShape:
    """A convex solid: the convex hull of its vertices (MuJoCo collides every mesh as its convex hull).

    Attributes:
        vertices_m: vertices (n, 3) in the block frame [m], n ≥ 4 and not coplanar.
    """

    vertices_m: tuple[tuple[float, float, float], ...]

    def points(self) -> NDArray[np.float64]:
        """The vertices (n, 3) in the block frame [m]."""
        return np.asarray(self.vertices_m, dtype=float)


@dataclass(frozen=True)
class LibraryShape:
    """A registered block (:data:`jigless.samples.blocks.BLOCKS`) in its block frame (the centre of its
    cells' bounding box, axes along the grid).

    Attributes:
        name: registry name ("sl", "module").
        clearance_m: total joint clearance [m]; None: the registry's (1 mm).
    """

    name: str
    clearance_m: float | None = None

    @property
    def block(self) -> Block:
        """The block model (raises :class:`~jigless.errors.UnknownNameError` for an unknown name)."""
        return library_block(self.name, self.clearance_m)

    def points(self) -> NDArray[np.float64]:
        """The corners (8·cells, 3) of its collision boxes in the block frame [m]."""
        c, h = self.block.boxes()
        signs = BoxShape((2.0, 2.0, 2.0)).points() / 2.0
        return np.asarray((c[:, None, :] + signs[None] * h[:, None, :]).reshape(-1, 3))


Shape = BoxShape | HullShape | LibraryShape


@dataclass(frozen=True)
class SimBlock:
    """One block of a structure.

    Attributes:
        shape: its geometry in its block frame.
        pose: the block frame's world pose at the design [m]; the table top is z = 0.
        density_kg_m3: density [kg/m³]; None: :data:`DEFAULT_DENSITY_KG_M3`, or a library block's own.
    """

    shape: Shape
    pose: Pose
    density_kg_m3: float | None = None

    def points_world(self) -> NDArray[np.float64]:
        """The shape's points (:meth:`BoxShape.points`, ...) at the design pose, world [m]."""
        return self.pose.apply(self.shape.points())

    @property
    def density(self) -> float:
        """The density used [kg/m³]."""
        if self.density_kg_m3 is not None:
            return float(self.density_kg_m3)
        if isinstance(self.shape, LibraryShape):
            return float(self.shape.block.density_kg_m3)
        return DEFAULT_DENSITY_KG_M3


@dataclass(frozen=True)
class RenderConfig:
    """A picture of the settled structure (MuJoCo's offscreen renderer; headless: ``MUJOCO_GL=egl``).

    Attributes:
        width: image width [px], 16..1280.
        height: image height [px], 16..960.
        azimuth_deg: camera azimuth about the vertical [°].
        elevation_deg: camera elevation (negative: from above) [°].
    """

    width: int = 480
    height: int = 360
    azimuth_deg: float = 135.0
    elevation_deg: float = -30.0

    def __post_init__(self) -> None:
        if not (16 <= self.width <= 1280 and 16 <= self.height <= 960):
            raise ConfigError(f"render size must be 16..1280 × 16..960 px, got {self.width} × {self.height}")


@dataclass(frozen=True)
class SettleConfig:
    """How a structure is settled (the constants of :mod:`jigless.sim.structures` by default).

    Attributes:
        settle_s: simulated time [s], > 0.
        support_gap_m: the support test's reach below a block [m] (:data:`SUPPORT_GAP_M`).
        render: a picture of the end state, or None (no picture).
    """

    settle_s: float = SETTLE_S
    support_gap_m: float = SUPPORT_GAP_M
    render: RenderConfig | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.settle_s) and self.settle_s > 0):
            raise ConfigError(f"settle time must be a positive number of seconds, got {self.settle_s}")
        if not (math.isfinite(self.support_gap_m) and self.support_gap_m >= 0):
            raise ConfigError(f"support gap must be ≥ 0 m, got {self.support_gap_m}")


@dataclass(frozen=True)
class SettledBlock:
    """What became of one block.

    Attributes:
        pose: its block frame's world pose at the end [m].
        displacement_m: how far its frame's origin moved [m].
        rotation_deg: how far it turned [°].
        contacts: MuJoCo contacts it takes part in at the end (with the table or another block) [-].
        supports: what it rests on at the design pose: block indices, :data:`TABLE` for the table.
        support_margin_m: its centre of mass's signed horizontal distance inside the hull of its resting
            contacts at the design pose [m] (negative: outside); None when nothing supports it.
        stable: moved less than STABLE_MOVE_M and turned less than STABLE_TURN_DEG.
    """

    pose: Pose
    displacement_m: float
    rotation_deg: float
    contacts: int
    supports: tuple[int, ...]
    support_margin_m: float | None
    stable: bool


@dataclass(frozen=True)
class SettleResult:
    """The settled structure.

    Attributes:
        blocks: per block, in the order given.
        stable: every block stable (and the simulation stayed finite).
        margin_m: the static support margin [m]: the smallest of the blocks' margins and the whole
            structure's over its table contacts; None when a block has no support at its design pose.
        settle_s: the simulated time [s].
        warnings: the MuJoCo warnings raised while settling (e.g. "mjWARN_CONTACTFULL"); none expected.
        png: the rendered picture (PNG bytes), or None.
    """

    blocks: tuple[SettledBlock, ...]
    stable: bool
    margin_m: float | None
    settle_s: float
    warnings: tuple[str, ...] = ()
    png: bytes | None = field(default=None, repr=False)


@dataclass(frozen=True)
class SupportContacts:
    """The resting contacts at the design poses (:func:`support_contacts`).

    Attributes:
        supports: per block, the sorted indices of what it rests on (:data:`TABLE` for the table).
        points: per block, the contact points (k, 3) where it rests on something, world [m].
        table_points: the contact points (k, 3) of the blocks on the table, world [m].
        coms: the blocks' centres of mass (n, 3), world [m].
        masses: the blocks' masses (n,) [kg].
    """

    supports: tuple[tuple[int, ...], ...]
    points: tuple[NDArray[np.float64], ...]
    table_points: NDArray[np.float64]
    coms: NDArray[np.float64]
    masses: NDArray[np.float64]


def build_model(blocks: Sequence[SimBlock], render: RenderConfig | None = None) -> mujoco.MjModel:
    """The table plane and the blocks as free bodies ``block0``, ``block1``, … (body ``k + 1`` is block
    ``k``), at their design poses.

    Raises:
        ConfigError: no blocks, or a density that is not a positive number.
        SimulationError: MuJoCo refuses the model (e.g. a mesh whose hull has no volume).
    """
    if not blocks:
        raise ConfigError("a structure needs at least one block")
    spec = mujoco.MjSpec()
    spec.option.timestep = TIMESTEP_S
    spec.option.cone = mujoco.mjtCone.mjCONE_PYRAMIDAL
    if render is not None:
        spec.visual.global_.offwidth = max(render.width, 640)
        spec.visual.global_.offheight = max(render.height, 480)
    common = {"friction": [FRICTION, 0.005, 0.0001], "solref": [CONTACT_TIMECONST_S, 1.0], "condim": 3}
    spec.worldbody.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 1.0],
        rgba=[0.75, 0.72, 0.68, 1],
        **common,
    )
    spec.worldbody.add_light(pos=[0.0, 0.0, 3.0], dir=[0.0, 0.0, -1.0])
    for k, b in enumerate(blocks):
        rho = b.density
        if not (math.isfinite(rho) and rho > 0):
            raise ConfigError(f"block {k}: density must be a positive number of kg/m³, got {rho}")
        body = spec.worldbody.add_body(name=f"block{k}", pos=list(b.pose.position), quat=list(b.pose.quat))
        body.add_freejoint()
        rgba = [0.25 + 0.6 * ((k * 0.37) % 1.0), 0.35, 0.85 - 0.6 * ((k * 0.37) % 1.0), 1.0]
        s = b.shape
        if isinstance(s, BoxShape):
            half = [0.5 * float(x) for x in s.size_m]
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=half, density=rho, rgba=rgba, **common)
        elif isinstance(s, HullShape):
            mesh = spec.add_mesh(name=f"hull{k}")
            mesh.uservert = np.asarray(s.vertices_m, dtype=float).ravel().tolist()
            mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX
            body.add_geom(
                type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"hull{k}", density=rho, rgba=rgba, **common
            )
        else:
            centres, halves = s.block.boxes()
            for c, h in zip(centres, halves, strict=True):
                body.add_geom(
                    type=mujoco.mjtGeom.mjGEOM_BOX,
                    pos=c.tolist(),
                    size=h.tolist(),
                    density=rho,
                    rgba=rgba,
                    **common,
                )
    try:
        return spec.compile()
    except ValueError as e:
        raise SimulationError(f"MuJoCo refused the structure: {' '.join(str(e).split())}") from None


def _place(m: mujoco.MjModel, d: mujoco.MjData, blocks: Sequence[SimBlock]) -> None:
    mujoco.mj_resetData(m, d)
    for k, b in enumerate(blocks):
        adr = m.jnt_qposadr[m.body_jntadr[k + 1]]
        d.qpos[adr : adr + 3] = b.pose.position
        d.qpos[adr + 3 : adr + 7] = b.pose.quat


def _contact_blocks(m: mujoco.MjModel, d: mujoco.MjData) -> NDArray[np.int64]:
    """The two block indices (ncon, 2) of the current contacts (:data:`TABLE` for the table)."""
    geoms = np.asarray(d.contact.geom[: d.ncon], dtype=np.int64).reshape(-1, 2)
    return np.asarray(m.geom_bodyid[geoms], dtype=np.int64) - 1


def support_contacts(
    m: mujoco.MjModel, d: mujoco.MjData, blocks: Sequence[SimBlock], gap_m: float = SUPPORT_GAP_M
) -> SupportContacts:
    """What each block rests on at its design pose: MuJoCo's contacts within ``gap_m`` [m] whose normal is
    within 45° of vertical, the lower body supporting the upper one. Leaves ``d`` at the design state,
    the model's contact margins back at 0."""
    _place(m, d, blocks)
    m.geom_margin[:] = gap_m
    try:
        mujoco.mj_forward(m, d)
    finally:
        m.geom_margin[:] = 0.0
    pair = _contact_blocks(m, d)
    nz = np.asarray(d.contact.frame[: d.ncon, 2], dtype=float)
    pos = np.asarray(d.contact.pos[: d.ncon], dtype=float).reshape(-1, 3)
    vertical = np.abs(nz) >= SUPPORT_COS
    # the normal points from geom 1 to geom 2: nz > 0 puts geom 2's body above geom 1's
    lower = np.where(nz > 0, pair[:, 0], pair[:, 1])[vertical]
    upper = np.where(nz > 0, pair[:, 1], pair[:, 0])[vertical]
    pts = pos[vertical]
    n = len(blocks)
    supports = tuple(tuple(sorted({int(x) for x in lower[upper == k]})) for k in range(n))
    points = tuple(pts[upper == k] for k in range(n))
    coms = np.asarray(d.xipos[1 : n + 1], dtype=float).copy()
    masses = np.asarray(m.body_mass[1 : n + 1], dtype=float).copy()
    return SupportContacts(supports, points, pts[lower == TABLE], coms, masses)


def _margins(sc: SupportContacts) -> tuple[list[float | None], float | None]:
    per: list[float | None] = [
        hull_margin(pts[:, :2], com[:2]) if len(pts) else None
        for pts, com in zip(sc.points, sc.coms, strict=True)
    ]
    if any(v is None for v in per):
        return per, None
    com = sc.masses @ sc.coms / float(np.sum(sc.masses))
    if not len(sc.table_points):
        return per, None
    whole = hull_margin(sc.table_points[:, :2], com[:2])
    values = [v for v in per if v is not None]
    return per, float(min([*values, whole]))


def settle(blocks: Sequence[SimBlock], cfg: SettleConfig | None = None) -> SettleResult:
    """Release ``blocks`` at rest at their design poses on the table and simulate ``cfg.settle_s`` [s].

    One ``mj_step`` call runs the whole settle (no Python loop per physics step); the contacts are counted
    once, at the end. Deterministic: the same blocks give the same result.

    Raises:
        ConfigError: no blocks, or a bad density or configuration.
        SimulationError: MuJoCo refuses the model, or rendering was asked for and is unavailable.
    """
    c = cfg or SettleConfig()
    m = build_model(blocks, c.render)
    d = mujoco.MjData(m)
    sc = support_contacts(m, d, blocks, c.support_gap_m)
    margins, margin = _margins(sc)
    _place(m, d, blocks)
    adrs = [int(m.jnt_qposadr[m.body_jntadr[k + 1]]) for k in range(len(blocks))]
    perturb_positions(d.qpos, [a + i for a in adrs for i in range(3)], [len(blocks)])
    mujoco.mj_forward(m, d)
    mujoco.mj_step(m, d, nstep=max(1, round(c.settle_s / m.opt.timestep)))
    n = len(blocks)
    finite = bool(np.all(np.isfinite(d.qpos)))
    counts = np.bincount(_contact_blocks(m, d).ravel() + 1, minlength=n + 1)[1:]
    out: list[SettledBlock] = []
    for k, b in enumerate(blocks):
        pos = np.asarray(d.xpos[k + 1], dtype=float)
        quat = np.asarray(d.xquat[k + 1], dtype=float)
        if finite:
            moved = float(np.linalg.norm(pos - b.pose.p))
            turned = math.degrees(quat_angle(quat, b.pose.q))
            pose = Pose.from_arrays(pos, quat)
        else:
            moved, turned, pose = math.inf, 180.0, b.pose
        ok = finite and moved < STABLE_MOVE_M and turned < STABLE_TURN_DEG
        out.append(SettledBlock(pose, moved, turned, int(counts[k]), sc.supports[k], margins[k], ok))
    png = _render(m, d, blocks, c.render) if c.render is not None else None
    raised = np.flatnonzero(np.asarray(d.warning.number))
    warnings = tuple(mujoco.mjtWarning(int(i)).name for i in raised)
    return SettleResult(tuple(out), all(b.stable for b in out), margin, float(c.settle_s), warnings, png)


def _render(m: mujoco.MjModel, d: mujoco.MjData, blocks: Sequence[SimBlock], r: RenderConfig) -> bytes:
    import cv2

    pts = np.concatenate([b.points_world() for b in blocks])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    cam = mujoco.MjvCamera()
    cam.lookat[:] = 0.5 * (lo + hi)
    cam.distance = 1.6 * max(float(np.linalg.norm(hi - lo)), 0.05) + 0.1
    cam.azimuth, cam.elevation = r.azimuth_deg, r.elevation_deg
    try:
        with mujoco.Renderer(m, r.height, r.width) as renderer:
            renderer.update_scene(d, camera=cam)
            img = renderer.render()
    except Exception as e:  # no OpenGL context (MUJOCO_GL unset or unusable): say so, in one line
        raise SimulationError(
            f"rendering unavailable (set MUJOCO_GL=egl): {' '.join(str(e).split())}"
        ) from None
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(img[:, :, ::-1]))
    if not ok:
        raise SimulationError("PNG encoding failed")
    return bytes(buf.tobytes())


__all__ = [
    "DEFAULT_DENSITY_KG_M3",
    "SUPPORT_GAP_M",
    "TABLE",
    "BoxShape",
    "HullShape",
    "LibraryShape",
    "RenderConfig",
    "SettleConfig",
    "SettleResult",
    "SettledBlock",
    "Shape",
    "SimBlock",
    "SupportContacts",
    "build_model",
    "hull_margin",
    "settle",
    "support_contacts",
]
