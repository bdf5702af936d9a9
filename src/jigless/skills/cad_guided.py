"""Baseline skills, CAD-guided and not learned: localise with the wrist camera, grasp at the part's centre,
place and insert at the localised target plus the CAD offset. They see only the Cell and the Knowledge."""

from __future__ import annotations

import numpy as np

from jigless.cad.plan import AssemblyStep, JointType
from jigless.planning.tasks import LIFT_M, Action, PadGeometry, Primitive, primitives
from jigless.pose import Pose, tool_down
from jigless.sim.cell import Cell, MotionResult
from jigless.sim.gripper import PADS
from jigless.skills.base import SkillResult
from jigless.skills.insertion import press_along
from jigless.skills.knowledge import Knowledge, Memory, PartFacts
from jigless.skills.localize import locate
from jigless.skills.search import spiral

FEEDER_SEARCH_M = 0.045
"""Search radius around a feeder slot [m] (half the slot pitch)."""
AREA_SEARCH_M = 0.085
"""Search radius around the assembly area [m] (covers the 5 cm displacement and the part)."""
GRASP_WIDTH_TOL_M = 0.004
"""A grasp is claimed when the jaws stop within this of the part's diameter [m]."""
INSERT_TOL_M = 0.0015
"""Insertion is claimed when the TCP ends within this of its seated height [m]."""


GRASP_APPROACH_M = 0.004
"""The jaws close at full speed until their pads are this much wider than the part (CAD) [m] ..."""
GRASP_CONTACT_SPEED_MPS = 0.03
"""... then onto it at this speed per jaw [m/s]: at 0.1 m/s the pads' impact squeezed a light 8 mm shaft up
1.7 mm in the jaws in 3 of 120 development trials (it then missed its snap fit)."""
DESCENT_SPEED_MPS = 0.25
"""Mean speed of the straight descents to a grasp (the open pads clear of the part by the CAD widths) and
to the place height (the part clear of its mate) [m/s]."""
STALL_S = 0.2
"""A push that has moved the part less than the cell's stall distance over this long has done what it can
[s] (the place, insertion and press end there instead of at their timeouts)."""
PAD_REACH_M = 0.001
"""Parts below narrower than the moving part by more than this are clear of the finger pads [m]."""


def step_geometry(
    step: AssemblyStep, kn: Knowledge
) -> tuple[PadGeometry, float, float, float, float | None, float | None, float]:
    """What :func:`primitives` plans ``step`` from: the cell's finger pads, and the CAD sizes — the part's
    bottom and top, its seated bottom above the table, the top of the parts below as wide as it, the
    sub-assembly's top and the part's radius [m]."""
    facts = kn.parts[step.part]
    base = kn.parts[kn.plan.base]
    seat_bottom = facts.bottom_z - base.bottom_z
    below = [kn.parts[s.part] for s in kn.plan.steps[: step.index]]
    wide = [p.top_z for p in below if p.outer_radius > facts.outer_radius - PAD_REACH_M]
    top = max((p.top_z for p in below), default=None)
    return (
        PADS,
        facts.bottom_z,
        facts.top_z,
        seat_bottom,
        (max(wide) if wide else None),
        top,
        facts.outer_radius,
    )


class CadGrasp:
    """Grasp a part from its feeder: localise its top face, close on it at the CAD grasp height, lift."""

    name = "cad_grasp"

    def run(self, cell: Cell, step: AssemblyStep, knowledge: Knowledge, memory: Memory) -> SkillResult:
        t0 = cell.time
        facts = knowledge.parts[step.part]
        prims = {p.action: p for p in primitives(step, *step_geometry(step, knowledge))}
        xy = locate(cell, facts.height, knowledge.feeder_xy[step.part], FEEDER_SEARCH_M, facts.outer_radius)
        if xy is None:
            return SkillResult(False, cell.time - t0, {"reason": "part not found at its feeder"})
        cell.release()
        width = grasp_at(cell, facts, prims[Action.GRASP].tcp_height, xy, tool_down())
        ok = abs(width - 2 * facts.outer_radius) < GRASP_WIDTH_TOL_M
        return SkillResult(ok, cell.time - t0, {"located_xy": xy, "jaw_width_m": width})


class CadPlaceInsert:
    """Place the held part over its localised target and insert it: straight down for the base, compliant
    and force-free for peg-in-hole, compliant with a push for snap fits."""

    name = "cad_place_insert"

    def run(self, cell: Cell, step: AssemblyStep, knowledge: Knowledge, memory: Memory) -> SkillResult:
        t0 = cell.time
        facts = knowledge.parts[step.part]
        down = tool_down()
        j = step.joint
        lift_z = (
            max(f.top_z for f in knowledge.parts.values()) - knowledge.parts[knowledge.plan.base].bottom_z
        )
        info: dict[str, object] = {}
        if j.type == JointType.BASE:
            target = knowledge.assembly_area
        else:
            recv = knowledge.parts[j.receiving or knowledge.plan.base]
            base = knowledge.parts[knowledge.plan.base]
            near = memory.base_xy or knowledge.assembly_area
            # carry the part high while the camera looks, so it never hides the target
            cell.move_linear(Pose.from_arrays((*cell.tool_pose().position[:2], lift_z + LIFT_M), down))
            found = locate(cell, recv.top_z - base.bottom_z, near, AREA_SEARCH_M, recv.outer_radius)
            if found is None:
                return SkillResult(False, cell.time - t0, {"reason": f"{recv.name} not found"})
            # CAD offset from the receiving part's top-face centre to the moving part's axis
            off = (facts.axis_xy[0] - recv.axis_xy[0], facts.axis_xy[1] - recv.axis_xy[1])
            target = (found[0] + off[0], found[1] + off[1])
            info["located_xy"] = found
            info["aim_xy"] = (round(target[0], 6), round(target[1], 6))  # where the part's axis is to go
        reached, res = place_insert_at(cell, step, knowledge, target, down)
        if j.type == JointType.BASE:
            memory.base_xy = target
        info["reached"] = bool(res.reached)
        return SkillResult(reached, cell.time - t0, info)


Quat = tuple[float, float, float, float]


def declare_payload(cell: Cell, facts: PartFacts, tcp_z: float) -> None:
    """Declare the held part's CAD mass and centre of mass to the controllers and the wrist sensor, for a
    part standing on the table grasped with the TCP ``tcp_z`` [m] above its bottom (tool z points down)."""
    cell.set_payload(facts.mass, (0.0, 0.0, tcp_z - (facts.com_z - facts.bottom_z)))


def grasp_at(cell: Cell, facts: PartFacts, tcp_z: float, xy: tuple[float, float], down: Quat) -> float:
    """The top-down grasp motion: over the part, down to ``tcp_z`` [m], close, declare the payload (CAD mass
    and centre of mass, tool z down), lift; returns the jaw width [m] the jaws stopped at."""
    cell.move_to(Pose.from_arrays((xy[0], xy[1], facts.height + 0.05), down))
    with cell.phase("grasp"):
        cell.move_linear(Pose.from_arrays((xy[0], xy[1], tcp_z), down), speed_mps=DESCENT_SPEED_MPS)
        cell.grip(2 * facts.outer_radius + GRASP_APPROACH_M, GRASP_CONTACT_SPEED_MPS)
        width = cell.gripper_width()
        declare_payload(cell, facts, tcp_z)
        cell.move_linear(Pose.from_arrays((xy[0], xy[1], facts.height + LIFT_M), down))
    return width


def place_insert_at(
    cell: Cell,
    step: AssemblyStep,
    kn: Knowledge,
    target: tuple[float, float],
    down: Quat,
    search_radius_m: float = 0.0,
    search_xy: tuple[float, float] | None = None,
) -> tuple[bool, MotionResult]:
    """The place-and-insert motion of ``step`` at TCP ``target`` (x, y) [m]: above, down to the CAD place
    height, then straight down for the base, compliant (with the CAD push) for the others; release, lift
    clear of the product. Returns (seated within INSERT_TOL_M, the insertion's motion result).

    With ``search_radius_m`` > 0 the part first touches down lightly; one that stalls on the face (not yet
    engaged in its mate) is slid along a spiral (seed 003's Archimedean spiral, :data:`SEARCH_PITCH_M`
    between turns, up to ``search_radius_m`` [m]) pressing lightly under force control along z until it
    drops, and is then pushed home with the CAD force: a place up to that far off still seats. The spiral
    runs about ``search_xy`` (TCP x, y [m]) where given — a second opinion on where the mate is, e.g. the
    centre of the mating face seen in the heightmap — else about ``target``."""
    prims = {p.action: p for p in primitives(step, *step_geometry(step, kn))}
    lift_z = max(f.top_z for f in kn.parts.values()) - kn.parts[kn.plan.base].bottom_z
    place_z = prims[Action.PLACE].tcp_height
    seat_z = prims[Action.INSERT].tcp_height
    cell.move_to(Pose.from_arrays((target[0], target[1], place_z + LIFT_M * 0.5), down))
    with cell.phase("place"):
        cell.move_linear(Pose.from_arrays((target[0], target[1], place_z), down), speed_mps=DESCENT_SPEED_MPS)
    seat = Pose.from_arrays((target[0], target[1], seat_z), down)
    push = (0.0, 0.0, -prims[Action.INSERT].force_n)
    if step.joint.type != JointType.BASE:
        cell.annotate("insert_push_n", prims[Action.INSERT].force_n)  # the CAD push (a replay draws it)
    lift_xy = target
    if step.joint.type == JointType.BASE:
        with cell.phase("place"):
            res = cell.move_linear(seat.translated((0, 0, 0.001)), speed_mps=0.05)
    elif search_radius_m > 0:
        # touch down lightly first: a part off its mate stalls on the face, where a search still finds it
        # (the full push would shove it into the edge, jam it and push the sub-assembly away)
        light = _force_control_z(cell)  # the push alone presses
        with cell.phase("place"):
            cell.move_compliant(
                seat,
                force=(0.0, 0.0, -SEARCH_PUSH_N),
                speed_mps=0.03,
                timeout_s=0.8,
                stiffness=light,
                stall_s=STALL_S,
            )
        on_face = cell.tool_pose().position[2] > seat_z + step.joint.depth - SEARCH_ENGAGED_M
        lost = on_face and not _spiral_search(cell, search_xy or target, down, search_radius_m)
        # pushed home from where the part went in (the chamfer centres it) or the search found the mate;
        # from the place itself where the search found nothing (a snap fit's lip at its entry stalls an
        # aligned part on the face too, and the search only drags it off)
        here = (target[0], target[1]) if lost else cell.tool_pose().position
        lift_xy = (float(here[0]), float(here[1]))
        home = Pose.from_arrays((here[0], here[1], seat_z), down)
        with cell.phase("insert"):
            res = cell.move_compliant(home, force=push, speed_mps=0.03, timeout_s=2.0, stall_s=STALL_S)
    else:
        with cell.phase("insert"):
            res = cell.move_compliant(seat, force=push, speed_mps=0.03, timeout_s=2.0, stall_s=STALL_S)
    reached = abs(cell.tool_pose().position[2] - seat_z) < INSERT_TOL_M
    cell.release()
    cell.set_payload(0.0)
    if Action.PRESS in prims:
        with cell.phase("press"):
            reached, res = _press(cell, lift_xy, down, prims[Action.PRESS])
    cell.move_linear(Pose.from_arrays((lift_xy[0], lift_xy[1], lift_z + LIFT_M), down))
    return reached, res


PRESS_HOLD_S = 0.5
"""A press holds its force this long at the seated depth [s] (a snap-fit lip gives way under a sustained
push: at 0.2 s one development trial's top stayed 1.1 mm high)."""
PRESS_CLOSE_M = 0.002
"""The jaws close for a press at full speed until their pads are this far apart [m]."""
PRESS_CLEARANCE_M = 0.008
"""The closed jaws start their press this far above the seated part's top face [m]."""


def _press(cell: Cell, xy: tuple[float, float], down: Quat, press: Primitive) -> tuple[bool, MotionResult]:
    """Open jaws up clear of the part, close them, press the part's top face home with their tips and open
    them. Returns (the tips reached the seated part's face, the press's motion). (Lifting the closed tips
    off before opening did worse: 46 against 48 of 50 metal tops seated.)"""
    above = Pose.from_arrays((xy[0], xy[1], press.tcp_height + PRESS_CLEARANCE_M), down)
    cell.move_linear(above, speed_mps=0.05)
    cell.grip(approach_width_m=PRESS_CLOSE_M)  # nothing between the jaws: closed at full speed
    home = Pose.from_arrays((xy[0], xy[1], press.tcp_height), down)
    cell.annotate("press_force_n", press.force_n)
    res = cell.move_compliant(
        home, force=(0.0, 0.0, -press.force_n), speed_mps=0.03, timeout_s=1.0, stall_s=PRESS_HOLD_S
    )
    reached = abs(cell.tool_pose().position[2] - press.tcp_height) < INSERT_TOL_M
    cell.release()
    return reached, res


SEARCH_PITCH_M = 0.001
"""Distance between the turns of the place search's spiral [m] (a mate captures within ≈ ±0.7 mm)."""
SEARCH_STEP_M = 0.0003
"""Arc length between the spiral's points [m]."""
SEARCH_PUSH_N = 5.0
"""Downward force while searching [N]."""
SEARCH_SPEED_MPS = 0.01
"""Speed along the spiral [m/s]."""
SEARCH_TIMEOUT_S = 0.1
"""The search ends this long after the spiral's end [s]."""
SEARCH_DROP_M = 0.0005
"""The part has found its mate when the TCP drops this far below where the push stalled [m]."""
SEARCH_ENGAGED_M = 0.0005
"""A part that stalls less than this into its mate's engagement length sits on the face [m]."""


def _force_control_z(cell: Cell) -> tuple[tuple[float, float, float], float]:
    """The cell's Cartesian stiffness with none along z: a push along z is then pure force control."""
    k, k_rot = cell.cfg.control.cart_stiffness
    return (k, k, 0.0), k_rot


def _spiral_search(cell: Cell, target: tuple[float, float], down: Quat, radius_m: float) -> bool:
    """Slide the stalled part along a spiral about ``target`` pressing down (the insertion strategies'
    pressing motion, :func:`jigless.skills.insertion.press_along`, with the place's own gains), until it
    drops below where it stalled; whether it dropped."""
    z = cell.tool_pose().position[2]
    path = np.asarray(target) + spiral(SEARCH_PITCH_M, radius_m, SEARCH_STEP_M)
    cell.annotate("search_push_n", SEARCH_PUSH_N)
    with cell.phase("search"):
        r = press_along(
            cell,
            path,
            down,
            SEARCH_PUSH_N,
            SEARCH_SPEED_MPS,
            _force_control_z(cell),
            SEARCH_TIMEOUT_S,
            lambda _w, x: bool(x[2] < z - SEARCH_DROP_M),
        )
    return r.stopped  # the guard: it dropped
