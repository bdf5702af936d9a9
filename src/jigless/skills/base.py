"""The Skill protocol and what skills know: sensors come through the Cell, knowledge through Knowledge."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from jigless.cad.plan import AssemblyPlan, AssemblyStep
from jigless.sim.cell import Cell


@dataclass(frozen=True)
class PartFacts:
    """What the CAD says of a part, in the product frame [m]: bottom and top heights, radius of its outer
    outline, the (x, y) of its top face's centre relative to its bounding-box centre, its mass [kg], the
    height of its centre of mass, and the top of the material on its axis (None: hollow along the axis or
    not a turned part) — what a camera looking down the assembled axis sees of it."""

    name: str
    bottom_z: float
    top_z: float
    outer_radius: float
    axis_xy: tuple[float, float]
    mass: float = 0.0
    com_z: float = 0.0
    axis_top_z: float | None = None

    @property
    def height(self) -> float:
        return self.top_z - self.bottom_z


@dataclass(frozen=True)
class Knowledge:
    """Product knowledge (from CAD, via the plan) and the cell layout a real integrator would know.

    Attributes:
        plan: the assembly plan.
        parts: CAD facts per part name.
        feeder_xy: nominal feeder slot (x, y) [m] per part name.
        assembly_area: nominal centre of the assembly area (x, y) [m].
    """

    plan: AssemblyPlan
    parts: dict[str, PartFacts]
    feeder_xy: dict[str, tuple[float, float]]
    assembly_area: tuple[float, float]


@dataclass
class Memory:
    """What a skill sequence learns during one trial (its own estimates, never ground truth)."""

    base_xy: tuple[float, float] | None = None
    """Where this trial's skills left the base (x, y) [m]; the search for it starts there."""
    in_hand_offset_m: float = 0.0
    """How far the held part's axis sits from the TCP along the fingers (tool y) [m], as the grasp saw it
    (the jaws centre it along their closing axis, not along the fingers)."""


@dataclass(frozen=True)
class SkillResult:
    """success_claimed: the skill's own verdict (the evaluator decides the truth); duration_s: simulated;
    info: what the skill saw and chose, for the record. A place skill reports ``info["aim_xy"]``, the world
    (x, y) [m] where it aims the held part's axis before any search: trials measure it against the truth
    (``StepOutcome.aim_error_m``)."""

    success_claimed: bool
    duration_s: float
    info: dict[str, Any] = field(default_factory=dict)


class Skill(Protocol):
    name: str

    def run(self, cell: Cell, step: AssemblyStep, knowledge: Knowledge, memory: Memory) -> SkillResult: ...
