"""One trial: a pure function of (product file, configuration, seed). Same inputs, same result, anywhere."""

from __future__ import annotations

import logging
import math
import time
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np

from jigless.cad.analyze import analyze
from jigless.cad.plan import AssemblyPlan, JointType
from jigless.cad.product import Product
from jigless.cad.step import read_step
from jigless.errors import JiglessError
from jigless.sim.cell import Cell
from jigless.sim.config import CellConfig
from jigless.sim.evaluation import assembled, grasp_success, place_success, seat_xy, step_error
from jigless.sim.randomize import displace_part, draw_displacement, jitter_feeders
from jigless.sim.recording import TrialObserver
from jigless.sim.timeline import Segment
from jigless.sim.world import build_world
from jigless.skills.knowledge import Memory, knowledge_for
from jigless.skills.registry import skill_set

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrialConfig:
    """Everything a trial depends on besides its seed."""

    product_path: str
    cell: CellConfig = field(default_factory=CellConfig)
    skills: str = "baseline"
    insert: str | None = None
    """Insertion strategy of the peg-in-hole steps (``jigless.skills.insertion.STRATEGIES``); None: the
    skill set's own place."""

    def to_dict(self) -> dict[str, Any]:
        return {
            "product_path": self.product_path,
            "cell": self.cell.to_dict(),
            "skills": self.skills,
            "insert": self.insert,
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> TrialConfig:
        """The configuration a run directory's ``config.json`` records (extra keys are ignored)."""
        return TrialConfig(
            str(d["product_path"]), CellConfig.from_dict(d["cell"]), str(d["skills"]), d.get("insert")
        )


@dataclass(frozen=True)
class StepOutcome:
    part: str
    joint: str
    mates_with: str | None
    grasp_claimed: bool
    grasp_success: bool
    place_claimed: bool
    place_success: bool
    error_xy_m: float
    error_z_m: float
    tilt_deg: float
    duration_s: float
    aim_error_m: float | None = None
    """Horizontal distance [m] from where the place skill aimed the part (its ``aim_xy``, before any
    search) to where the part belongs as the base stood when the place began; None for the base, for a
    place not run, and for a skill that reports no aim."""
    reason: str | None = None
    """The skills' own account of a failure (the grasp's or the place's ``info["reason"]``), if any."""
    phases: tuple[tuple[str, float, float], ...] = ()
    """The step's simulated time by phase, in order: (phase, start [s], end [s]) on the trial's clock
    (:mod:`jigless.sim.timeline`)."""


@dataclass(frozen=True)
class TrialResult:
    """Per-step outcomes, completion and simulated cycle time of one trial."""

    index: int
    seed: int
    displacement_m: tuple[float, float]
    steps: tuple[StepOutcome, ...]
    completed: bool
    cycle_time_s: float
    error: str | None = None
    wall_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict[str, Any]) -> TrialResult:
        """A result as ``to_dict`` wrote it (a line of ``trials.jsonl``)."""
        d = dict(d)
        steps = tuple(
            StepOutcome(**{**o, "phases": tuple(tuple(ph) for ph in o.get("phases", ()))})
            for o in d.pop("steps")
        )
        d["displacement_m"] = tuple(d["displacement_m"])
        return TrialResult(steps=steps, **d)


def phase_rows(segments: list[Segment]) -> tuple[tuple[str, float, float], ...]:
    """Timeline segments as a result records them: (phase, start [s], end [s]), to 0.1 ms."""
    return tuple((g.phase, round(g.start_s, 4), round(g.end_s, 4)) for g in segments)


def _reason(*infos: dict[str, Any]) -> str | None:
    found = [str(i["reason"]) for i in infos if i.get("reason")]
    return "; ".join(found) or None


@lru_cache(maxsize=4)
def load(product_path: str) -> tuple[Product, AssemblyPlan]:
    """The product and its plan, read once per process."""
    product = read_step(product_path)
    return product, analyze(product)


def run_trial(
    config: TrialConfig, seed: int, index: int = 0, observer: TrialObserver | None = None
) -> TrialResult:
    """Run one assembly trial; never raises for a failed assembly (the result says what failed).

    An ``observer`` (a replay's recorder) watches every control step; it does not change the physics, so
    the result is the same with or without one."""
    t_wall = time.perf_counter()
    product, plan = load(config.product_path)
    rng = np.random.default_rng(seed)
    cfg = config.cell
    world = build_world(product, plan, cfg)
    jitter_feeders(world, cfg.randomization, rng)
    displacement = draw_displacement(cfg.randomization, rng)
    cell = Cell(world, cfg, planner_seed=seed)
    cell.observer = observer
    if observer is not None:
        observer.attach(world, cfg.assembly_area, cell, len(plan.steps))
    cell.wait(0.2)
    knowledge = knowledge_for(product, plan, cfg)
    memory = Memory()
    grasp, place = skill_set(config.skills, config.insert)
    outcomes: list[StepOutcome] = []
    error = None
    try:
        for step in plan.steps:
            rest_z = float(world.data.xpos[world.part_body[step.part]][2])  # oracle-ok: evaluator input
            t0 = cell.time
            seg0 = len(cell.timeline.segments)
            if observer is not None:
                observer.begin_step(len(outcomes), step.part)
            g = grasp.run(cell, step, knowledge, memory)
            g_ok = grasp_success(world, step.part, rest_z)
            seat = seat_xy(world, plan, step, cfg.assembly_area)  # evaluator input, before the place
            p = place.run(cell, step, knowledge, memory) if g.success_claimed else None
            aim = p.info.get("aim_xy") if p is not None else None
            aim_err = None
            if isinstance(aim, tuple) and step.joint.type != JointType.BASE:
                aim_err = round(math.hypot(aim[0] - seat[0], aim[1] - seat[1]), 7)
            p_ok = p is not None and place_success(world, plan, step, cfg.assembly_area)
            exy, ez, tilt = step_error(world, plan, step, cfg.assembly_area)
            outcomes.append(
                StepOutcome(
                    step.part,
                    str(step.joint.type),
                    step.joint.receiving,
                    g.success_claimed,
                    g_ok,
                    bool(p and p.success_claimed),
                    p_ok,
                    exy,
                    ez,
                    tilt,
                    cell.time - t0,
                    aim_err,
                    _reason(g.info, p.info if p is not None else {}),
                    phase_rows(cell.timeline.since(seg0)),
                )
            )
            if not p_ok:
                break
            if step.joint.type == JointType.BASE and displacement != (0.0, 0.0):
                displace_part(world, step.part, displacement)
    except JiglessError as e:
        error = str(e)
        log.debug("trial %d failed: %s", index, e)
    completed = (
        len(outcomes) == len(plan.steps) and all(o.place_success for o in outcomes) and assembled(world, plan)
    )
    cell.close()
    return TrialResult(
        index,
        seed,
        (round(displacement[0], 6), round(displacement[1], 6)),
        tuple(outcomes),
        bool(completed),
        round(cell.time, 6),
        error,
        round(time.perf_counter() - t_wall, 3),
    )
