"""Product knowledge taken from CAD: parts, their mass properties and their cylindrical features.

All quantities are SI (m, kg) in the world frame of the assembled product (z up), converted once on reading.
These types hold plain numbers and arrays only, so they pickle across processes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from jigless.cad.materials import Material
from jigless.pose import Pose

Arr = NDArray[np.float64]


@dataclass(frozen=True)
class CylinderFeature:
    """A full cylindrical surface of a part.

    Attributes:
        radius: [m].
        axis: unit direction of the cylinder axis (world frame), oriented so that it points up (z >= 0).
        origin: point on the axis at the start of the extent [m] (world).
        length: extent along ``axis`` from ``origin`` [m].
        inward: True for a hole (material outside the surface), False for a shaft (material inside).
    """

    radius: float
    axis: tuple[float, float, float]
    origin: tuple[float, float, float]
    length: float
    inward: bool

    @property
    def end(self) -> Arr:
        return np.asarray(self.origin) + self.length * np.asarray(self.axis)

    def axial_range(self, axis: Arr, point: Arr) -> tuple[float, float]:
        """Extent of this feature as parameters along the line ``point + t·axis`` [m]."""
        t0 = float(np.dot(np.asarray(self.origin) - point, axis))
        t1 = float(np.dot(self.end - point, axis))
        return (min(t0, t1), max(t0, t1))


@dataclass(frozen=True)
class ConeFeature:
    """A full conical surface (a chamfer) of a part; radii [m] at ``origin`` and at the far end."""

    radius0: float
    radius1: float
    axis: tuple[float, float, float]
    origin: tuple[float, float, float]
    length: float
    inward: bool


@dataclass(frozen=True)
class Mesh:
    """A triangle mesh: ``vertices`` (N, 3) [m] in the world frame and ``faces`` (M, 3) indices."""

    vertices: Arr
    faces: NDArray[np.int32]


@dataclass(frozen=True)
class Part:
    """One solid instance of the product, in its assembled world placement.

    Attributes:
        name: unique name (from the file; made unique where names repeat or are missing).
        bbox_min, bbox_max: world axis-aligned bounding box [m].
        volume: [m^3].
        material: the part material (density [kg/m^3], friction).
        mass: [kg].
        center_of_mass: world [m].
        inertia: 3×3 inertia tensor about the centre of mass, world axes [kg·m^2].
        cylinders: full cylindrical surfaces (holes and shafts).
        cones: full conical surfaces (chamfers).
        placement: the instance's placement in the product (world), as read from the file.
        mesh: tessellation in world coordinates, for the scene.
    """

    name: str
    bbox_min: tuple[float, float, float]
    bbox_max: tuple[float, float, float]
    volume: float
    material: Material
    mass: float
    center_of_mass: tuple[float, float, float]
    inertia: Arr
    cylinders: tuple[CylinderFeature, ...]
    cones: tuple[ConeFeature, ...]
    placement: Pose
    mesh: Mesh = field(repr=False)

    @property
    def size(self) -> Arr:
        """Bounding-box edge lengths [m]."""
        return np.asarray(self.bbox_max) - np.asarray(self.bbox_min)

    @property
    def bbox_center(self) -> Arr:
        return 0.5 * (np.asarray(self.bbox_max) + np.asarray(self.bbox_min))


@dataclass(frozen=True)
class Product:
    """A product read from a STEP file: its parts (flattened instances) and provenance."""

    name: str
    parts: tuple[Part, ...]
    source: Path | None = None
    units: str = "m"
    file_units: str = "mm"
    assembly_tree: tuple[tuple[str, ...], ...] = ()
    """Per part, the names of the assemblies it sits in, outermost first."""

    def part(self, name: str) -> Part:
        for p in self.parts:
            if p.name == name:
                return p
        from jigless.errors import UnknownNameError

        raise UnknownNameError("part", name, [p.name for p in self.parts])

    @property
    def names(self) -> list[str]:
        return [p.name for p in self.parts]
