"""A place skill that inserts with a force-guided insertion strategy (:data:`~jigless.skills.insertion.
STRATEGIES`), so that any grasp can be paired with any strategy (``skill_set(name, insert=...)``).

For a peg-in-hole step, :class:`InsertSkill` localises the receiving part's top face the way the CAD-guided
place does (near where the base was left), aims the held part's axis at it plus the CAD offset, tells the
strategy what CAD says of the joint (:class:`~jigless.skills.insertion.InsertionTask`: the mate's top as the
entry face, the travel from there to the seat as the depth, the diameters, the grasp height) and runs it; then
it releases the part and lifts clear. The strategy's own camera look is off (the skill has localised). The
tilt touch is off by default (:data:`ASSEMBLY_PARAMS`); asked for, it runs only where the receiving part
carries the hole — a flat face beside it to touch — not where the held part goes over a shaft (the spring of
the stack4 samples), where there is nothing beside the hole to touch.

Every other step (the base, snap fits) is the paired place skill's: a snap fit is pushed home with a
multiple of the plan's required force (up to 45 N) and pressed with the jaws' tips, and a stall on its lip
is the fit, not a miss. The strategies search and insert with a few newtons under a 50 N abort and read
a stall on the face as a miss — on a snap fit they would search off an aligned part (see
``place_insert_at``) and could not seat it. So a snap fit falls back to the CAD insertion.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from jigless.cad.plan import AssemblyStep, JointType
from jigless.planning.tasks import LIFT_M, Action, primitives
from jigless.pose import Pose, finger_axis, tool_down
from jigless.sim.cell import Cell
from jigless.skills.base import Skill, SkillResult
from jigless.skills.cad_guided import AREA_SEARCH_M, CadPlaceInsert, step_geometry
from jigless.skills.insertion import InsertionParams, InsertionTask, run_strategy
from jigless.skills.insertion import strategy as find_strategy
from jigless.skills.knowledge import Knowledge, Memory
from jigless.skills.localize import locate

ASSEMBLY_PARAMS = InsertionParams(localise=False, tilt_touch=False)
"""The strategies' parameters in an assembly: the skill localises the receiving part itself, and a part
grasped upright from its feeder needs no tilt touch (measured on peghole-c021 in the assembly cell: the
touch read 12–14° of tilt from an upright grasp and the corrected shaft was knocked over)."""


class InsertSkill:
    """Place and insert: insertion strategy ``strategy`` for peg-in-hole steps, ``other`` (default: the
    CAD-guided place) for every other step.

    Args:
        strategy: a key of :data:`~jigless.skills.insertion.STRATEGIES` (else UnknownNameError).
        other: the place skill of the base and the snap fits.
        params: the strategy's thresholds; ``localise`` is ignored (the skill localises), ``tilt_touch``
            applies only where the receiving part carries the hole.
    """

    def __init__(self, strategy: str, other: Skill | None = None, params: InsertionParams | None = None):
        find_strategy(strategy)  # an unknown name fails here, not in the middle of a trial
        self.strategy = strategy
        self.name = f"insert_{strategy}"
        self.other = other if other is not None else CadPlaceInsert()
        self.params = params or ASSEMBLY_PARAMS

    @property
    def weight_files(self) -> tuple[Path, ...]:
        """The model files the skill acts with: those of the place it leaves the other steps to."""
        return tuple(getattr(self.other, "weight_files", ()))

    def run(self, cell: Cell, step: AssemblyStep, knowledge: Knowledge, memory: Memory) -> SkillResult:
        j = step.joint
        if j.type != JointType.PEG_IN_HOLE:
            return self.other.run(cell, step, knowledge, memory)
        t0 = cell.time
        plan = knowledge.plan
        facts = knowledge.parts[step.part]
        recv = knowledge.parts[j.receiving or plan.base]
        base = knowledge.parts[plan.base]
        down = tool_down()
        lift_z = max(f.top_z for f in knowledge.parts.values()) - base.bottom_z
        # carry the part high while the camera looks, so it never hides the target
        cell.move_linear(Pose.from_arrays((*cell.tool_pose().position[:2], lift_z + LIFT_M), down))
        near = memory.base_xy or knowledge.assembly_area
        found = locate(cell, recv.top_z - base.bottom_z, near, AREA_SEARCH_M, recv.outer_radius)
        if found is None:
            return SkillResult(False, cell.time - t0, {"reason": f"{recv.name} not found"})
        # CAD offset from the receiving part's top-face centre to the moving part's axis
        aim = (found[0] + facts.axis_xy[0] - recv.axis_xy[0], found[1] + facts.axis_xy[1] - recv.axis_xy[1])
        ux, uy = finger_axis(0.0)  # the TCP goes where the part's axis should, less its offset in the jaws
        hole = (aim[0] - memory.in_hand_offset_m * ux, aim[1] - memory.in_hand_offset_m * uy)
        geometry = step_geometry(step, knowledge)
        prims = {p.action: p for p in primitives(step, *geometry)}
        entry_z = recv.top_z - base.bottom_z  # the mate's top: where the held part first meets it
        task = InsertionTask(
            hole_xy=hole,
            surface_z=entry_z,
            hole_d=2.0 * j.hole_radius,
            shaft_d=2.0 * j.shaft_radius,
            depth_m=entry_z - geometry[3],  # from the entry to the part's seated bottom (CAD)
            grasp_from_bottom_m=prims[Action.GRASP].tcp_height,
            yaw_rad=0.0,
            face_radius_m=recv.outer_radius,
        )
        params = self.params
        tilt = params.tilt_touch and not j.moving_feature_inward
        if params.localise or params.tilt_touch != tilt:
            params = replace(params, localise=False, tilt_touch=tilt)
        out = run_strategy(self.strategy, cell, task, params)
        cell.release()
        cell.set_payload(0.0)
        here = cell.tool_pose().position
        cell.move_linear(Pose.from_arrays((here[0], here[1], lift_z + LIFT_M), down))
        info: dict[str, object] = {
            "located_xy": found,
            "aim_xy": (round(aim[0], 6), round(aim[1], 6)),
            "strategy": self.strategy,
            "aborted": out.aborted,
            "max_force_n": round(out.max_force_n, 3),
            **{k: v for k, v in out.info.items() if not k.startswith(("t_", "f_"))},
        }
        return SkillResult(out.claimed, cell.time - t0, info)
