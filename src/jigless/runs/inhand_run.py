"""A seed 003 production run: cycles of pick-and-assemble that learn their own in-hand error online (§3–4).

Set-up (a function of the run's configuration, so a resumed run rebuilds the same cell): the toy car's body
clamped at the station, the iiwa with the PGC gripper and its mastering offsets drawn from the seed, the
eye-in-hand camera calibrated by the robot (Zhang, then the hand–eye methods; Tsai is used), the hole pose
taught by the operator. Each cycle: a wheel is laid at a random place in the pick area; the first look gives
P̂; Figure 3 decides from the newest model; the corrective strategies (refinement, Lissajous search) or the
model's P* run; the cycle's row is committed to the SQLite store before the next begins; a new sample is
handed to the background trainer, which never holds a cycle up.

Stale data. Samples hold only while the cell stays as it was. A new label that the model gets wrong where it
vouches for itself (its cross-validated MAE within T_MAE, P̂ within T_datadrift of its training poses) by
more than the fit's clearance — a §5 fallback after a deployment, or any corrective cycle — is evidence that
the cell changed (a knocked camera, a shifted station). After :attr:`InhandRunConfig.stale_after` such misses
in a row the training set restarts at the first of them, and the model is dropped until one trained on the
new data passes the thresholds. Beyond the paper (:attr:`InhandRunConfig.transfer`): from the third new
sample on, the model the misses were measured against, plus the offset that fits the new samples
(:func:`~jigless.learning.inhand_transfer.adapt`), is scored on them by the same T_score and deployed while
no model of the new samples alone meets it.

The bench's ground truth (where each wheel lay, the true in-hand offset after the grasp, whether the wheel
seated) goes to ``trials.jsonl`` beside the store, never into it: the learner reads the store only. Each line
names the run's configuration (``replays.json``) and the model the cycle read, so ``jigless replay RUN_DIR
--trial K`` re-runs cycle K (:func:`~jigless.runs.inhand_cycle.replay_cycle`).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from jigless.learning.inhand_automl import InhandModel
from jigless.learning.inhand_transfer import MIN_TRANSFER_SAMPLES, adapt
from jigless.runs.campaign import append_jsonl
from jigless.runs.inhand_cycle import STORE, TRIALS, CycleTruth, start_cell, trial_line
from jigless.runs.inhand_setup import InhandRunConfig
from jigless.runs.replay import register
from jigless.runs.sample_store import CycleRow, SampleStore
from jigless.runs.trainer import BackgroundTrainer
from jigless.skills.inhand_correction import Action, meets_score

__all__ = ["InhandRun", "InhandRunConfig", "StaleData"]


@dataclass
class StaleData:
    """The stale-data rule (see the module's docstring): a cycle *misses* when its measured ε_in-hand differs
    from the model's vouched prediction ε* (:func:`~jigless.skills.inhand_correction.vouched_prediction`, or
    the deployed model's) by more than ``clearance_m`` [m]; after ``stale_after`` misses in a row the training
    set restarts at the first of them (:attr:`since`, a cycle index). A label the model predicted within the
    clearance, or a deployment that went in, ends a run of misses; other cycles leave it as it is."""

    clearance_m: float
    stale_after: int
    since: int = 0
    misses: int = 0
    first_miss: int = 0

    def note(self, row: CycleRow) -> bool:
        """Apply the rule to a stored cycle; True when it restarted the training set."""
        if row.decision == Action.DEPLOY.value:
            self.misses = 0
            return False
        if row.eps_star is None or row.eps_inhand is None:
            return False
        if float(np.hypot(*(row.eps_inhand - row.eps_star))) <= self.clearance_m:
            self.misses = 0
            return False
        self.misses += 1
        if self.misses == 1:
            self.first_miss = int(row.cycle or 0)
        if self.misses < self.stale_after:
            return False
        self.since, self.misses = self.first_miss, 0
        return True


class InhandRun:
    """Runs the cycles of one run directory; ``resume`` continues a killed run from its store."""

    def __init__(self, config: InhandRunConfig, out: Path, resume: bool = False) -> None:
        self.config, self.out = config, out
        out.mkdir(parents=True, exist_ok=True)
        self.store = SampleStore(out / STORE, resume=resume)
        self.truth_path = out / TRIALS
        if not resume and self.truth_path.exists():
            self.truth_path.unlink()
        self.started_at = self.store.next_cycle
        self.cycles = start_cell(config, out, self.started_at)
        self.setup = self.cycles.setup
        self.replay_key = register(out, "cycle", config.to_dict())
        self.trainer = BackgroundTrainer(config.automl, config.seed, worker=config.worker)
        self.model: InhandModel | None = None
        self.model_id: int | None = None
        self.prior: InhandModel | None = None
        """The model the cell had before the training set last restarted (see :meth:`_adapt`)."""
        self._generation = -1
        clearance = 0.5 * (self.setup.plan.bore_d_m - self.setup.plan.stub_d_m)
        self.stale = StaleData(clearance, config.stale_after)
        if resume:
            self._replay()

    # ---- state from the store --------------------------------------------------------------------------
    def _replay(self) -> None:
        """A resumed run: the stale-data rule replayed over the stored rows, the newest model loaded, the
        training set handed to the trainer; truth rows past the store's last cycle dropped."""
        for row in self.store.rows():
            if self.stale.note(row):
                self._restart(row)
        latest = self.store.latest_model()
        if latest is not None and self._trained_since(latest[1]):
            self.model_id, self.model = latest
        n = self.store.next_cycle
        if self.truth_path.exists():
            kept = [
                ln for ln in self.truth_path.read_text().splitlines() if ln and json.loads(ln)["cycle"] < n
            ]
            self.truth_path.write_text("".join(ln + "\n" for ln in kept))
        self.trainer.submit(self.store.samples(self.stale.since))

    def _current_model(self, cycle: int) -> InhandModel | None:
        got = self.trainer.latest()
        if got is not None and got.generation > self._generation:
            self._generation = got.generation
            model = got.model
            if model.n_samples and self._trained_since(model) and not self._adapted_wins(model):
                self.model = model
                self.model_id = self.store.add_model(model, cycle)
        return self.model

    def _adapted_wins(self, scratch: InhandModel) -> bool:
        """Whether the adapted model in use stays: it meets T_score and ``scratch`` (trained on the new
        samples alone) does not yet."""
        th, m = self.config.thresholds, self.model
        return m is not None and m.adapted and meets_score(m, th) and not meets_score(scratch, th)

    def _restart(self, row: CycleRow) -> None:
        """The training set restarted at ``row``: drop the model; keep the one the misses were measured
        against as the prior of :meth:`_adapt` where it was trained from scratch and met T_score."""
        if self.config.transfer and row.model_id is not None:
            was = self.store.model(row.model_id)
            if not was.adapted and meets_score(was, self.config.thresholds):
                self.prior = was
        self.model, self.model_id = None, None

    def _adapt(self, cycle: int) -> None:
        """After a restart, while no model trained on the new samples alone meets T_score: the prior plus the
        offset that fits the new samples (:func:`~jigless.learning.inhand_transfer.adapt`), scored on them."""
        th, m = self.config.thresholds, self.model
        if self.prior is None or (m is not None and not m.adapted and meets_score(m, th)):
            return
        fresh = self.store.samples(self.stale.since)
        if len(fresh) < MIN_TRANSFER_SAMPLES:
            return
        adapted = adapt(self.prior, fresh)
        if m is None or m.adapted or meets_score(adapted, th):
            self.model, self.model_id = adapted, self.store.add_model(adapted, cycle)

    def _trained_since(self, model: InhandModel) -> bool:
        """Whether ``model`` was trained (an adapted one: its offset fit) on the current training set only
        (no stale samples)."""
        current = self.store.samples(self.stale.since).p_hat
        own = model.fresh_inputs if model.fresh_inputs is not None else model.train_inputs
        return bool(len(current)) and all(np.min(np.linalg.norm(current - p, axis=1)) < 1e-12 for p in own)

    def run(self, progress: Callable[[CycleRow, CycleTruth, InhandModel | None], None] | None = None) -> None:
        """Run the cycles the store does not hold yet."""
        for k in range(self.store.next_cycle, self.config.cycles):
            model = self._current_model(k)
            row, truth = self.cycles.cycle(k, model, self.model_id)
            row = replace(row, cycle=self.store.append(row))  # committed before anything else happens
            append_jsonl(self.truth_path, trial_line(row, truth, self.replay_key, self.started_at))
            self.learn(row)
            if progress is not None:
                progress(row, truth, self.model)

    def learn(self, row: CycleRow) -> None:
        """What a stored cycle teaches: the stale-data rule, the trainer's new training set, the adapted
        model after a restart."""
        if self.stale.note(row):
            self._restart(row)
        if row.eps_inhand is not None:
            self.trainer.submit(self.store.samples(self.stale.since))
            if self.config.wait_for_training:
                self.trainer.drain()
            self._adapt(int(row.cycle or 0) + 1)

    def finish(self, timeout_s: float = 120.0) -> None:
        """Wait for the training still running and keep its model (after the last cycle)."""
        self.trainer.drain(timeout_s)
        self._current_model(self.store.next_cycle)

    def close(self) -> None:
        self.trainer.close()
        self.store.close()
        self.setup.close()
