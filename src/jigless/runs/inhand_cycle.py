"""One seed 003 production cycle (§3–4, Figure 3) on the built cell: lay a wheel, look, decide from the model
it is given, pick (refining or trusting the model), assemble (searching or not), and what the bench knows
of it.

A cycle is a function of the cell as the cycles before it left it, the cycle's index (which draws where the
wheel lies) and the model it reads. A run records which model each cycle read (the store's ``model_id``),
so :func:`replay_cycle` re-runs cycle k exactly: it rebuilds the cell, re-runs the cycles since the run
(or its last resume) started with the models they read, and films cycle k.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from jigless.errors import ConfigError
from jigless.learning.inhand_automl import InhandModel
from jigless.pose import Pose, tool_down
from jigless.runs.inhand_setup import InhandCellSetup, InhandRunConfig, build_setup
from jigless.runs.sample_store import CycleRow, SampleStore
from jigless.sim.recording import TrialObserver
from jigless.skills.inhand_correction import (
    Action,
    Decision,
    FailureStage,
    after_deployed_failure,
    decide,
    inhand_error,
    picking_error,
    placing_error,
    vouched_prediction,
)
from jigless.skills.inhand_pick import assemble, first_look, grasp, let_go, put_back, refine

STORE = "samples.sqlite"
"""A seed 003 run directory's sample store."""
TRIALS = "trials.jsonl"
"""... and its trial lines: per cycle the bench's ground truth (never the learner's), with the cycle's outcome
and decision and the fields a replay needs (``index``, ``replay``, ``started_at``)."""


@dataclass(frozen=True)
class CycleTruth:
    """What the bench knows of a cycle (never the learner): where the wheel lay (x, y) [m], the true in-hand
    offset after the grasp in the tool frame (x: stroke, y: along the fingers) [m], the offset along the
    fingers a grasp at P̂ would have left — the in-hand error without correction [m] (the jaws centre the
    stroke axis whatever the grasp; the robot's error is taken as the same a few millimetres away) —, P̂'s
    and the grasp pose's error against the wheel [m], whether it seated and the seat error [m], the cycle's
    wall time [s]."""

    cycle: int
    wheel_xy: tuple[float, float]
    inhand_offset: tuple[float, float]
    inhand_at_p_hat_m: float
    p_hat_error: tuple[float, float]
    grasp_error: tuple[float, float]
    seated: bool
    seat_error_m: float
    wall_s: float


def _xy(a: np.ndarray) -> tuple[float, float]:
    return round(float(a[0]), 9), round(float(a[1]), 9)


class CycleRunner:
    """Runs cycles on a built cell (:func:`~jigless.runs.inhand_setup.build_setup`)."""

    def __init__(self, config: InhandRunConfig, setup: InhandCellSetup) -> None:
        self.config, self.setup = config, setup

    def cycle(self, k: int, model: InhandModel | None, model_id: int | None) -> tuple[CycleRow, CycleTruth]:
        """Cycle ``k`` with ``model`` (the store's ``model_id``; None: no model yet): lay a wheel, look,
        decide, pick, assemble; its store row and the bench's truth.

        A deployed model that misses by more than the search reaches (the fallback search from its grasp
        finds nothing) has the wheel laid down again and the cycle starts over with a fresh first look and
        the corrective strategies (§5, a failed pick); the row then holds that P̂ and the model's prediction
        for it."""
        cfg, s = self.config, self.setup
        tc, cell, cam, plan = s.toycar, s.toycar.cell, s.camera, s.plan
        if k == cfg.drift_at:
            s.apply_drift(cfg.drift)
        rng = np.random.default_rng([cfg.seed, 1000 + k])
        lay = np.asarray(cfg.pick_centre) + rng.uniform(-1.0, 1.0, 2) * np.asarray(cfg.pick_half)
        tc.lay_wheel(lay)  # at yaw 0: see WHEEL_YAW_NOTE
        wall0 = time.perf_counter()
        t0 = cell.time
        p_taught = np.asarray(plan.p_taught)
        used_model = model_id if model is not None else None
        p_hat = first_look(cell, cam, plan)
        if p_hat is None:
            return self._unseen(k, lay, p_taught, t0, wall0, used_model)
        decision: Decision = decide(p_hat, model, cfg.thresholds)
        vouched = vouched_prediction(p_hat, model, cfg.thresholds)
        p_i: np.ndarray | None = None
        if decision.refine:
            p_i = refine(cell, cam, plan, p_hat)
            p_grasp = p_i if p_i is not None else p_hat
        else:
            assert decision.p_star is not None
            p_grasp = decision.p_star
        held = grasp(cell, plan, p_grasp)
        t_pick = cell.time
        asm = assemble(cell, plan, search=decision.search) if held else None
        if decision.action is Action.DEPLOY and (asm is None or asm.searched):
            stage = FailureStage.PLACE if asm is not None and asm.claimed else FailureStage.PICK
            decision = after_deployed_failure(decision, stage)
            if stage is FailureStage.PICK:  # start over: lay it down, look again, refine, search
                if held:
                    put_back(cell, plan, p_grasp)
                p_hat = first_look(cell, cam, plan)
                if p_hat is None:
                    return self._unseen(k, lay, p_taught, t0, wall0, used_model)
                assert model is not None
                eps_star = np.asarray(model.predict(p_hat), dtype=float)
                decision = replace(decision, eps_star=eps_star, p_star=p_hat - eps_star)
                vouched = eps_star
                p_i = refine(cell, cam, plan, p_hat)
                p_grasp = p_i if p_i is not None else p_hat
                held = grasp(cell, plan, p_grasp)
                t_pick = cell.time
                asm = assemble(cell, plan, search=True) if held else None
        offset = tc.offset_in_tool() if held else None
        if asm is not None and not asm.claimed:
            let_go(cell, plan)
        t_end = cell.time
        eps_pick = eps_place = eps = None
        if asm is not None and asm.searched and asm.claimed and decision.store_sample:
            eps_pick = picking_error(p_hat, p_grasp)
            eps_place = placing_error(asm.p_end, p_taught)
            eps = inhand_error(p_hat, p_grasp, asm.p_end, p_taught)
        outcome = "pick_failed" if asm is None else "ok" if asm.claimed else "not_inserted"
        row = CycleRow(
            p_hat,
            p_taught,
            decision.action.value,
            decision.branch.value,
            outcome,
            t_pick - t0,
            t_end - t_pick,
            t_end - t0,
            p_hat_i=p_i if p_i is not None else p_grasp,
            p_lissajous=asm.p_end if asm is not None and asm.searched else None,
            eps_picking=eps_pick,
            eps_placing=eps_place,
            eps_inhand=eps,
            eps_star=decision.eps_star if decision.eps_star is not None else vouched,
            model_id=used_model,
        )
        return row, self._truth(k, lay, p_hat, p_grasp, wall0, offset, tc.seated())

    def _unseen(
        self, k: int, lay: np.ndarray, p_taught: np.ndarray, t0: float, wall0: float, model_id: int | None
    ) -> tuple[CycleRow, CycleTruth]:
        dt = self.setup.toycar.cell.time - t0
        row = CycleRow(
            np.full(2, np.nan), p_taught, "none", "none", "not_seen", dt, 0.0, dt, model_id=model_id
        )
        return row, self._truth(k, lay, None, None, wall0)

    def _truth(
        self,
        k: int,
        lay: np.ndarray,
        p_hat: np.ndarray | None,
        p_grasp: np.ndarray | None,
        wall0: float,
        offset: np.ndarray | None = None,
        seated: bool = False,
    ) -> CycleTruth:
        nan2 = (math.nan, math.nan)
        at_p_hat = math.nan
        if offset is not None and p_hat is not None and p_grasp is not None:
            rot = Pose.from_arrays((0.0, 0.0, 0.0), tool_down(self.setup.plan.yaw_rad)).rotation
            moved = rot.T @ np.array([*(p_hat - p_grasp), 0.0])
            at_p_hat = float(offset[1] - moved[1])
        return CycleTruth(
            k,
            _xy(lay),
            _xy(offset) if offset is not None else nan2,
            round(at_p_hat, 9),
            _xy(p_hat - lay) if p_hat is not None else nan2,
            _xy(p_grasp - lay) if p_grasp is not None else nan2,
            bool(seated),
            round(self.setup.toycar.seat_error_m(), 7),
            round(time.perf_counter() - wall0, 3),
        )


def trial_line(row: CycleRow, truth: CycleTruth, replay_key: str, started_at: int) -> dict[str, Any]:
    """Cycle ``truth.cycle``'s line in ``trials.jsonl``: the bench's truth, the stored outcome and decision,
    and what a replay needs — the run's configuration key and the cycle the process that ran it started at
    (a resumed run rebuilds its cell there)."""
    return {
        "index": truth.cycle,
        **asdict(truth),
        "outcome": row.outcome,
        "decision": row.decision,
        "model_id": row.model_id,
        "started_at": started_at,
        "replay": replay_key,
    }


def start_cell(config: InhandRunConfig, workdir: Path, first_cycle: int) -> CycleRunner:
    """The cell built for a run (or its resume) that starts at ``first_cycle``: a drift that happened
    before it is applied."""
    runner = CycleRunner(config, build_setup(config, workdir))
    if config.drift_at is not None and first_cycle > config.drift_at:
        runner.setup.apply_drift(config.drift)
    return runner


def replay_cycle(
    run_dir: Path, cfg: dict[str, Any], record: dict[str, Any], observer: TrialObserver
) -> dict[str, Any]:
    """Re-run cycle ``record["index"]`` of the seed 003 run in ``run_dir`` (configuration ``cfg``) with
    ``observer`` watching it: the cell rebuilt, the cycles from ``record["started_at"]`` on re-run with the
    models the store says they read; the cycle's trial line.

    Raises:
        ConfigError: the store lacks the cycles or the models the replay needs.
    """
    config = InhandRunConfig.from_dict(cfg)
    k, start = int(record["index"]), int(record.get("started_at", 0))
    if not (run_dir / STORE).is_file():
        raise ConfigError(f"{run_dir}: no {STORE} (the run's store) to replay cycle {k} from")
    with SampleStore(run_dir / STORE, resume=True) as store:
        rows = {int(r.cycle or 0): r for r in store.rows()}
        if any(j not in rows for j in range(start, k + 1)):
            raise ConfigError(f"{run_dir}: the store lacks cycles {start}–{k}")
        ids = {j: rows[j].model_id for j in range(start, k + 1)}
        models = {j: None if i is None else store.model(int(i)) for j, i in ids.items()}
    with tempfile.TemporaryDirectory(prefix="jigless-replay-") as tmp:
        runner = start_cell(config, Path(tmp), start)
        try:
            cell = runner.setup.toycar.cell
            for j in range(start, k + 1):
                if j == k:
                    cell.timeline.segments.clear()  # (the film's phases: this cycle's only)
                    cell.observer = observer
                    mid = np.add(config.station, config.pick_centre) / 2.0
                    observer.attach(runner.setup.toycar.world, (float(mid[0]), float(mid[1])), cell, 1)
                    observer.begin_step(0, runner.setup.toycar.part)
                row, truth = runner.cycle(j, models[j], rows[j].model_id)
        finally:
            runner.setup.close()
    return trial_line(row, truth, str(record.get("replay", "")), start)
