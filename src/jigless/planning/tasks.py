"""Task planning (seed 000 §III.B): each plan step becomes primitive actions — reach, grasp, place, insert —
each defined by the gripper's 6-D pose. Poses here are relative to where the skills localise things."""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

from jigless.cad.plan import AssemblyStep, JointType
from jigless.sim.gripper import PAD_HALF

PAD_CLEARANCE_M = 0.005
"""Lowest gap between the finger pads and the table when grasping [m]."""
MIN_PAD_CONTACT_M = 0.006
"""Least height of pad in contact with a grasped part [m]."""
APPROACH_M = 0.03
"""Height above the seated pose at which the place action ends and insertion starts [m]."""
LIFT_M = 0.10
"""Height of lifts and transfers above the top of the assembly [m]."""
SNAP_FORCE_MARGIN = 1.6
"""A snap fit is pushed with this multiple of its required force [-]."""
MAX_PUSH_N = 45.0
"""Never push harder than this [N] (below the seed-001 abort limit of 50 N)."""


class Action(StrEnum):
    REACH = "reach"
    GRASP = "grasp"
    PLACE = "place"
    INSERT = "insert"


@dataclass(frozen=True)
class Primitive:
    """A primitive action: its kind, the TCP height above the located reference [m] and the push force [N]."""

    action: Action
    tcp_height: float
    force_n: float = 0.0


def grasp_height(bottom_z: float, top_z: float, obstacle_top_z: float | None = None) -> float:
    """TCP height above a part's bottom for grasping [m], from the CAD part size.

    The part's mid-height, raised so the pads clear the table and, once the part is seated,
    ``obstacle_top_z`` — the highest top of the parts below that are as wide as this one (product frame) —
    but never so high that less than :data:`MIN_PAD_CONTACT_M` of the pads holds the part.

    Raises:
        PlanError: the part is too short to be held clear of the table or the parts below.
    """
    h = top_z - bottom_z
    low = PAD_HALF[2] + PAD_CLEARANCE_M
    if obstacle_top_z is not None:
        low = max(low, obstacle_top_z - bottom_z + PAD_HALF[2] + PAD_CLEARANCE_M)
    high = h + PAD_HALF[2] - MIN_PAD_CONTACT_M
    if low > high:
        from jigless.errors import PlanError

        raise PlanError(f"a part {h * 1e3:.1f} mm tall cannot be grasped clear of what lies below it")
    return min(max(0.5 * h, low), high)


def primitives(
    step: AssemblyStep,
    part_bottom_z: float,
    part_top_z: float,
    seat_bottom_z: float,
    obstacle_top_z: float | None = None,
) -> list[Primitive]:
    """The primitive actions of one step; heights are world z of the TCP [m].

    Args:
        part_bottom_z, part_top_z: the moving part's bottom and top in the product frame [m].
        seat_bottom_z: the world height of the part's bottom when seated [m].
        obstacle_top_z: see :func:`grasp_height`.
    """
    g = grasp_height(part_bottom_z, part_top_z, obstacle_top_z)
    seat = seat_bottom_z + g
    j = step.joint
    force = 0.0
    if j.type == JointType.SNAP_FIT:
        force = min(MAX_PUSH_N, SNAP_FORCE_MARGIN * j.required_force)
    return [
        Primitive(Action.REACH, 0.0),
        Primitive(Action.GRASP, g),
        Primitive(Action.PLACE, seat + APPROACH_M),
        Primitive(Action.INSERT, seat, force),
    ]
