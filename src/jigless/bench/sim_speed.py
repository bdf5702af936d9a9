"""`jigless bench sim-speed`: the cell's realtime factor, and the cost of a Cell control step over the raw
`mj_step` calls it contains, measured in one run on one core."""

from __future__ import annotations

import os
import platform
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from jigless.bench.base import Bench, Progress, measures_table, option, out_option
from jigless.planning.trajectory import quintic
from jigless.pose import Pose, tool_down
from jigless.runs.trial import TrialConfig, load, run_trial
from jigless.samples import DEFAULT_SAMPLE, sample_path
from jigless.sim.cell import Cell
from jigless.sim.config import CellConfig
from jigless.sim.world import build_world


def pin_one_core() -> bool:
    try:
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})
        return True
    except (AttributeError, OSError):
        return False


def sim_speed(product_path: str, repeats: int = 5, cfg: CellConfig | None = None) -> dict[str, Any]:
    """Measure on one core: a transfer motion of the arm run by the Cell's joint-trajectory control loop, and
    the Cartesian impedance loop, each against raw ``mj_step`` over the same physics steps from the same
    state; and one whole assembly trial (simulated time over wall time)."""
    pinned = pin_one_core()
    cfg = cfg or CellConfig()
    product, plan = load(product_path)
    world = build_world(product, plan, cfg)
    cell = Cell(world, cfg)
    a = Pose.from_arrays((0.40, -0.20, 0.15), tool_down())
    b = Pose.from_arrays((0.55, 0.10, 0.15), tool_down())
    cell.move_to(a)
    qa, qb = cell.ik(a), cell.ik(b)
    traj = np.vstack([quintic(qa, qb, 1.0, cell.control_dt), quintic(qb, qa, 1.0, cell.control_dt)])
    m, d = world.model, world.data
    sub = cfg.control.control_substeps
    state = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)

    def timed(loop: Callable[[], None]) -> float:
        """Median wall time [s] of ``loop`` over the repeats, each from the same saved state."""
        times = []
        for _ in range(repeats):
            mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
            t0 = time.perf_counter()
            loop()
            times.append(time.perf_counter() - t0)
        return float(np.median(times))

    def raw() -> None:
        for _k in range(len(traj)):
            mujoco.mj_step(m, d, sub)

    def impedance() -> None:  # the control law is evaluated in Python once per control step
        for _k in range(len(traj)):
            imp.compute()
            mujoco.mj_step(m, d, sub)

    tc, tr = timed(lambda: cell._servo.play(traj)), timed(raw)  # the Cell's control loop, as moves use it
    imp = cell._imp
    imp.set_target(a)
    imp.engage()
    ti, tr2 = timed(impedance), timed(raw)
    cell._joint_mode.engage()
    # a whole trial: skills, IK, rendering and contact-rich insertion included
    trial = run_trial(TrialConfig(product_path), seed=0)
    sim_s = len(traj) * sub * m.opt.timestep
    return {
        "machine": f"{platform.node()} {platform.processor() or platform.machine()}, {os.cpu_count()} cpus",
        "pinned_to_one_core": pinned,
        "product": product_path,
        "simulated_s": sim_s,
        "control_steps": len(traj),
        "physics_steps_per_control_step": sub,
        "realtime_factor": sim_s / tc,
        "raw_realtime_factor": sim_s / tr,
        "cell_over_raw": tc / tr,
        "impedance_over_raw": ti / tr2,
        "trial_simulated_s": trial.cycle_time_s,
        "trial_wall_s": trial.wall_s,
        "trial_realtime_factor": trial.cycle_time_s / trial.wall_s,
        "trial_completed": trial.completed,
        "repeats": repeats,
    }


@dataclass(frozen=True)
class SimSpeedOptions:
    file: Path | None = option(None, "STEP file; default: stack4-plastic.", argument=True)
    out: Path = out_option("sim-speed")
    repeats: int = option(5, "Repeats of each measurement.", minimum=1)


def _run(o: SimSpeedOptions, progress: Progress) -> dict[str, Any]:
    return sim_speed(str(o.file or sample_path(DEFAULT_SAMPLE)), repeats=o.repeats)


def _headline(s: dict[str, Any], _o: SimSpeedOptions) -> str:
    return (
        f"realtime ×{s['realtime_factor']:.0f} in arm transfers, ×{s['trial_realtime_factor']:.0f} over a "
        f"whole trial, one core; Cell/raw mj_step {s['cell_over_raw']:.2f} (joint), "
        f"{s['impedance_over_raw']:.2f} (impedance)"
    )


BENCH = Bench(
    name="sim-speed",
    help="Realtime factor of the cell on one core, and the Cell-control-step over raw-mj_step ratio.",
    options=SimSpeedOptions,
    run=_run,
    tables=lambda s, _o: [measures_table(s, "sim-speed", 3)],
    headline=_headline,
)
