"""The insertion strategies by name (:data:`STRATEGIES`): add one by adding its module and one entry here.

A strategy is a function of the :class:`~.run.Run` it drives, called after the shared preparation
(:mod:`.prepare`); it returns its own verdict (the depth h > h_z reached). :func:`run_strategy` runs one.
"""

from __future__ import annotations

from collections.abc import Callable

from jigless.errors import UnknownNameError
from jigless.sim.cell import Cell
from jigless.skills.insertion.artmap import artmap
from jigless.skills.insertion.jam import jamming
from jigless.skills.insertion.lissajous import lissajous
from jigless.skills.insertion.prepare import localise, tilt_touch
from jigless.skills.insertion.run import ForceLimit, Run
from jigless.skills.insertion.spiral import spiral
from jigless.skills.insertion.straight import straight
from jigless.skills.insertion.task import InsertionOutcome, InsertionParams, InsertionTask

StrategyFn = Callable[[Run], bool]
"""An insertion strategy: drives the prepared :class:`Run`; returns whether it claims the shaft is in."""

STRATEGIES: dict[str, StrategyFn] = {
    "straight": straight,
    "spiral": spiral,
    "lissajous": lissajous,
    "jamming": jamming,
    "artmap": artmap,
}


def strategy(name: str) -> StrategyFn:
    """The strategy registered as ``name``.

    Raises:
        UnknownNameError: no such strategy (the message lists the known ones).
    """
    if name not in STRATEGIES:
        raise UnknownNameError("insertion strategy", name, list(STRATEGIES))
    return STRATEGIES[name]


def run_strategy(name: str, cell: Cell, task: InsertionTask, params: InsertionParams) -> InsertionOutcome:
    """Run insertion strategy ``name`` (a key of :data:`STRATEGIES`) after the shared preparation that
    ``params`` asks for; never raises for a failed insertion (an unknown name raises UnknownNameError)."""
    fn = strategy(name)
    run = Run(cell, task, params)
    ok = aborted = False
    with cell.phase("insert"):
        try:
            if params.localise:
                run.phase("localise")
                with cell.phase("look"):
                    localise(run)
            if params.tilt_touch:
                run.phase("tilt_touch")
                tilt_touch(run)
            run.phase("find")
            ok = fn(run)
        except ForceLimit:
            aborted = True
        run.phase("end")
        # let go of the contact: the arm holds where it is
        cell.wait(0.02)
    return InsertionOutcome(ok and not aborted, cell.time - run.t0, run.max_force, aborted, run.info)
