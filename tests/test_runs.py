import json
import subprocess
import sys

import pytest


def _assemble(sample_dir, out, workers, trials=2):
    cmd = [
        sys.executable,
        "-m",
        "jigless.cli",
        "assemble",
        str(sample_dir / "stack4-plastic.step"),
        "--trials",
        str(trials),
        "--seed",
        "3",
        "--workers",
        str(workers),
        "--out",
        str(out),
        "--no-replays",
    ]
    r = subprocess.run(cmd, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    return r


@pytest.mark.slow
def test_assemble_writes_run_dir_and_is_worker_independent(sample_dir, tmp_path):
    r = _assemble(sample_dir, tmp_path / "w1", 1)
    assert "Completion" in r.stdout
    _assemble(sample_dir, tmp_path / "w2", 2)
    for f in ("config.json", "trials.jsonl", "summary.json", "report.html", "assembled.png"):
        assert (tmp_path / "w1" / f).exists(), f
    s1 = (tmp_path / "w1" / "summary.json").read_text()
    s2 = (tmp_path / "w2" / "summary.json").read_text()
    assert s1 == s2
    summary = json.loads(s1)
    assert 0.0 <= summary["completion_rate"] <= 1.0
    assert summary["completion_rate"] == 1.0, summary
    trials = [json.loads(x) for x in (tmp_path / "w1" / "trials.jsonl").read_text().splitlines()]
    assert [t["index"] for t in trials] == [0, 1]


def test_report_on_a_missing_run_dir_is_one_line(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "jigless.cli", "report", str(tmp_path)], capture_output=True, text=True
    )
    assert r.returncode == 1 and r.stderr.startswith("error:") and len(r.stderr.splitlines()) == 1


def test_unknown_sample_lists_valid_names(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "jigless.cli", "samples", "export", "nope", str(tmp_path / "x.step")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1
    assert "stack4-metal" in r.stderr and "stack4-plastic" in r.stderr


def test_usage_errors_are_one_line(tmp_path):
    for args in (
        ["assemble", "--trials", "0"],
        ["frobnicate"],
        ["analyze"],
        ["assemble", "--displaced-fraction", "1.5", "--trials", "1"],
    ):
        r = subprocess.run([sys.executable, "-m", "jigless.cli", *args], capture_output=True, text=True)
        assert r.returncode != 0, args
        assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("error:"), (args, r.stderr)


@pytest.mark.slow
def test_report_summarises_an_interrupted_run(sample_dir, tmp_path):
    out = tmp_path / "run"
    _assemble(sample_dir, out, 1, trials=1)
    (out / "summary.json").unlink()
    (out / "report.html").unlink()
    with (out / "trials.jsonl").open("a") as f:
        f.write('{"index": 1, "seed"')  # the line a kill cut short
    r = subprocess.run(
        [sys.executable, "-m", "jigless.cli", "report", str(out), "--no-replays"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 1 and (out / "report.html").exists()


@pytest.mark.slow
def test_a_killed_run_resumes_to_the_summary_of_an_uninterrupted_one(sample_dir, tmp_path):
    import os
    import signal
    import time

    whole, cut = tmp_path / "whole", tmp_path / "cut"
    _assemble(sample_dir, whole, 1, trials=3)
    cmd = [sys.executable, "-m", "jigless.cli", "assemble", str(sample_dir / "stack4-plastic.step")]
    cmd += ["--trials", "3", "--seed", "3", "--workers", "1", "--out", str(cut), "--no-replays"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    record = cut / "trials.jsonl"
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and proc.poll() is None:
        if record.exists() and record.read_text().count("\n") >= 1:
            break
        time.sleep(0.2)
    os.kill(proc.pid, signal.SIGKILL)  # mid-campaign: one trial recorded, the next one running
    proc.wait()
    assert not (cut / "summary.json").exists()
    with record.open("a") as f:
        f.write('{"index": 1, "seed"')  # and the line the kill cut short
    r = subprocess.run(
        [sys.executable, "-m", "jigless.cli", "report", str(cut), "--no-replays"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert "cut short" in r.stderr  # the torn line is skipped with a warning
    assert json.loads((cut / "summary.json").read_text())["trials"] == 1
    r = subprocess.run(
        [sys.executable, "-m", "jigless.cli", "assemble", "--resume", str(cut), "--no-replays"],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert (cut / "summary.json").read_text() == (whole / "summary.json").read_text()
    lines = [json.loads(x) for x in record.read_text().splitlines()]
    assert [t["index"] for t in lines] == [0, 1, 2]
    strip = [{k: v for k, v in t.items() if k != "wall_s"} for t in lines]
    whole_lines = [json.loads(x) for x in (whole / "trials.jsonl").read_text().splitlines()]
    assert strip == [{k: v for k, v in t.items() if k != "wall_s"} for t in whole_lines]


def test_resume_of_a_directory_that_is_no_run_is_one_line(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "jigless.cli", "assemble", "--resume", str(tmp_path)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 1 and len(r.stderr.strip().splitlines()) == 1 and "not a run directory" in r.stderr


def test_a_learned_runs_config_names_its_weight_files_by_hash():
    import hashlib

    from jigless.runs.assemble import weights_record
    from jigless.skills.registry import skill_set

    assert weights_record(skill_set("baseline")) == []
    rec = weights_record(skill_set("learned"))
    assert [w["file"] for w in rec] == ["grasp.pt", "place.pt", "stn.pt"]
    for w in rec:
        with open(w["path"], "rb") as f:
            assert hashlib.sha256(f.read()).hexdigest() == w["sha256"]
    assert [w["file"] for w in weights_record(skill_set("learned-no-stn", insert="spiral"))] == [
        "grasp.pt",
        "place.pt",
    ]


def test_ctrl_c_exits_130_with_one_line(monkeypatch, capsys):
    """typer returns (not raises) the status of an interrupted command under standalone_mode=False."""
    import importlib

    import typer

    cli_app = importlib.import_module("jigless.cli.app")  # (the package attribute `app` is the Typer)

    fake = typer.Typer()

    @fake.command()
    def work() -> None:
        raise KeyboardInterrupt

    @fake.command()
    def fine() -> None:
        pass

    monkeypatch.setattr(cli_app, "app", fake)
    with pytest.raises(SystemExit) as e:
        cli_app.main(["work"])
    assert e.value.code == 130
    assert capsys.readouterr().err.strip() == "interrupted"
    cli_app.main(["fine"])  # a command that ends normally returns, status 0
