"""Replays: a recorded trial re-run from its configuration and seed, filmed, its wrench logged.

Trials are pure functions of (configuration, seed), so a run directory stores no video: ``jigless replay``
re-runs a trial with a :class:`~jigless.sim.recording.Recorder` attached (which does not change the
physics) and checks that the re-run ends as the record says — every step's evaluated error within
:data:`MATCH_TOL_M` and the same verdicts — so the film is the trial, not a look-alike.

Where a trial's configuration is found: an ``assemble`` run's ``config.json``; a bench's
``replays.json`` (:func:`register`), keyed by each trial line's ``"replay"`` field. A trial kind
(:data:`KINDS`) knows how to re-run its records and read their outcome: ``assembly`` (assemble runs,
bench seed000), ``insertion`` (bench seed001, insertion), ``artmap`` (bench seed004's CA-Assembly
insertions, each from the agent saved before it), ``joining`` (bench seed002-tactile's joinings),
``td3`` (bench seed002's evaluation episodes), ``cycle`` (bench seed003's production cycles, each re-run
with the cycles before it since the run started, with the models they read).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from jigless.errors import ConfigError
from jigless.runs.artmap_insertion import replay_insertion
from jigless.runs.campaign import read_trials, write_json
from jigless.runs.inhand_cycle import replay_cycle
from jigless.runs.insertion import InsertionTrialConfig, run_insertion_trial
from jigless.runs.joining import replay_joining
from jigless.runs.td3_episode import replay_td3_episode
from jigless.runs.trial import TrialConfig, run_trial
from jigless.sim.recording import Frame, Recorder, Threshold, Trace
from jigless.sim.timeline import Segment

MATCH_TOL_M = 1e-6
"""A replay matches its record when every evaluated error agrees to this [m]."""
PLACED_M = 0.008
"""A TD3 episode placed its block when the position error is within this (seed 002's 8 mm) [m]."""
REPLAYS = "replays.json"
"""A bench run directory's trial configurations, by key."""


@dataclass(frozen=True)
class TrialKind:
    """How to re-run one kind of trial record.

    Attributes:
        run: (run directory, configuration dict, the trial's record, recorder) → the result as a trial
            line records it. A kind without a Cell (a block environment's episode) films through the
            recorder's sink itself and leaves its last frame in ``recorder.last_frame``.
        errors: a result's evaluated errors [m], in order (compared within :data:`MATCH_TOL_M`).
        verdicts: a result's booleans (compared exactly).
        failed: whether a record is a failed trial.
        before: what a person should know before a record's replay starts (None: nothing).
    """

    run: Callable[[Path, dict[str, Any], dict[str, Any], Recorder], dict[str, Any]]
    errors: Callable[[dict[str, Any]], list[float]]
    verdicts: Callable[[dict[str, Any]], list[bool]]
    failed: Callable[[dict[str, Any]], bool]
    before: Callable[[dict[str, Any]], str | None] = lambda _r: None


def _assembly(_run_dir: Path, cfg: dict[str, Any], record: dict[str, Any], rec: Recorder) -> dict[str, Any]:
    return run_trial(TrialConfig.from_dict(cfg), int(record["seed"]), int(record["index"]), rec).to_dict()


def _insertion(_run_dir: Path, cfg: dict[str, Any], record: dict[str, Any], rec: Recorder) -> dict[str, Any]:
    config = InsertionTrialConfig.from_dict(cfg)
    return run_insertion_trial(config, int(record["seed"]), int(record["index"]), rec).to_dict()


def _artmap(run_dir: Path, cfg: dict[str, Any], _record: dict[str, Any], rec: Recorder) -> dict[str, Any]:
    return replay_insertion(run_dir, cfg, rec)


def _td3(_run_dir: Path, cfg: dict[str, Any], record: dict[str, Any], rec: Recorder) -> dict[str, Any]:
    return replay_td3_episode(cfg, int(record["structure"]), rec)


def _joining(_run_dir: Path, cfg: dict[str, Any], record: dict[str, Any], rec: Recorder) -> dict[str, Any]:
    return replay_joining(cfg, int(record["trial"]), rec)


def _cycle_before(r: dict[str, Any]) -> str | None:
    start, k = int(r.get("started_at", 0)), int(r["index"])
    if start >= k:
        return None
    return (
        f"cycle {k} follows from the cycles before it: re-running cycles {start}–{k - 1} first (seconds each)"
    )


def _cycle_errors(r: dict[str, Any]) -> list[float]:
    vals = [r["seat_error_m"], *r["inhand_offset"], *r["p_hat_error"]]
    return [float(v) for v in vals if v is not None and math.isfinite(float(v))]


KINDS: dict[str, TrialKind] = {
    "assembly": TrialKind(
        _assembly,
        lambda r: [e for s in r["steps"] for e in (s["error_xy_m"], s["error_z_m"])],
        lambda r: [bool(r["completed"])] + [bool(s["place_success"]) for s in r["steps"]],
        lambda r: not r["completed"],
    ),
    "insertion": TrialKind(
        _insertion,
        lambda r: [r["error_xy_m"], r["error_z_m"]],
        lambda r: [bool(r["success"]), bool(r["claimed"]), bool(r["aborted"])],
        lambda r: not r["success"],
    ),
    "artmap": TrialKind(
        _artmap,
        lambda r: [1e-3 * r["true_depth_mm"]],
        lambda r: [bool(r["success"]), bool(r["claimed"])],
        lambda r: not r["success"],
    ),
    "td3": TrialKind(
        _td3,
        lambda r: [r["position_error_m"], r["first_block_displacement_m"], r["cost"]],
        lambda r: [],
        lambda r: r["position_error_m"] > PLACED_M,
    ),
    "joining": TrialKind(
        _joining,
        lambda r: [r["position_error_m"], r["lateral_error_m"], r["height_error_m"]],
        lambda r: [bool(r["joined"]), bool(r["jammed"])],
        lambda r: not r["joined"],
    ),
    "cycle": TrialKind(
        replay_cycle,
        _cycle_errors,
        lambda r: [bool(r["seated"]), r["outcome"] == "ok", r["decision"] == "deploy"],
        lambda r: not r["seated"],
        _cycle_before,
    ),
}
"""Trial kinds that can be replayed, by the name a run directory records."""


def register(run_dir: Path, kind: str, config: dict[str, Any]) -> str:
    """Record in ``run_dir/replays.json`` that trial lines carrying ``"replay": key`` (the key returned)
    are ``kind`` trials of ``config`` — what a bench calls before it writes such lines."""
    if kind not in KINDS:
        raise ConfigError(f"unknown trial kind {kind!r}; known: {', '.join(KINDS)}")
    key = config_key(kind, config)
    f = run_dir / REPLAYS
    book = json.loads(f.read_text()) if f.exists() else {}
    if key not in book:
        book[key] = {"kind": kind, "config": config}
        run_dir.mkdir(parents=True, exist_ok=True)
        write_json(f, book)
    return key


def config_key(kind: str, config: dict[str, Any]) -> str:
    """A short key naming ``config`` (the first 12 hex digits of its canonical JSON's SHA-256)."""
    blob = json.dumps({"kind": kind, "config": config}, sort_keys=True).encode()
    return hashlib.sha256(blob).hexdigest()[:12]


def trial_records(run_dir: Path) -> list[dict[str, Any]]:
    """The trial lines of ``run_dir/trials.jsonl``: an ``assemble`` run's one per trial index (a resumed
    run's later record of a trial replaces an earlier one), a bench's every line, in order (its
    configurations share indices); a line an interruption cut short is skipped with a warning."""
    f = run_dir / "trials.jsonl"
    if not f.exists():
        raise ConfigError(f"{run_dir}: not a run directory with trials (no trials.jsonl)")
    assemble_run = (run_dir / "config.json").exists() and not (run_dir / REPLAYS).exists()
    return read_trials(f, every_line=not assemble_run)


def by_index(records: list[dict[str, Any]]) -> bool:
    """Whether trials are named by their ``index`` (every record has one, no two the same: an
    ``assemble`` run), else by their line."""
    idx = [r.get("index") for r in records]
    return None not in idx and len(set(idx)) == len(idx)


def select(records: list[dict[str, Any]], trial: int) -> tuple[int, dict[str, Any]]:
    """(line number, record) of trial ``trial``: the record with that ``index`` where the indices are
    unique (an ``assemble`` run), else the ``trial``-th line (0-based; a bench that runs several
    configurations)."""
    if by_index(records):
        idx = [int(r["index"]) for r in records]
        for n, r in enumerate(records):
            if r.get("index") == trial:
                return n, r
        have = f"{len(records)} trials, indices {min(idx)}–{max(idx)}"
        raise ConfigError(f"no trial {trial} in this run ({have})")
    if not 0 <= trial < len(records):
        raise ConfigError(f"no trial {trial}: this run's trials.jsonl has {len(records)} lines (0-based)")
    return trial, records[trial]


def config_of(run_dir: Path, record: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """(trial kind, configuration) of ``record`` in ``run_dir``."""
    key = record.get("replay")
    if key is not None:
        f = run_dir / REPLAYS
        book = json.loads(f.read_text()) if f.exists() else {}
        if key not in book:
            raise ConfigError(f"{run_dir}: trial's configuration {key!r} is not in {REPLAYS}")
        return str(book[key]["kind"]), dict(book[key]["config"])
    if (run_dir / "config.json").exists() and "steps" in record:
        return "assembly", json.loads((run_dir / "config.json").read_text())
    raise ConfigError(
        f"{run_dir}: its trials cannot be replayed (no config.json, and its trial lines name no "
        f"configuration: a run written before replays, or a bench that does not record them)"
    )


@dataclass
class Replay:
    """A re-run trial: the record, the re-run's result, whether they match, what was recorded."""

    line: int
    record: dict[str, Any]
    result: dict[str, Any]
    kind: str
    matches: bool
    max_error_diff_m: float
    trace: Trace
    thresholds: list[Threshold]
    segments: list[Segment]
    final_frame: Frame | None
    frames: int
    video: Path | None


def replay(
    run_dir: Path,
    trial: int,
    out: Path | None = None,
    fps: float = 8.0,
    speed: float = 2.0,
    size: tuple[int, int] = (640, 360),
    progress: Callable[[float], None] | None = None,
) -> Replay:
    """Re-run trial ``trial`` of ``run_dir`` (see :func:`select`), filming it into ``out`` (``.mp4`` or
    ``.gif``; None: no film, only the wrench and the final picture) at ``fps`` frames per simulated second,
    played ``speed`` times faster than simulated time. ``progress(t)`` is told the simulated time [s]
    at each frame."""
    records = trial_records(run_dir)
    line, record = select(records, trial)
    kind_name, cfg = config_of(run_dir, record)
    kind = KINDS[kind_name]
    writer = None if out is None else open_video(out, fps * speed)

    def sink(frame: Frame) -> None:
        if writer is not None:
            writer(frame)
        if progress is not None and rec.cell is not None:
            progress(float(rec.cell.time))

    title = f"{run_dir.name} | " + (f"trial {record['index']}" if by_index(records) else f"line {line}")
    rec = Recorder(sink if writer is not None else None, fps=fps, size=size, title=title, pictures=True)
    final = None
    try:
        result = kind.run(run_dir, cfg, record, rec)
        if rec.cell is not None:
            final = rec.render(f"final state | t = {rec.cell.time:5.1f} s")
        else:  # (a block episode films itself, its final state held)
            final = rec.last_frame
        if writer is not None and final is not None and rec.cell is not None:
            for _ in range(max(1, round(fps * speed))):  # hold the final state for a second
                writer(final)
    finally:
        if writer is not None:
            writer(None)
        segments = rec.segments
        rec.close()
    a, b = kind.errors(record), kind.errors(result)
    diff = max((abs(x - y) for x, y in zip(a, b, strict=False)), default=0.0)
    same = len(a) == len(b) and kind.verdicts(record) == kind.verdicts(result) and diff <= MATCH_TOL_M
    if not all(map(math.isfinite, b)):
        same = False
    return Replay(
        line,
        record,
        result,
        kind_name,
        same,
        diff,
        rec.trace,
        rec.thresholds,
        segments,
        final,
        rec.frames,
        out,
    )


def open_video(path: Path, fps: float) -> Callable[[Frame | None], None]:
    """A frame sink writing ``path`` (``.mp4``: H.264 in yuv420p, what browsers play; ``.gif``); call it
    with None to close the file. The encoder is imageio-ffmpeg's bundled ffmpeg (nothing is downloaded)."""
    import imageio.v2 as iio

    suffix = path.suffix.lower()
    path.parent.mkdir(parents=True, exist_ok=True)
    if suffix == ".mp4":
        w = iio.get_writer(
            path,
            format="FFMPEG",
            fps=fps,
            codec="libx264",
            pixelformat="yuv420p",
            quality=6,
            macro_block_size=8,
        )
    elif suffix == ".gif":
        w = iio.get_writer(path, format="GIF", mode="I", duration=1000.0 / fps, loop=0)
    else:
        raise ConfigError(f"{path}: a replay is written as .mp4 or .gif")

    def sink(frame: Frame | None) -> None:
        if frame is None:
            w.close()
        else:
            w.append_data(frame)

    return sink
