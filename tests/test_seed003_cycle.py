"""Seed 003's production cycle on the simulated cell: the cycle, its labels, the oracle wall, the stale-data
rule, the anisotropic Lissajous search, and a run killed with SIGKILL and resumed."""

from __future__ import annotations

import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from jigless.errors import ConfigError
from jigless.learning.inhand_automl import AutoMLConfig, AxisScore
from jigless.pose import tool_down
from jigless.runs.inhand_run import InhandRun, InhandRunConfig, StaleData
from jigless.runs.sample_store import CycleRow
from jigless.sim.eye_in_hand import TableScene
from jigless.skills.inhand_correction import (
    Action,
    Thresholds,
    decide,
    inhand_error,
    picking_error,
    placing_error,
    vouched_prediction,
)
from jigless.skills.insertion import InsertionParams
from jigless.skills.insertion.lissajous import search_path

FAST = AutoMLConfig(max_iter=7, n_splits=3, estimators=("lr", "ridge"))
"""A quick fit for tests (the bench uses the paper's families and 10 folds)."""
SEED = 31
"""A development seed (benches report on held-out ones)."""


def _config(cycles: int, **kw: object) -> InhandRunConfig:
    return InhandRunConfig(cycles=cycles, seed=SEED, automl=FAST, worker="thread", **kw)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("seed003")
    run = InhandRun(_config(3), out)
    try:
        run.run()
        rows = run.store.rows()
        truth = [json.loads(ln) for ln in run.truth_path.read_text().splitlines()]
        yield run, rows, truth
    finally:
        run.close()


def test_each_cycle_is_committed_with_labels_from_the_robots_own_estimates(short_run):
    """Three corrective cycles (no model yet): every wheel seats, each row is in the store, and its ε terms
    are eq. 3 and 4 of the poses the robot measured itself — P̂, P̂_i, P_Lissajous, P_taught."""
    run, rows, truth = short_run
    assert [r.cycle for r in rows] == [0, 1, 2]
    assert all(t["seated"] for t in truth)
    assert run.store.journal_mode == "wal"
    for r in rows:
        assert (r.decision, r.branch, r.outcome) == ("corrective", "no_model", "ok")
        assert r.p_hat_i is not None and r.p_lissajous is not None and r.eps_inhand is not None
        np.testing.assert_allclose(r.eps_picking, picking_error(r.p_hat, r.p_hat_i), atol=1e-12)
        np.testing.assert_allclose(r.eps_placing, placing_error(r.p_lissajous, r.p_taught), atol=1e-12)
        np.testing.assert_allclose(
            r.eps_inhand, inhand_error(r.p_hat, r.p_hat_i, r.p_lissajous, r.p_taught), atol=1e-12
        )
        assert r.pick_s > 0 and r.assembly_s > 0 and r.cycle_s == pytest.approx(r.pick_s + r.assembly_s)
    samples = run.store.samples()
    np.testing.assert_array_equal(samples.p_hat, np.array([r.p_hat for r in rows]))


def test_the_jaws_centre_the_wheel_along_the_stroke_and_the_error_stays_along_the_fingers(short_run):
    """Figure 7 in the cycle: after the grasp the wheel is centred along the stroke; the error left, and the
    one a grasp at P̂ would have left, lie along the fingers."""
    _run, _rows, truth = short_run
    off = np.array([t["inhand_offset"] for t in truth])
    assert np.all(np.abs(off[:, 0]) < 0.08e-3)  # measured after the insertion: 0.06 mm at most
    at_p_hat = np.array([t["inhand_at_p_hat_m"] for t in truth])
    assert np.all(np.isfinite(at_p_hat)) and np.any(np.abs(at_p_hat - off[:, 1]) > 0.01e-3)


def test_a_blinded_camera_sees_no_wheel_and_the_cycle_stores_nothing(short_run):
    """The oracle wall from outside: with the camera showing the bare table the cycle finds no wheel, grasps
    nothing and stores no sample; the wheel stays where it was laid."""
    run, _rows, _truth = short_run
    tc = run.setup.toycar
    run.setup.camera.set_scene(TableScene())  # the camera's picture: the table alone
    try:
        row, truth = run.cycles.cycle(3, None, None)
    finally:
        run.setup.camera.set_scene(tc.scene)
    assert (row.outcome, row.eps_inhand, row.p_lissajous) == ("not_seen", None, None)
    assert np.allclose(tc.wheel_xy(), truth.wheel_xy, atol=1e-6)


def test_the_learner_side_never_imports_the_simulator():
    """The labels, decision, store and trainer see pose estimates only: none of their modules imports
    ``jigless.sim`` (which holds the parts' true poses)."""
    code = (
        "import sys\n"
        "import jigless.skills.inhand_correction, jigless.learning.inhand_automl\n"
        "import jigless.runs.sample_store, jigless.runs.trainer\n"
        "print(sorted(m for m in sys.modules if m.startswith('jigless.sim')))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def _row(cycle: int, branch: str, eps: float | None, star: float | None = 0.0) -> CycleRow:
    deploy = branch == "deploy"
    return CycleRow(
        p_hat=np.zeros(2),
        p_taught=np.zeros(2),
        decision="deploy" if deploy else "corrective",
        branch=branch,
        outcome="ok",
        pick_s=1.0,
        assembly_s=1.0,
        cycle_s=2.0,
        eps_inhand=None if eps is None else np.array([eps, 0.0]),
        eps_star=None if star is None or deploy else np.array([star, 0.0]),
        cycle=cycle,
    )


def test_two_deployed_misses_in_a_row_restart_the_training_set_at_the_first():
    rule = StaleData(clearance_m=0.11e-3, stale_after=2)
    assert not rule.note(_row(0, "no_model", 0.2e-3, None))
    assert not rule.note(_row(1, "deploy", None))
    assert not rule.note(_row(2, "fallback", 0.05e-3))  # missed the direct insertion by less than the fit
    assert not rule.note(_row(3, "fallback", 1.0e-3))  # one miss
    assert not rule.note(_row(4, "deploy", None))  # a good deployment ends the run of misses
    assert not rule.note(_row(5, "fallback", 1.0e-3))
    assert not rule.note(_row(6, "drift", 1.0e-3, None))  # no vouched prediction: leaves the count alone
    assert rule.note(_row(7, "score", -2.0e-3))  # a corrective label the model vouched for, missed
    assert rule.since == 5 and rule.misses == 0


class _Model:
    """A stand-in for a trained model: scores, training poses, a constant prediction."""

    def __init__(self, mae_m: float, n: int = 10) -> None:
        self.scores = (AxisScore(0.5, mae_m), AxisScore(0.95, 1e-5))
        self.train_inputs = np.array([[0.45 + 0.001 * i, -0.16] for i in range(n)])
        self.n_samples = n

    def predict(self, p_hat):
        return np.array([2e-4, -1e-4])


def test_a_model_vouches_for_its_prediction_only_where_it_is_accurate_and_trained():
    t = Thresholds()
    near, far = np.array([0.452, -0.161]), np.array([0.52, -0.10])
    np.testing.assert_array_equal(vouched_prediction(near, _Model(5e-5), t), [2e-4, -1e-4])  # R² 0.5 is fine
    assert vouched_prediction(near, _Model(2e-4), t) is None  # MAE over T_MAE
    assert vouched_prediction(far, _Model(5e-5), t) is None  # outside T_datadrift
    assert vouched_prediction(near, _Model(5e-5, n=4), t) is None  # too few samples
    assert vouched_prediction(near, None, t) is None


def test_t_score_can_ask_r2_of_the_fingers_axis_only():
    """The stroke axis's error is erased by the jaws: with ``r2_axes=("y",)`` a model accurate on x (MAE) but
    with a low R² there deploys; the paper's default asks both; MAE is asked of both either way."""
    near = np.array([0.452, -0.161])
    assert decide(near, _Model(5e-5), Thresholds()).action is Action.CORRECTIVE
    assert decide(near, _Model(5e-5), Thresholds(r2_axes=("y",))).action is Action.DEPLOY
    assert decide(near, _Model(2e-4), Thresholds(r2_axes=("y",))).action is Action.CORRECTIVE
    flat = _Model(5e-5)
    flat.scores = (AxisScore(0.1, 5e-5), AxisScore(-0.2, 2e-5))  # an error that hardly varies: R² ~ 0
    assert decide(near, flat, Thresholds(r2_axes=("y",))).action is Action.CORRECTIVE
    assert decide(near, flat, Thresholds(r2_axes=())).action is Action.DEPLOY  # T_MAE alone
    assert decide(near, _Model(2e-4), Thresholds(r2_axes=())).action is Action.CORRECTIVE
    with pytest.raises(ConfigError, match="r2_axes"):
        Thresholds(r2_axes=("z",))


def test_the_lissajous_search_lies_along_the_fingers_of_the_tool():
    """With ``lissajous_amp_m`` the curve spans its half-sides across the jaws (tool x) and along the
    fingers (tool y), turned with the tool; without, the square of the search radius (seed 001)."""
    p = InsertionParams(lissajous_amp_m=(0.0001, 0.004), lissajous_freq=(1, 7))
    for yaw in (0.0, 0.7):
        path = search_path(p, np.asarray(tool_down(yaw)))
        c, s = math.cos(yaw), math.sin(yaw)
        across = path @ np.array([c, s])
        along = path @ np.array([-s, c])
        assert np.max(np.abs(across)) == pytest.approx(0.0001, rel=0.02)
        assert np.max(np.abs(along)) == pytest.approx(0.004, rel=0.02)
    square = search_path(InsertionParams(), np.asarray(tool_down(0.3)))
    assert np.max(np.abs(square), axis=0) == pytest.approx([0.018, 0.018], rel=0.02)


def _bench(*args: str) -> subprocess.Popen[str]:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    cmd = [sys.executable, "-m", "jigless.cli", "bench", "seed003", "--seed", str(SEED), *args]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _cycles(db: Path) -> list[int]:
    if not db.exists():
        return []
    con = sqlite3.connect(db, timeout=30)
    try:
        return [c for (c,) in con.execute("SELECT cycle FROM cycles ORDER BY cycle")]
    except sqlite3.OperationalError:
        return []
    finally:
        con.close()


def test_a_run_killed_with_sigkill_keeps_its_cycles_and_resumes(tmp_path: Path):
    out = tmp_path / "run"
    db = out / "samples.sqlite"
    proc = _bench("--cycles", "4", "--out", str(out))
    deadline = time.monotonic() + 240
    while len(_cycles(db)) < 2 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    kept = _cycles(db)
    assert len(kept) >= 2 and kept == list(range(len(kept)))
    resumed = _bench("--cycles", "4", "--resume", str(db))
    _stdout, stderr = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, stderr[-2000:]
    assert _cycles(db) == [0, 1, 2, 3]
    truth = [json.loads(ln)["cycle"] for ln in (out / "trials.jsonl").read_text().splitlines()]
    assert truth == [0, 1, 2, 3]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cycles"] == 4 and summary["success_rate"] == 1.0
    assert (out / "figure11_cycle_time.png").stat().st_size > 0
    mismatched = _bench("--cycles", "5", "--resume", str(db))
    _out, err = mismatched.communicate(timeout=120)
    assert mismatched.returncode != 0 and "differs from these options" in err and "Traceback" not in err
