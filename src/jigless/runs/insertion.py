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

from jigless.cad.shaft_hole import shaft_hole
from jigless.envs.insertion import stage_insertion
from jigless.errors import JiglessError
from jigless.sim.config import CellConfig, precision_cell
from jigless.sim.evaluation import place_success, step_error
from jigless.sim.randomize import draw_insertion_conditions
from jigless.sim.recording import TrialObserver
from jigless.skills.grasp_choice import torque_minimising_grasp
from jigless.skills.insertion import InsertionParams, run_strategy


@dataclass(frozen=True)
class InsertionTrialConfig:
    """Everything an insertion trial depends on besides its seed.

    Attributes:
        product_path: a shaft–hole STEP file (two parts: the holed base and the shaft).
        strategy: a name in ``jigless.skills.insertion.STRATEGIES``.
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

    @staticmethod
    def from_dict(d: dict[str, Any]) -> InsertionTrialConfig:
        """The configuration ``to_dict`` wrote (lists back to tuples where the fields are tuples)."""
        params: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list) else v for k, v in d.get("params", {}).items()
        }
        g = d.get("grasp_from_bottom_m")
        return InsertionTrialConfig(
            str(d["product_path"]),
            str(d.get("strategy", "jamming")),
            None if g is None else float(g),
            float(d.get("max_deviation_m", 0.015)),
            float(d.get("max_angle_deg", 8.0)),
            InsertionParams(**params),
            CellConfig.from_dict(d["cell"]) if "cell" in d else precision_cell(),
        )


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


def run_insertion_trial(
    config: InsertionTrialConfig, seed: int, index: int = 0, observer: TrialObserver | None = None
) -> InsertionResult:
    """Run one insertion trial; never raises for a failed insertion (the result says what failed). An
    ``observer`` (a replay's recorder) watches every control step without changing the physics."""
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
    if observer is not None:
        cell.observer = observer
        observer.attach(world, cfg.assembly_area, cell, 1)
        observer.begin_step(0, sh.plan.steps[1].part)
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
