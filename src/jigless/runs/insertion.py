"""One shaft–hole insertion trial (seed 001 §5): a pure function of (configuration, seed).

The block stands on the table, displaced from its nominal place by the drawn centre-distance deviation; the
robot holds the shaft at the chosen grasp height, tilted in the jaws by the drawn shaft angle, at a prepared
point above the nominal hole. The strategy runs; the evaluator reads the truth.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from jigless.cad.plan import AssemblyPlan, JointType
from jigless.cad.product import Part, Product
from jigless.errors import ConfigError, JiglessError
from jigless.pose import Pose
from jigless.runs.trial import load
from jigless.sim.cell import Cell, tool_down
from jigless.sim.config import CellConfig, precision_cell
from jigless.sim.evaluation import place_success, step_error
from jigless.sim.randomize import displace_part, draw_insertion_conditions
from jigless.sim.staging import hold_in_gripper, stage_assembled
from jigless.sim.world import World, build_world
from jigless.skills.grasp_choice import torque_minimising_grasp
from jigless.skills.insertion import InsertionParams, InsertionTask, run_strategy

PREP_CLEARANCE_M = 0.015
"""The prepared point holds the shaft's bottom this far above the entry face [m] (the skills' safe
travel height)."""


@dataclass(frozen=True)
class InsertionTrialConfig:
    """Everything an insertion trial depends on besides its seed.

    Attributes:
        product_path: a shaft–hole STEP file (two parts: the holed base and the shaft).
        strategy: one of ``jigless.skills.insertion.STRATEGIES``.
        grasp_from_bottom_m: TCP height above the shaft's bottom face [m]; None: the torque-minimising one.
        max_deviation_m, max_angle_deg: Table 2's centre-distance deviation and shaft angle bounds.
        params: the strategy's thresholds.
        cell: the precision cell (1 kHz physics).
    """

    product_path: str
    strategy: str = "jamming"
    grasp_from_bottom_m: float | None = None
    max_deviation_m: float = 0.015
    max_angle_deg: float = 8.0
    params: InsertionParams = field(default_factory=InsertionParams)
    cell: CellConfig = field(default_factory=precision_cell)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["cell"] = self.cell.to_dict()
        return d


@dataclass(frozen=True)
class InsertionResult:
    """One trial: the drawn conditions (deviation [m], shaft angle [deg] and its signed tilt about the jaws'
    axis [deg]), the strategy's claim, the truth, time [s], peak force [N]."""

    index: int
    seed: int
    strategy: str
    deviation_m: float
    angle_deg: float
    tilt_deg: float
    grasp_from_bottom_m: float
    success: bool
    claimed: bool
    aborted: bool
    time_s: float
    max_force_n: float
    error_xy_m: float
    error_z_m: float
    info: dict[str, Any]
    error: str | None = None
    wall_s: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True)
class ShaftHole:
    """The CAD facts of a shaft–hole product the trial needs, read once from the plan."""

    product: Product
    plan: AssemblyPlan
    base: str
    shaft: str
    hole_d: float
    shaft_d: float
    depth: float
    shaft_length: float
    base_height: float
    base_radius: float
    chamfer: float


def shaft_hole(product_path: str) -> ShaftHole:
    product, plan = load(product_path)
    pegs = [s for s in plan.steps if s.joint.type == JointType.PEG_IN_HOLE]
    if len(plan.steps) != 2 or len(pegs) != 1:
        raise ConfigError(f"{product_path}: an insertion trial needs a two-part shaft–hole product")
    step = pegs[0]
    base = product.part(plan.base)
    shaft = product.part(step.part)
    shaft_d = 2.0 * step.joint.shaft_radius
    hole_d = 2.0 * step.joint.hole_radius
    return ShaftHole(
        product,
        plan,
        plan.base,
        step.part,
        hole_d,
        shaft_d,
        float(base.bbox_max[2] - shaft.bbox_min[2]),  # the CAD's seated depth (the bore's chamfer too)
        float(shaft.size[2]),
        float(base.size[2]),
        0.5 * float(min(base.size[0], base.size[1])),
        _entry_chamfer(base, hole_d),
    )


def _entry_chamfer(base: Part, hole_d: float) -> float:
    """Radial size [m] of the conical entry of the hole (CAD: an inward cone that starts at the bore radius
    and ends at the top face), 0 for a sharp edge."""
    top = float(base.bbox_max[2])
    r = 0.5 * hole_d
    best = 0.0
    for c in base.cones:
        lo, hi = sorted((c.radius0, c.radius1))
        z_ends = (c.origin[2], c.origin[2] + c.axis[2] * c.length)
        if c.inward and abs(lo - r) < 2e-4 and max(z_ends) > top - 1e-4:
            best = max(best, hi - lo)
    return best


def run_insertion_trial(config: InsertionTrialConfig, seed: int, index: int = 0) -> InsertionResult:
    """Run one insertion trial; never raises for a failed insertion (the result says what failed)."""
    t_wall = time.perf_counter()
    sh = shaft_hole(config.product_path)
    rng = np.random.default_rng(seed)
    dev_xy, angle, azimuth = draw_insertion_conditions(
        rng, config.max_deviation_m, math.radians(config.max_angle_deg)
    )
    tilt = angle * (1.0 if rng.uniform() < 0.5 else -1.0)
    cfg = config.cell
    g = config.grasp_from_bottom_m
    if g is None:
        g = torque_minimising_grasp(sh).grasp_from_bottom_m
    world, cell, task = stage_insertion(sh, cfg, g, tilt, dev_xy, azimuth)
    error = None
    outcome = None
    try:
        outcome = run_strategy(config.strategy, cell, task, config.params)
    except JiglessError as e:
        error = str(e)
    area = cfg.assembly_area
    step = sh.plan.steps[1]
    ok = place_success(world, sh.plan, step, area)
    exy, ez, _tilt = step_error(world, sh.plan, step, area)
    info = dict(outcome.info) if outcome else {}
    est = info.get("hole_est_xy")
    if est is not None:  # evaluator side: how far the camera's hole estimate was off
        true_xy = np.asarray(area) + np.asarray(dev_xy)
        info["localisation_error_m"] = float(np.hypot(*(np.asarray(est) - true_xy)))
    cell.close()
    return InsertionResult(
        index,
        seed,
        config.strategy,
        round(math.hypot(*dev_xy), 6),
        round(math.degrees(angle), 4),
        round(math.degrees(tilt), 4),
        g,
        bool(ok and outcome is not None and not outcome.aborted),
        bool(outcome and outcome.claimed),
        bool(outcome and outcome.aborted),
        round(outcome.duration_s, 4) if outcome else 0.0,
        round(outcome.max_force_n, 3) if outcome else 0.0,
        round(exy, 7),
        round(ez, 7),
        {k: (round(float(v), 6) if isinstance(v, (float, np.floating)) else v) for k, v in info.items()},
        error,
        round(time.perf_counter() - t_wall, 3),
    )


def insertion_job(args: tuple[InsertionTrialConfig, int, int]) -> InsertionResult:
    """``run_insertion_trial(config, seed, index)`` of one (config, seed, index) job, for a process pool."""
    return run_insertion_trial(*args)


def stage_insertion(
    sh: ShaftHole,
    cfg: CellConfig,
    grasp_from_bottom_m: float,
    tilt_rad: float,
    deviation_xy: tuple[float, float],
    yaw_rad: float,
) -> tuple[World, Cell, InsertionTask]:
    """The scene of an insertion trial: the block ``deviation_xy`` [m] off its nominal place, the robot at
    the prepared point over the nominal hole (tool yaw ``yaw_rad``), holding the shaft at
    ``grasp_from_bottom_m`` [m] tilted by ``tilt_rad`` in the jaws; and what the skills are told."""
    world = build_world(sh.product, sh.plan, cfg)
    stage_assembled(world, sh.product, sh.plan, cfg.assembly_area, steps=1)
    displace_part(world, sh.base, deviation_xy)
    cell = Cell(world, cfg)
    area = cfg.assembly_area
    g = grasp_from_bottom_m
    task = InsertionTask(
        hole_xy=area,
        surface_z=sh.base_height,
        hole_d=sh.hole_d,
        shaft_d=sh.shaft_d,
        depth_m=sh.depth,
        grasp_from_bottom_m=g,
        yaw_rad=yaw_rad,
        face_radius_m=sh.base_radius,
        chamfer_m=sh.chamfer,
    )
    prep = Pose.from_arrays((area[0], area[1], sh.base_height + g + PREP_CLEARANCE_M), tool_down(yaw_rad))
    cell.move_to(prep)
    hold_in_gripper(world, sh.shaft, sh.shaft_length, sh.shaft_d, g, tilt_rad, cfg.gripper.stroke_m)
    cell.grip()
    cell.set_payload(_mass(sh), (0.0, 0.0, g - 0.5 * sh.shaft_length))
    return world, cell, task


def _mass(sh: ShaftHole) -> float:
    return float(sh.product.part(sh.shaft).mass)
