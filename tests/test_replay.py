"""Replays, the timeline of phases and the recorder: a film is the trial it says it is, and watching a
trial changes nothing of it."""

import itertools
import json
import shutil
from dataclasses import replace

import numpy as np
import pytest

from conftest import run_cli
from jigless.sim.timeline import Timeline, phase_totals


class Clock:
    time = 0.0


def test_the_timeline_names_primitives_by_the_innermost_phase_and_merges_what_continues():
    c, tl = Clock(), Timeline()
    with tl.primitive("transfer", c):
        c.time = 1.0
    with tl.label("insert"):
        with tl.primitive("contact", c):
            c.time = 2.0
            with tl.primitive("wait", c):  # inside another primitive: part of it
                c.time = 2.5
        with tl.label("search"), tl.primitive("contact", c):
            assert tl.current == "search"
            c.time = 3.0
        with tl.primitive("contact", c):
            c.time = 3.5
    with tl.primitive("wait", c):
        pass  # no time: no segment
    rows = [(g.phase, g.start_s, g.end_s) for g in tl.segments]
    assert rows == [("transfer", 0.0, 1.0), ("insert", 1.0, 2.5), ("search", 2.5, 3.0), ("insert", 3.0, 3.5)]
    assert phase_totals(rows) == {"transfer": 1.0, "search": 0.5, "insert": 2.0}


def test_a_recorder_changes_nothing_of_a_trial_and_the_phases_cover_every_step(sample_dir):
    from jigless.runs.trial import TrialConfig, run_trial
    from jigless.sim.recording import Recorder

    cfg = TrialConfig(str(sample_dir / "stack4-plastic.step"))
    plain = run_trial(cfg, 11, 0).to_dict()
    rec = Recorder(None)
    watched = run_trial(cfg, 11, 0, rec).to_dict()
    plain.pop("wall_s"), watched.pop("wall_s")
    assert watched == plain
    assert plain["completed"]
    names = set()
    for s in plain["steps"]:
        ph = s["phases"]
        assert all(a[2] == pytest.approx(b[1], abs=1e-3) for a, b in itertools.pairwise(ph))  # contiguous
        assert sum(b - a for _p, a, b in ph) == pytest.approx(s["duration_s"], abs=2e-3)
        names |= {p for p, _a, _b in ph}
    assert {"transfer", "look", "grasp", "place", "insert", "press", "release"} <= names
    t, step, w = rec.trace.arrays()
    assert len(t) == pytest.approx(plain["cycle_time_s"] / 0.01, rel=0.01)  # one sample per control step
    assert set(step.tolist()) == {-1, 0, 1, 2, 3}
    assert float(np.max(-w[:, 2])) > 15.0  # the snap fits' CAD push was felt
    assert {th.name for th in rec.thresholds} >= {"insert_push_n", "press_force_n"}


@pytest.fixture(scope="module")
def failing_run(sample_dir, tmp_path_factory):
    """Two trials on a development seed, the base displaced up to 15 cm: trial 0 loses the base (moved
    11 cm, out of the place's search), trial 1 completes; `assemble` films both into its report."""
    out = tmp_path_factory.mktemp("runs") / "fail"
    args = ["assemble", sample_dir / "stack4-plastic.step", "--trials", 2, "--seed", 5]
    r = run_cli(*args, "--displacement", 0.15, "--displaced-fraction", 1.0, "--out", out)
    assert r.returncode == 0, r.stderr[-2000:]
    return out


def test_the_report_films_a_success_and_every_failure_with_its_card(failing_run):
    trials = [json.loads(x) for x in (failing_run / "trials.jsonl").read_text().splitlines()]
    assert [t["completed"] for t in trials] == [False, True]
    page = (failing_run / "report.html").read_text()
    for anchor in ("replays", "time", "failures", "replay-0", "replay-1", "failure-0", "forces-1"):
        assert f"id='{anchor}'" in page
    assert page.count("<video") == 2 and "the re-run matches the record" in page
    card = page[page.index("id='failure-0'") :]
    assert "2 of the plan: shaft" in card and "tolerance 1.0 mm" in card and "href='#replay-0'" in card
    assert "the skill says" in card and "not found" in card  # the place's own account
    assert (failing_run / "replays" / "trial-0.mp4").stat().st_size > 10_000


def test_the_report_loads_in_a_headless_browser_and_shows_its_sections(failing_run):
    from jigless.report.browser import Browser, BrowserError, chromium

    if chromium() is None:
        pytest.skip(
            "no Chromium on this machine (Debian: apt-get install chromium): the browser test is skipped"
        )
    try:
        browser = Browser()
    except (BrowserError, OSError) as e:  # (an install cut short by make test's time limit, say)
        pytest.skip(f"Chromium is there but does not start ({e}): the browser test is skipped")
    with browser as b:
        check = b.open(failing_run / "report.html")
    assert check.console == [] and check.failed_loads == []
    f = check.facts
    assert {"results", "replays", "time", "failures", "assembled"} <= set(f["sections"])
    assert f["images"] >= 8 and f["broken_images"] == 0
    assert f["videos"] == 2 and f["video_errors"] == 0
    if f["h264"]:  # (a Chromium built without H.264 cannot read the films' metadata)
        assert f["videos_with_metadata"] == 2


def test_replay_writes_a_film_that_matches_the_record(failing_run, tmp_path):
    import imageio.v2 as iio

    r = run_cli("replay", failing_run, "--trial", 1, "--out", tmp_path / "t1.gif", "--fps", 1)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "matches the record" in r.stdout
    frames = iio.mimread(tmp_path / "t1.gif")
    cycle = json.loads((failing_run / "trials.jsonl").read_text().splitlines()[1])["cycle_time_s"]
    assert len(frames) >= int(cycle)  # one a simulated second, and the final state held
    assert frames[0].shape[:2] == (360, 640)


def test_a_replay_that_ends_otherwise_than_its_record_says_so(insertion_run, tmp_path):
    run = tmp_path / "run"
    shutil.copytree(insertion_run, run)
    lines = (run / "trials.jsonl").read_text().splitlines()
    t = json.loads(lines[0])
    t["error_xy_m"] += 1e-4
    (run / "trials.jsonl").write_text("\n".join([json.dumps(t), *lines[1:]]) + "\n")
    r = run_cli("replay", run, "--trial", 0, "--out", tmp_path / "x.gif", "--fps", 0.5)
    assert r.returncode == 2 and "differs from the record" in r.stdout


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--trial", 9], "no trial 9"),
        (["--out", "x.avi"], ".mp4 or .gif"),
    ],
)
def test_bad_replay_requests_are_one_line(failing_run, args, says):
    r = run_cli("replay", failing_run, *args)
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and says in r.stderr, r.stderr


def test_replay_of_a_directory_that_is_no_run_is_one_line(tmp_path):
    r = run_cli("replay", tmp_path)
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "trials.jsonl" in r.stderr


@pytest.fixture(scope="module")
def insertion_run(tmp_path_factory):
    """A bench-like run directory of two insertion trials given too little time (they fail)."""
    from jigless.bench.insertion import run_trials
    from jigless.runs.insertion import InsertionTrialConfig
    from jigless.samples import sample_path
    from jigless.skills.insertion import InsertionParams

    out = tmp_path_factory.mktemp("runs") / "insertion"
    out.mkdir()
    cfg = InsertionTrialConfig(
        str(sample_path("peghole-c021-sharp")), "jamming", params=InsertionParams(timeout_s=1.5)
    )
    assert InsertionTrialConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    res = run_trials(cfg, 2, 7, 1, out / "trials.jsonl", {"sample": "c021-sharp"})  # (a development seed)
    assert not any(r.success for r in res)
    (out / "results.md").write_text("## bench insertion\n")
    return out


def test_a_bench_runs_failed_insertion_is_in_its_gallery_with_replay_and_trace(insertion_run, tmp_path):
    from jigless.report.html import write_report
    from jigless.runs.replay import replay

    run = tmp_path / "run"
    shutil.copytree(insertion_run, run)
    r = replay(run, 0)
    assert r.matches and r.kind == "insertion"
    assert {th.name for th in r.thresholds} >= {"contact_force_n", "force_limit_n"}
    write_report(run)
    page = (run / "report.html").read_text()
    assert "Failure gallery (2 failed of 2)" in page
    card = page[page.index("id='failure-0'") :]
    assert "strategy claimed" in card and "href='#replay-0'" in card and "contact wrench" in card


def test_the_report_of_a_training_run_shows_curves_checkpoints_and_films_the_policy(tmp_path):
    from jigless.report.html import write_report
    from jigless.skills.weights import PACKAGE_WEIGHTS as shipped

    record = json.loads((shipped / "td3_blockplace.json").read_text())
    (tmp_path / "config.json").write_text(json.dumps(record["config"]))
    (tmp_path / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in record["curves"]))
    shutil.copy(shipped / "td3_blockplace.zip", tmp_path)
    write_report(tmp_path)
    page = (tmp_path / "report.html").read_text()
    for anchor in ("curves", "checkpoints", "policy"):
        assert f"id='{anchor}'" in page
    assert "td3_blockplace.zip" in page and "position error" in page and page.count("<video") == 1
    assert (tmp_path / "replays" / "policy.mp4").stat().st_size > 10_000


def test_a_directory_that_is_no_run_has_no_report(tmp_path):
    r = run_cli("report", tmp_path)
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "not a run directory" in r.stderr


def test_a_trial_config_survives_the_record():
    from jigless.runs.trial import TrialConfig
    from jigless.sim.config import CellConfig

    cfg = TrialConfig("x.step", replace(CellConfig(), robot="ur5e"), "baseline", "spiral")
    assert TrialConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


def test_an_online_learning_agents_insertion_replays_from_the_agent_saved_before_it(tmp_path):
    from jigless.runs.artmap_insertion import artmap_config, insert_once
    from jigless.runs.campaign import append_jsonl
    from jigless.runs.replay import register, replay
    from jigless.skills.insertion.artmap import CAAssembly
    from jigless.skills.weights import PACKAGE_WEIGHTS

    agent = CAAssembly.load(PACKAGE_WEIGHTS / "ca_assembly.json")  # the shipped PKB (bench seed004 forms it)
    (tmp_path / "agents").mkdir()
    for n, offset in ((1, (1.2, 0.8)), (2, (2.5, 2.5))):  # the second starts from what the first learned
        snap = agent.save(tmp_path / "agents" / f"chamfered_{n:02d}.json")
        key = register(tmp_path, "artmap", artmap_config("peg004-circle", offset, n, snap.name))
        row, _log = insert_once(agent, "peg004-circle", offset, n)
        append_jsonl(tmp_path / "trials.jsonl", {**row, "sequence": "chamfered", "replay": key})
    r = replay(tmp_path, 1)
    assert r.kind == "artmap" and r.matches, (r.record, r.result)
    assert r.result["motions"] == r.record["motions"] and len(r.trace.time_s) > 10


def test_a_tactile_joining_of_the_bench_replays_with_its_tactile_images(tmp_path):
    from jigless.runs.replay import replay

    out = tmp_path / "b"
    r = run_cli(
        "bench", "seed002-tactile", "--trials", 1, "--seed", 7, "--variants", "scripted", "--out", out
    )
    assert r.returncode == 0, r.stderr[-2000:]  # (a development seed)
    assert "id='replay-0'" in (out / "report.html").read_text()
    again = replay(out, 0)
    assert again.kind == "joining" and again.matches, (again.record, again.result)
    assert again.final_frame is not None and again.final_frame.shape == (360, 640, 3)
