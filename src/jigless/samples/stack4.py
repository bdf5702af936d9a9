"""The seed-000 test product: bottom, shaft, spring, top — four cylindrical parts stacked on one axis.

The shaft snap-fits into the bottom (its hole is a little narrower than the shaft), the spring slides over the
shaft with clearance (peg-in-hole), and the top snap-fits onto the shaft's upper end. The spring is modelled
as a sleeve (a tube): a helix adds nothing to the assembly task but contact cost.
"""

from __future__ import annotations

from dataclasses import dataclass

import cadquery as cq

from jigless.samples.turned import stacked_assembly, turned


@dataclass(frozen=True)
class Stack4Params:
    """Dimensions in [mm] (CAD units); ``interference`` and ``clearance`` are radial, [mm]."""

    bottom_radius: float = 25.0
    bottom_height: float = 20.0
    bottom_hole_depth: float = 10.0
    shaft_radius: float = 5.0
    shaft_length: float = 50.0
    shaft_chamfer: float = 0.8
    spring_outer_radius: float = 10.0
    spring_height: float = 25.0
    top_radius: float = 15.0
    top_height: float = 18.0
    interference: float = 0.15
    clearance: float = 0.40
    material: str = "PLA"
    density_kg_m3: float = 1240.0

    @property
    def shaft_bottom_z(self) -> float:
        return self.bottom_height - self.bottom_hole_depth

    @property
    def spring_bottom_z(self) -> float:
        return self.bottom_height

    @property
    def top_bottom_z(self) -> float:
        return self.bottom_height + self.spring_height


def _shaft_into_top(p: Stack4Params) -> float:
    """How deep [mm] the shaft's upper end enters the top."""
    return p.shaft_bottom_z + p.shaft_length - p.top_bottom_z


def build_stack4(p: Stack4Params) -> cq.Assembly:
    """The assembled product as a CadQuery assembly, parts named bottom, shaft, spring, top."""
    into_top = _shaft_into_top(p)
    if not 0 < into_top < p.top_height:
        raise ValueError("the shaft must end inside the top")
    r_snap = p.shaft_radius - p.interference
    c = p.shaft_chamfer
    bottom = turned(
        [
            (0, 0),
            (p.bottom_radius, 0),
            (p.bottom_radius, p.bottom_height),
            (r_snap, p.bottom_height),
            (r_snap, p.bottom_height - p.bottom_hole_depth),
            (0, p.bottom_height - p.bottom_hole_depth),
        ]
    )
    shaft = turned(
        [
            (0, 0),
            (p.shaft_radius - c, 0),
            (p.shaft_radius, c),
            (p.shaft_radius, p.shaft_length - c),
            (p.shaft_radius - c, p.shaft_length),
            (0, p.shaft_length),
        ]
    )
    r_in = p.shaft_radius + p.clearance
    spring = turned(
        [
            (r_in, 0),
            (p.spring_outer_radius, 0),
            (p.spring_outer_radius, p.spring_height),
            (r_in, p.spring_height),
        ]
    )
    top = turned(
        [
            (0, into_top),
            (r_snap, into_top),
            (r_snap, 0),
            (p.top_radius, 0),
            (p.top_radius, p.top_height),
            (0, p.top_height),
        ]
    )

    return stacked_assembly(
        "stack4",
        [
            ("bottom", bottom, 0.0),
            ("shaft", shaft, p.shaft_bottom_z),
            ("spring", spring, p.spring_bottom_z),
            ("top", top, p.top_bottom_z),
        ],
        p.material,
        p.density_kg_m3,
    )


STACK4_PLASTIC = Stack4Params()
STACK4_METAL = Stack4Params(
    bottom_radius=24.0,
    bottom_height=22.0,
    bottom_hole_depth=11.0,
    shaft_radius=4.5,
    shaft_length=52.0,
    spring_outer_radius=9.5,
    spring_height=26.0,
    top_radius=14.0,
    top_height=17.0,
    interference=0.10,
    clearance=0.35,
    material="316L",
    density_kg_m3=7980.0,
)
