"""Building blocks of the sample products: turned parts and their assembly, with materials that survive
OpenCASCADE's STEP writer."""

from __future__ import annotations

import cadquery as cq


def turned(profile: list[tuple[float, float]]) -> cq.Solid:
    """A turned part: the closed (radius, z) profile [mm] revolved about the z axis.

    Revolving (rather than drilling and chamfering) gives one clean solid, and OpenCASCADE's STEP writer
    keeps the material of such solids (it drops it on boolean results).
    """
    wp = cq.Workplane("XZ").polyline(profile).close().revolve(360, (0, 0, 0), (0, 1, 0))
    solid = wp.val()
    if not isinstance(solid, cq.Solid):
        raise TypeError("revolving a closed profile gave no solid")
    return solid


def stacked_assembly(
    name: str, parts: list[tuple[str, cq.Solid, float]], material: str, density_kg_m3: float
) -> cq.Assembly:
    """An assembly of ``(name, solid, z offset [mm])`` parts on one axis, all of one material."""
    assy = cq.Assembly(name=name)
    for part, solid, z in parts:
        # OpenCASCADE's STEP writer attaches equal material objects to one part only: make each distinct.
        mat = cq.Material(
            material, description=f"{material} {part}", density=density_kg_m3 / 1000.0, densityUnit="g/cm^3"
        )
        assy.add(solid, name=part, material=mat, loc=cq.Location((0, 0, z)))
    return assy
