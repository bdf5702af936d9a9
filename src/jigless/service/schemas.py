"""The bridge's wire format: pydantic models of COMPAS data and of the requests.

Geometry travels as COMPAS data, the dictionaries that ``obj.__data__`` gives and ``Cls.__from_data__(d)``
reads in Rhino/Grasshopper (COMPAS 2): a :class:`FrameData` is ``Frame.__data__``
(``{"point", "xaxis", "yaxis"}``), a :class:`BoxData` is ``Box.__data__`` (``xsize``, ``ysize``, ``zsize``
and its centre ``frame``), a :class:`MeshData` is ``Mesh.__data__`` (``vertex``, ``face``, and COMPAS's
attribute tables, which are ignored).

Units: COMPAS geometry carries none. A :class:`StructureIn` says its own in ``units`` (``"mm"``, the
default, as Rhino models usually are, or ``"m"``); every length of its geometry (points, box sizes, mesh
vertices, clearances) is in that unit, and every frame that comes back is too. Quantities with a unit in
their name (``displacement_mm``, ``rotation_deg``, ``settle_s``, ``density_kg_m3``) are in that unit
whatever ``units`` says. The service works in metres inside (:mod:`jigless.service.convert`).

The response models live in :mod:`jigless.service.results`.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from jigless.samples.blocks import BLOCKS

MAX_BLOCKS = 64
"""Most blocks in one structure."""
MAX_MESH_VERTICES = 5_000
"""Most vertices of one mesh block."""
MAX_MESH_FACES = 10_000
"""Most faces of one mesh block."""
MAX_SETTLE_S = 5.0
"""Longest settle a request may ask for [s]."""
MAX_COORD_M = 10.0
"""Every point lies within this of the design origin, on each axis [m]."""
MIN_SIZE_M, MAX_SIZE_M = 1e-3, 2.0
"""A block's extent on each axis lies in this range [m] (MuJoCo misbehaves with tiny or huge bodies)."""
MIN_DENSITY, MAX_DENSITY = 10.0, 25_000.0
"""Allowed densities [kg/m³] (balsa to tungsten)."""
MAX_SEED = 2**31 - 1
"""Largest build seed."""

Units = Literal["mm", "m"]
UNIT_M: dict[str, float] = {"mm": 1e-3, "m": 1.0}
"""Metres per unit."""

Finite = Annotated[float, Field(allow_inf_nan=False)]
Vector = tuple[Finite, Finite, Finite]


class Strict(BaseModel):
    """A model that refuses unknown fields (a typo is an error, not silently ignored)."""

    model_config = ConfigDict(extra="forbid")


class FrameData(Strict):
    """A COMPAS ``Frame`` (``Frame.__data__``): origin ``point`` and two axes. As COMPAS does, ``xaxis`` is
    normalised and ``yaxis`` made orthogonal to it; z is x × y. Lengths in the structure's units."""

    point: Vector = Field(description="origin, in the structure's units")
    xaxis: Vector = Field(description="x axis (any length > 0)")
    yaxis: Vector = Field(description="a vector in the xy plane, not parallel to xaxis")

    @model_validator(mode="after")
    def _axes(self) -> FrameData:
        nx = math.hypot(*self.xaxis)
        ny = math.hypot(*self.yaxis)
        if not (nx > 1e-9 and ny > 1e-9):
            raise ValueError("frame axes must not be zero vectors")
        sx, sy = max(abs(v) for v in self.xaxis), max(abs(v) for v in self.yaxis)
        x, y = [v / sx for v in self.xaxis], [v / sy for v in self.yaxis]  # (no overflow near 1e308)
        cross = (x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0])
        if math.hypot(*cross) < 1e-6 * math.hypot(*x) * math.hypot(*y):
            raise ValueError("frame xaxis and yaxis must not be parallel")
        return self


class BoxData(Strict):
    """A COMPAS ``Box`` (``Box.__data__``): edge lengths along its frame's axes, its frame at its centre."""

    xsize: Finite = Field(gt=0, description="edge along the frame's x axis, in the structure's units")
    ysize: Finite = Field(gt=0, description="edge along y")
    zsize: Finite = Field(gt=0, description="edge along z")
    frame: FrameData


class VertexData(BaseModel):
    """A COMPAS mesh vertex's attributes: x, y, z (others are ignored)."""

    model_config = ConfigDict(extra="allow")

    x: Finite
    y: Finite
    z: Finite


class MeshData(BaseModel):
    """A COMPAS ``Mesh`` (``Mesh.__data__``): vertices by key, faces as lists of vertex keys. Only
    ``vertex`` and ``face`` are read; COMPAS's other tables (attributes, ``facedata``, ...) are allowed and
    ignored. **MuJoCo collides a mesh as the convex hull of its vertices** (mass and inertia are the
    hull's too): the faces only have to be consistent, they do not shape the solid."""

    model_config = ConfigDict(extra="allow")

    vertex: dict[str, VertexData] = Field(
        min_length=4, max_length=MAX_MESH_VERTICES, description="vertex key → {x, y, z}"
    )
    face: dict[str, list[int]] = Field(
        min_length=1, max_length=MAX_MESH_FACES, description="face key → vertex keys (3 or more)"
    )

    @model_validator(mode="after")
    def _faces(self) -> MeshData:
        keys = set(self.vertex)
        for fk, f in self.face.items():
            if len(f) < 3:
                raise ValueError(f"mesh face {fk} has {len(f)} vertices (needs 3 or more)")
            bad = [v for v in f if str(v) not in keys]
            if bad:
                raise ValueError(f"mesh face {fk} refers to vertex {bad[0]}, which the mesh does not have")
        return self


class BoxBlock(Strict):
    """A box block: COMPAS Box data (its frame is its pose)."""

    kind: Literal["box"]
    box: BoxData
    density_kg_m3: Finite | None = Field(
        default=None, ge=MIN_DENSITY, le=MAX_DENSITY, description="[kg/m³]; default 600 (wood)"
    )


class MeshBlock(Strict):
    """A convex block: COMPAS Mesh data whose vertices are in ``frame``'s coordinates. Displacement is
    measured at the frame's origin: put the frame at the part (e.g. its centroid)."""

    kind: Literal["mesh"]
    mesh: MeshData
    frame: FrameData
    density_kg_m3: Finite | None = Field(default=None, ge=MIN_DENSITY, le=MAX_DENSITY, description="[kg/m³]")


class LibraryBlock(Strict):
    """A block of jigless's library (``jigless.samples.blocks.BLOCKS``: ``"sl"`` the interlocking SL-block,
    ``"module"`` the 3×2×1-cell brick; 25 mm cells), posed by ``frame`` at the centre of its cells'
    bounding box, axes along its grid. Its collision geometry is one box per cell with the joint
    clearance kept (each exposed face inset by half of it)."""

    kind: Literal["library"]
    name: str = Field(description="registry name", json_schema_extra={"enum": list(sorted(BLOCKS))})
    frame: FrameData
    clearance: Finite | None = Field(
        default=None, ge=0, description="total joint clearance, in the structure's units; default 1 mm"
    )
    density_kg_m3: Finite | None = Field(default=None, ge=MIN_DENSITY, le=MAX_DENSITY, description="[kg/m³]")

    @field_validator("name")
    @classmethod
    def _known(cls, v: str) -> str:
        if v not in BLOCKS:
            raise ValueError(f"unknown block {v!r}; valid: {', '.join(sorted(BLOCKS))}")
        return v


class StepRefBlock(Strict):
    """A solid of a STEP file uploaded to ``POST /v1/blocks/from-step`` (its answer's ``upload``), posed by
    ``frame`` (the solid's bounding-box centre, the file's axes, as that answer's mesh block): the service
    swaps in the upload's mesh block, scaled to this structure's units. Uploads are kept in memory for the
    :data:`jigless.service.uploads.MAX_UPLOADS` latest files; an unknown ``upload`` is one 422 line."""

    kind: Literal["step"]
    upload: str = Field(pattern=r"^[0-9a-f]{64}$", description="the upload's id (the file's SHA-256)")
    solid: int = Field(ge=0, lt=MAX_BLOCKS, description="the solid's index in the upload's blocks")
    frame: FrameData
    density_kg_m3: Finite | None = Field(
        default=None, ge=MIN_DENSITY, le=MAX_DENSITY, description="[kg/m³]; default the upload's"
    )


BlockIn = Annotated[BoxBlock | MeshBlock | LibraryBlock | StepRefBlock, Field(discriminator="kind")]


class StructureIn(Strict):
    """A structure: blocks resting on a table whose top is the design's z = 0 plane.

    The blocks are released at rest where they are drawn: a block drawn floating falls, one drawn
    interpenetrating is pushed out, and either shows as displacement. The design origin is the robot cell's
    assembly area centre (:data:`jigless.service.convert.DESIGN_ORIGIN_M`)."""

    units: Units = Field(default="mm", description="the unit of every length of the geometry")
    blocks: list[BlockIn] = Field(min_length=1, max_length=MAX_BLOCKS)

    @model_validator(mode="after")
    def _bounds(self) -> StructureIn:
        from jigless.service.convert import check_bounds

        check_bounds(self)
        return self


class CheckRequest(Strict):
    """``POST /v1/structures/check``: settle a structure."""

    structure: StructureIn
    settle_s: Finite = Field(default=1.0, gt=0, le=MAX_SETTLE_S, description="simulated time [s]")
    render: bool = Field(default=False, description="also return a PNG of the settled structure")


class PlanRequest(Strict):
    """``POST /v1/structures/plan``: an assembly sequence for a structure."""

    structure: StructureIn
    settle_s: Finite = Field(
        default=1.0, gt=0, le=MAX_SETTLE_S, description="simulated time of each partial structure's check [s]"
    )


class CostsRequest(Strict):
    """``POST /v1/costs``: the cost measures of a structure."""

    structure: StructureIn
    settle_s: Finite = Field(default=1.0, gt=0, le=MAX_SETTLE_S, description="simulated time [s]")


Placer = Literal["servo", "td3"]


class BuildRequest(Strict):
    """``POST /v1/builds``: build a structure of library blocks in simulation, step by step.

    ``sequence`` lists every block index once, each after the blocks it rests on; omitted, the blocks go
    bottom-up (lowest first, each after its supports; ``/v1/structures/plan`` gives a sequence checked for
    stability)."""

    structure: StructureIn
    sequence: list[Annotated[int, Field(ge=0, lt=MAX_BLOCKS)]] | None = Field(
        default=None, max_length=MAX_BLOCKS, description="block indices in placing order"
    )
    placer: Placer = Field(
        default="servo",
        description="'servo': the observation-only servo; 'td3': the shipped TD3 policy (when it is shipped)",
    )
    seed: int = Field(default=0, ge=0, le=MAX_SEED, description="seed of the placer's episodes")


__all__ = [
    "MAX_BLOCKS",
    "MAX_MESH_VERTICES",
    "MAX_SETTLE_S",
    "UNIT_M",
    "BlockIn",
    "BoxBlock",
    "BoxData",
    "BuildRequest",
    "CheckRequest",
    "CostsRequest",
    "FrameData",
    "LibraryBlock",
    "MeshBlock",
    "MeshData",
    "Placer",
    "PlanRequest",
    "StructureIn",
    "Units",
    "VertexData",
]
