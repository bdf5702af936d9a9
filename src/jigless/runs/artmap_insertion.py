"""One insertion by seed 004's CA-Assembly agent (:class:`~jigless.skills.insertion.artmap.CAAssembly`):
the peg held over its clamped block, displaced by the Table 1 offset, inserted motion by motion as the
network says, the truth read by the evaluator.

The agent learns online, so an insertion is a pure function of (the agent as it was before it, the
product, the offset): `jigless bench seed004` saves the agent before each insertion (``agents/``) and
names it in the insertion's replay configuration (:func:`artmap_config`), so any insertion of a sequence
can be re-run alone.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from jigless.cad.shaft_hole import shaft_hole
from jigless.envs.insertion import stage_insertion
from jigless.samples import sample_path
from jigless.sim.config import stiff_cell
from jigless.sim.evaluation import step_error
from jigless.sim.recording import TrialObserver
from jigless.sim.staging import clamp_part
from jigless.skills.grasp_choice import torque_minimising_grasp
from jigless.skills.insertion import InsertionParams
from jigless.skills.insertion.artmap import CAAssembly, InsertionLog
from jigless.skills.insertion.run import ForceLimit, Run

TRUTH_TOL_M = 0.0005
"""The evaluator accepts an insertion whose true depth is within this of the end condition's [m] (the agent
judges its depth from the kinematics and the grasp, which may slip a little)."""


def artmap_config(
    product: str, offset_mm: tuple[float, float], insertion: int, agent_file: str
) -> dict[str, Any]:
    """The replay configuration of one insertion: the sample ``product``, the offset [mm], the insertion's
    number in its sequence and the agent file (relative to the run directory) it started from."""
    return {"product": product, "offset_mm": list(offset_mm), "insertion": insertion, "agent": agent_file}


def replay_insertion(run_dir: Path, config: dict[str, Any], observer: TrialObserver) -> dict[str, Any]:
    """Re-run the insertion ``config`` names (see :func:`artmap_config`) from the saved agent; its row."""
    agent = CAAssembly.load(run_dir / "agents" / str(config["agent"]))
    off = config["offset_mm"]
    row, _log = insert_once(
        agent, str(config["product"]), (float(off[0]), float(off[1])), int(config["insertion"]), observer
    )
    return row


def insert_once(
    agent: CAAssembly,
    product: str,
    offset_mm: tuple[float, float],
    insertion: int,
    observer: TrialObserver | None = None,
) -> tuple[dict[str, Any], InsertionLog]:
    """One insertion of ``product`` from ``offset_mm`` (peg relative to the hole, [mm]) by ``agent``, learning
    on; returns the row (agent's log and the evaluator's verdict) and the log. An ``observer`` (a replay's
    recorder) watches every control step without changing the physics."""
    sh = shaft_hole(str(sample_path(product)))
    g = torque_minimising_grasp(sh).grasp_from_bottom_m
    dev = (
        -1e-3 * offset_mm[0],
        -1e-3 * offset_mm[1],
    )  # the block is displaced, the peg starts at the nominal
    world, cell, task = stage_insertion(sh, stiff_cell(), g, 0.0, dev, 0.0)
    clamp_part(world, sh.base)
    if observer is not None:
        cell.observer = observer
        observer.attach(world, stiff_cell().assembly_area, cell, 1)
        observer.begin_step(0, sh.plan.steps[1].part)
    run = Run(cell, task, InsertionParams(localise=False, tilt_touch=False, timeout_s=1e6))
    aborted = False
    try:
        log = agent.insert(run, learning=True, insertion=insertion)
    except ForceLimit:
        log, aborted = InsertionLog(reason="force limit (50 N)"), True
    step = sh.plan.steps[1]
    _exy, ez, tilt = step_error(world, sh.plan, step, stiff_cell().assembly_area)
    true_depth = sh.depth - ez
    end = agent.params.end_fraction * sh.depth
    ok = bool(log.success and not aborted and true_depth >= end - TRUTH_TOL_M)
    cell.close()
    row = {
        **log.summary(),  # (first: its "success" is the agent's claim, which the verdict below replaces)
        "insertion": insertion,
        "product": product,
        "offset_mm": [round(v, 4) for v in offset_mm],
        "success": ok,
        "claimed": log.success,
        "true_depth_mm": round(1e3 * true_depth, 3),
        "tilt_deg": round(tilt, 3),
    }
    return row, log
