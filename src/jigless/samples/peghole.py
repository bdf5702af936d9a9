"""Precision shaft–hole pairs at the sizes of seed 001 Table 2: a 25 mm shaft, 21 mm assembly depth.

The hole part is a round block with a blind bore (with or without a 45° entry chamfer); the shaft is a
plain chamferless cylinder. Clearances are diametral (hole Ø − shaft Ø), as a fit is usually stated: 0.21 mm
(seed 001) and 0.10 mm (the ARTMAP work, seed 004); the radial clearance is half of it.
"""

from __future__ import annotations

from dataclasses import dataclass

import cadquery as cq

from jigless.samples.turned import stacked_assembly, turned


@dataclass(frozen=True)
class PegHoleParams:
    """Dimensions in [mm]."""

    diameter: float = 25.0
    clearance: float = 0.21
    depth: float = 21.0
    chamfer: float = 1.0
    bore_depth: float = 25.0
    peg_length: float = 100.0
    block_radius: float = 40.0
    block_height: float = 30.0
    material: str = "steel"
    density_kg_m3: float = 7850.0


def build_peghole(p: PegHoleParams) -> cq.Assembly:
    """The assembled pair: ``block`` on the table, ``peg`` inserted ``depth`` into its bore."""
    if p.bore_depth <= p.depth or p.chamfer >= p.depth:
        raise ValueError("the bore must be deeper than the assembly depth, the chamfer shallower")
    rb = 0.5 * (p.diameter + p.clearance)
    h, c = p.block_height, p.chamfer
    profile = [(0.0, 0.0), (p.block_radius, 0.0), (p.block_radius, h)]
    profile += [(rb + c, h), (rb, h - c)] if c > 0 else [(rb, h)]
    profile += [(rb, h - p.bore_depth), (0.0, h - p.bore_depth)]
    block = turned(profile)
    rp = 0.5 * p.diameter
    peg = turned([(0.0, 0.0), (rp, 0.0), (rp, p.peg_length), (0.0, p.peg_length)])

    return stacked_assembly(
        "peghole", [("block", block, 0.0), ("peg", peg, h - p.depth)], p.material, p.density_kg_m3
    )


PEGHOLE_VARIANTS: dict[str, PegHoleParams] = {
    "peghole-c021": PegHoleParams(clearance=0.21, chamfer=1.0),
    "peghole-c021-sharp": PegHoleParams(clearance=0.21, chamfer=0.0),
    "peghole-c010": PegHoleParams(clearance=0.10, chamfer=1.0),
    "peghole-c010-sharp": PegHoleParams(clearance=0.10, chamfer=0.0),
}
