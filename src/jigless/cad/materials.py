"""Materials: density and the contact facts a STEP file does not carry (friction, snap stiffness).

A STEP file may name a material and give its density; friction never travels in STEP, so it comes from this
table by name. Unknown or missing materials fall back to :data:`DEFAULT_MATERIAL` (a generic plastic).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Material:
    """A part material.

    Attributes:
        name: material name as found in the file (or the library name).
        density: mass density in [kg/m^3].
        friction: Coulomb friction coefficient against the other parts and the table [-].
        snap_stiffness: force per metre of radial interference needed to seat a snap fit in this
            material [N/m]; the analyser turns it into a required insertion force.
    """

    name: str
    density: float
    friction: float
    snap_stiffness: float


LIBRARY: dict[str, Material] = {
    m.name: m
    for m in (
        Material("PLA", 1240.0, 0.50, 1.5e5),
        Material("ABS", 1050.0, 0.50, 1.2e5),
        Material("316L", 7980.0, 0.35, 2.5e5),
        Material("steel", 7850.0, 0.35, 2.5e5),
        Material("aluminium", 2700.0, 0.40, 2.0e5),
    )
}

DEFAULT_MATERIAL = Material("default", 1200.0, 0.5, 1.5e5)
"""Used when a file names no material: a generic plastic (density 1200 kg/m^3)."""


def lookup(name: str | None, density: float | None = None) -> Material:
    """The material called ``name`` (case-insensitive), with ``density`` [kg/m^3] from the file if given."""
    base = DEFAULT_MATERIAL
    if name:
        for key, mat in LIBRARY.items():
            if key.lower() == name.strip().lower():
                base = mat
                break
        else:
            base = Material(
                name.strip(),
                DEFAULT_MATERIAL.density,
                DEFAULT_MATERIAL.friction,
                DEFAULT_MATERIAL.snap_stiffness,
            )
    if density is not None and density > 0:
        return Material(base.name, float(density), base.friction, base.snap_stiffness)
    return base
