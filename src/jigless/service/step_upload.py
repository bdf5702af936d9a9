"""A STEP file in, COMPAS mesh blocks out (``POST /v1/blocks/from-step``).

The uploaded bytes are never trusted: they are read by :func:`jigless.cad.step.read_step`, which checks the
header, the trailer and every real number before OpenCASCADE sees the file, and runs OpenCASCADE in a
forked child with a time limit (:data:`READ_LIMIT_S`), so a file on which it crashes or loops is one
:class:`StepUploadError` line, not a dead or hung service. Each solid of the file becomes one mesh block
of the structure endpoints' wire format (:class:`~jigless.service.schemas.MeshBlock`):

* the mesh is the solid's tessellation (``read_step``'s: 0.05 mm chordal deviation), its vertices shared
  between faces; a tessellation with more than :data:`~jigless.service.schemas.MAX_MESH_VERTICES`
  vertices or :data:`~jigless.service.schemas.MAX_MESH_FACES` faces is replaced by its convex hull (what
  MuJoCo collides anyway), and a hull still over the limits is refused;
* its frame is the centre of the solid's axis-aligned bounding box with the file's axes, so the blocks sit
  where the file puts them (``on_table`` lifts or lowers them all together onto the table, z = 0);
* its density is the file's (or the material library's) when the service accepts it, else the default.

**The simulator collides every mesh block as its convex hull**: ``hull_fill`` (the solid's volume over
its hull's) says how far a part is from convex (1: convex). A concave part, such as an SL-block, behaves
as its hull; send it as a library block, or as several convex parts.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from pydantic import BaseModel, Field, ValidationError

from jigless.errors import ConfigError, JiglessError
from jigless.service.schemas import (
    MAX_BLOCKS,
    MAX_MESH_FACES,
    MAX_MESH_VERTICES,
    UNIT_M,
    StructureIn,
    Units,
)
from jigless.sim.settle import DEFAULT_DENSITY_KG_M3

READ_LIMIT_S = 60.0
"""Longest a STEP upload may take OpenCASCADE to read [s] (a block's file reads in about 0.1 s)."""
WELD_M = 1e-9
"""Tessellation vertices closer than this are one vertex [m] (OpenCASCADE repeats a vertex per face)."""
UPLOAD_NAME = "upload.step"
"""The upload's name in its private temporary directory (error messages say 'the uploaded file')."""


class StepUploadError(ConfigError):
    """An uploaded STEP file that the service cannot turn into blocks (the service answers 422)."""


class StepPart(BaseModel):
    """What became of one solid of the file."""

    name: str = Field(description="the solid's name in the file (made unique)")
    block: int = Field(description="its index in ``structure.blocks``")
    vertices: int = Field(description="vertices of its mesh")
    faces: int = Field(description="faces of its mesh")
    hull: bool = Field(description="the tessellation was over the limits and is replaced by its convex hull")
    hull_fill: float = Field(
        description="the solid's volume over its convex hull's (1: convex; the simulator collides the hull)"
    )
    density_kg_m3: float = Field(description="the density it will be simulated with [kg/m³]")


class StepBlocks(BaseModel):
    """``POST /v1/blocks/from-step``: the file's solids as mesh blocks, ready for the structure endpoints
    (``structure`` is a valid request structure: send it, or its blocks, as they are)."""

    structure: StructureIn
    parts: list[StepPart]
    file_units: str = Field(description="the length unit the file declares (converted on reading)")
    upload: str | None = Field(
        default=None,
        description="the upload's id (the file's SHA-256): a structure block {'kind': 'step', 'upload': "
        "…, 'solid': k, 'frame': …} refers to solid k of this file",
    )


def _weld(vertices: NDArray[np.float64], faces: NDArray[np.int32]) -> tuple[NDArray[Any], NDArray[Any]]:
    """Vertices within :data:`WELD_M` merged; faces that lost a corner dropped."""
    keys = np.round(vertices / WELD_M).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    f = inverse.reshape(-1)[faces]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    return vertices[first], f[keep]


def _hull(vertices: NDArray[np.float64]) -> tuple[NDArray[Any], NDArray[Any], float]:
    """The convex hull's vertices, triangles (indices into them) and volume [m³].

    Raises:
        StepUploadError: the points span no volume.
    """
    from scipy.spatial import ConvexHull, QhullError

    try:
        h = ConvexHull(vertices)
    except (QhullError, ValueError):
        raise StepUploadError("a solid of the uploaded file spans no volume") from None
    index = {int(v): i for i, v in enumerate(h.vertices)}
    tris = np.array([[index[int(v)] for v in s] for s in h.simplices], dtype=np.int64)
    return vertices[h.vertices], tris, float(h.volume)


def compas_mesh(vertices: NDArray[np.float64], faces: NDArray[Any]) -> dict[str, Any]:
    """COMPAS ``Mesh.__data__`` of a triangle mesh (``compas.datastructures.Mesh.__from_data__`` rebuilds
    it); the vertices in whatever unit they are given."""
    return {
        "attributes": {},
        "default_vertex_attributes": {"x": 0.0, "y": 0.0, "z": 0.0},
        "default_edge_attributes": {},
        "default_face_attributes": {},
        "vertex": {
            str(i): {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])} for i, p in enumerate(vertices)
        },
        "face": {str(i): [int(v) for v in f] for i, f in enumerate(faces)},
        "facedata": {str(i): {} for i in range(len(faces))},
        "edgedata": {},
        "max_vertex": len(vertices) - 1,
        "max_face": len(faces) - 1,
    }


def _density(kg_m3: float) -> float | None:
    from jigless.service.schemas import MAX_DENSITY, MIN_DENSITY

    return kg_m3 if math.isfinite(kg_m3) and MIN_DENSITY <= kg_m3 <= MAX_DENSITY else None


def blocks_from_step(data: bytes, units: Units = "mm", on_table: bool = False) -> StepBlocks:
    """The solids of the STEP file ``data`` as mesh blocks in ``units`` (see the module).

    Args:
        data: the file's bytes.
        units: the unit of every length of the answer ("mm" or "m").
        on_table: move every block by the same vertical offset so that the lowest point lies on z = 0.

    Raises:
        StepUploadError: the bytes are not a readable STEP file, hold no solid or too many, or a solid's
            geometry is beyond the service's limits (one line).
    """
    from jigless.cad.step import read_step

    with tempfile.TemporaryDirectory(prefix="jigless-step-") as tmp:
        path = Path(tmp) / UPLOAD_NAME
        path.write_bytes(data)
        try:
            product = read_step(path, timeout_s=min(READ_LIMIT_S, 30.0 + 30.0 * len(data) / 1e6))
        except JiglessError as e:
            raise StepUploadError(str(e).replace(str(path), "the uploaded file")) from None
    if len(product.parts) > MAX_BLOCKS:
        raise StepUploadError(
            f"the uploaded file holds {len(product.parts)} solids; a structure takes at most {MAX_BLOCKS}"
        )
    meshes = []
    for part in product.parts:
        if len(part.mesh.vertices) < 4:
            raise StepUploadError(f"solid {part.name!r} of the uploaded file has no tessellation")
        v, f = _weld(np.asarray(part.mesh.vertices, dtype=float), np.asarray(part.mesh.faces))
        hv, hf, hull_volume = _hull(v)
        replaced = len(v) > MAX_MESH_VERTICES or len(f) > MAX_MESH_FACES or len(f) == 0
        if replaced:
            v, f = hv, hf
            if len(v) > MAX_MESH_VERTICES or len(f) > MAX_MESH_FACES:
                raise StepUploadError(
                    f"solid {part.name!r} of the uploaded file: even its convex hull has {len(v)} vertices "
                    f"and {len(f)} faces (limits {MAX_MESH_VERTICES} and {MAX_MESH_FACES})"
                )
        meshes.append((part, v, f, replaced, min(1.0, part.volume / hull_volume) if hull_volume > 0 else 0.0))
    lift = -min(float(m[1][:, 2].min()) for m in meshes) if on_table else 0.0
    k = UNIT_M[units]
    blocks: list[dict[str, Any]] = []
    parts: list[StepPart] = []
    for i, (part, v, f, replaced, fill) in enumerate(meshes):
        centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
        frame = {
            "point": [float(c) / k for c in centre + np.array([0.0, 0.0, lift])],
            "xaxis": [1.0, 0.0, 0.0],
            "yaxis": [0.0, 1.0, 0.0],
        }
        density = _density(part.material.density)
        block: dict[str, Any] = {"kind": "mesh", "mesh": compas_mesh((v - centre) / k, f), "frame": frame}
        if density is not None:
            block["density_kg_m3"] = density
        blocks.append(block)
        parts.append(
            StepPart(
                name=part.name,
                block=i,
                vertices=len(v),
                faces=len(f),
                hull=replaced,
                hull_fill=fill,
                density_kg_m3=DEFAULT_DENSITY_KG_M3 if density is None else density,
            )
        )
    try:
        structure = StructureIn.model_validate({"units": units, "blocks": blocks})
    except ValidationError as e:
        first = e.errors()[0]
        where = ".".join(str(x) for x in first.get("loc", ()))
        msg = str(first.get("msg", "invalid")).removeprefix("Value error, ")
        at = f"{where}: " if where else ""
        raise StepUploadError(
            f"the uploaded file's geometry is beyond the service's limits: {at}{msg}"
        ) from None
    return StepBlocks(structure=structure, parts=parts, file_units=product.file_units)


__all__ = ["READ_LIMIT_S", "StepBlocks", "StepPart", "StepUploadError", "blocks_from_step", "compas_mesh"]
