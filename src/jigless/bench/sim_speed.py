"""`jigless bench sim-speed`: the cell's realtime factor, and the cost of a Cell control step over the raw
`mj_step` calls it contains, measured in one run on one core."""

from __future__ import annotations

import os
import platform
import time
from typing import Any

import mujoco
import numpy as np

from jigless.planning.trajectory import quintic
from jigless.pose import Pose
from jigless.runs.trial import TrialConfig, load, run_trial
from jigless.sim.cell import Cell, tool_down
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
    t_cell, t_raw = [], []
    for _ in range(repeats):
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        t0 = time.perf_counter()
        cell._run(traj)  # the Cell's control loop, exactly as moves use it
        t_cell.append(time.perf_counter() - t0)
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        t0 = time.perf_counter()
        for _k in range(len(traj)):
            mujoco.mj_step(m, d, sub)
        t_raw.append(time.perf_counter() - t0)
    # Cartesian impedance: the control law is evaluated in Python once per control step
    imp = cell._imp
    t_imp, t_raw2 = [], []
    for _ in range(repeats):
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        imp.set_target(a)
        imp.engage()
        t0 = time.perf_counter()
        for _k in range(len(traj)):
            imp.compute()
            mujoco.mj_step(m, d, sub)
        t_imp.append(time.perf_counter() - t0)
        mujoco.mj_setState(m, d, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        t0 = time.perf_counter()
        for _k in range(len(traj)):
            mujoco.mj_step(m, d, sub)
        t_raw2.append(time.perf_counter() - t0)
    cell._joint_mode.engage()
    # a whole trial: skills, IK, rendering and contact-rich insertion included
    trial = run_trial(TrialConfig(product_path), seed=0)
    sim_s = len(traj) * sub * m.opt.timestep
    tc, tr = float(np.median(t_cell)), float(np.median(t_raw))
    ti, tr2 = float(np.median(t_imp)), float(np.median(t_raw2))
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
