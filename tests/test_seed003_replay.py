"""Seed 003's production cycles replay alone: a cycle is re-run with the cycles since its process started and
the models they read, before and after a resume and across the drift, and a replay that ends otherwise than
its line says so."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import run_cli
from jigless.learning.inhand_automl import AutoMLConfig
from jigless.runs.inhand_run import InhandRun
from jigless.runs.inhand_setup import CAMERA_KNOCK, InhandRunConfig
from jigless.runs.replay import replay

FAST = AutoMLConfig(max_iter=7, n_splits=3, estimators=("lr", "ridge"))
"""A quick fit (the bench uses the paper's families and 10 folds)."""
SEED = 37
"""A development seed (benches report on held-out ones)."""


class _Stop(Exception):
    pass


@pytest.fixture(scope="module")
def resumed_run(tmp_path_factory):
    """Five cycles with the camera knocked at cycle 1: the first process stops after cycle 2 (its rows
    committed), a resumed one runs cycles 3 and 4."""
    out = tmp_path_factory.mktemp("seed003-replay") / "run"
    cfg = InhandRunConfig(cycles=5, seed=SEED, automl=FAST, worker="thread", drift_at=1, drift="camera")

    def stop_after_two(row, _truth, _model):
        if row.cycle == 2:
            raise _Stop

    run = InhandRun(cfg, out)
    nominal = run.setup.rig.config.mount
    try:
        with pytest.raises(_Stop):
            run.run(stop_after_two)
        knocked = run.setup.rig.config.mount
    finally:
        run.close()
    run = InhandRun(cfg, out, resume=True)
    try:
        resumed_mount = run.setup.rig.config.mount
        run.run()
    finally:
        run.close()
    lines = [json.loads(ln) for ln in (out / "trials.jsonl").read_text().splitlines()]
    return out, lines, nominal, knocked, resumed_mount


def test_a_resumed_run_starts_from_the_drifted_cell_and_its_lines_say_where_each_process_started(resumed_run):
    _out, lines, nominal, knocked, resumed_mount = resumed_run
    want = nominal @ CAMERA_KNOCK
    for mount in (knocked, resumed_mount):  # (a resume past the knock rebuilds the knocked cell)
        np.testing.assert_allclose(mount.p, want.p, atol=1e-12)
        np.testing.assert_allclose(mount.rotation, want.rotation, atol=1e-12)
    assert [ln["index"] for ln in lines] == [0, 1, 2, 3, 4]
    assert [ln["started_at"] for ln in lines] == [0, 0, 0, 3, 3]
    assert len({ln["replay"] for ln in lines}) == 1


@pytest.mark.parametrize("cycle", [2, 4])
def test_a_cycle_replays_as_recorded_before_and_after_the_resume(resumed_run, cycle):
    out, lines, *_ = resumed_run
    r = replay(out, cycle)
    assert r.kind == "cycle" and r.matches, (r.max_error_diff_m, r.result, lines[cycle])
    assert r.max_error_diff_m <= 1e-6
    assert r.result["seated"] == lines[cycle]["seated"] and r.result["decision"] == lines[cycle]["decision"]
    assert r.final_frame is not None and r.final_frame.ndim == 3
    t, _step, _w = r.trace.arrays()
    assert len(t) > 100  # the filmed cycle's control steps only
    assert r.segments and r.segments[0].start_s >= t[0] - 0.02  # its phases only (a control step: 10 ms)
    assert {"grasp", "search"} <= {s.phase for s in r.segments}


def test_a_cycle_replay_that_ends_otherwise_than_its_line_says_so(resumed_run, tmp_path):
    out, lines, *_ = resumed_run
    bent = tmp_path / "bent"
    bent.mkdir()
    for f in ("samples.sqlite", "replays.json", "config.json"):
        if (out / f).exists():
            (bent / f).write_bytes((out / f).read_bytes())
    lines = [dict(ln) for ln in lines]
    lines[4]["seat_error_m"] += 1e-3
    (bent / "trials.jsonl").write_text("".join(json.dumps(ln) + "\n" for ln in lines))
    cli = run_cli("replay", bent, "--trial", "4", "--out", tmp_path / "c4.gif", "--fps", "0.5")
    assert cli.returncode == 2 and "Traceback" not in cli.stderr
    assert "differs from the record" in cli.stdout and "1.00e-03 m" in cli.stdout
