"""Replays in a report, and the failure gallery: every failed trial with its step, the evaluator's error
against the tolerance, the skill's own claim, a render of its final state, its replay and its wrench.

Filming re-runs trials (:func:`jigless.runs.replay.replay`), so a report films a bounded number of them:
the first success and the first ``max_failures`` failures; the gallery lists every failure, with its
pictures where it was filmed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from jigless.errors import ConfigError
from jigless.report.forces import force_figure
from jigless.report.page import Page, esc, image_tag, png_of
from jigless.runs.replay import KINDS, Replay, by_index, config_of, replay
from jigless.sim.evaluation import BASE_AREA_TOL_M, PLACE_TOL_TILT_DEG, PLACE_TOL_XY_M, PLACE_TOL_Z_M
from jigless.sim.recording import png

FILM_FPS = 6.0
"""A report's films: frames per simulated second (played at twice the simulated speed: 12 fps)."""
REPLAY_DIR = "replays"
"""Where a report's films go, inside the run directory (``trial-<index>.mp4``)."""


@dataclass
class Filmed:
    """A trial the report re-ran: its replay, film, final picture and force panel (PNG bytes)."""

    replay: Replay
    video: Path
    final_png: bytes
    force_png: bytes | None
    index: int
    """What ``jigless replay --trial`` calls the trial (its index in an assemble run, else its line); the
    page's anchors use it."""
    name: str
    """``trial K`` or ``line K`` (of a bench's trials.jsonl)."""


Kinds = list[str | None]
"""Per trial record, its trial kind (:data:`jigless.runs.replay.KINDS`), None where it cannot be replayed."""
TAGS = ("product", "skills", "sample", "phase", "sequence", "controller")
"""A bench's fields that say which of its configurations a trial line belongs to."""
VERDICTS = ("completed", "success", "joined")
"""The fields that say whether a record of a kind that cannot be replayed failed."""


def kinds_of(run_dir: Path, records: list[dict[str, Any]]) -> Kinds:
    """Each record's trial kind (None: not replayable — a run written before replays, or a bench whose
    trials are not recorded for it)."""
    out: Kinds = []
    known: dict[object, str | None] = {}
    for rec in records:
        key = rec.get("replay", "config.json")
        if key not in known:
            try:
                known[key] = config_of(run_dir, rec)[0]
            except ConfigError:
                known[key] = None
        out.append(known[key])
    return out


def failed(kind: str | None, rec: dict[str, Any]) -> bool:
    """Whether ``rec`` is a failed trial (by its kind's rule, else by its verdict field)."""
    if kind is not None:
        return KINDS[kind].failed(rec)
    return any(k in rec and not rec[k] for k in VERDICTS)


def choose(records: list[dict[str, Any]], kinds: Kinds, max_failures: int) -> list[int]:
    """Line numbers to film: the first replayable success, then the first ``max_failures`` replayable
    failures."""
    able = [(n, r, k) for n, (r, k) in enumerate(zip(records, kinds, strict=True)) if k is not None]
    ok = [n for n, r, k in able if not failed(k, r)][:1]
    bad = [n for n, r, k in able if failed(k, r)][:max_failures]
    return ok + bad


def film(
    run_dir: Path, records: list[dict[str, Any]], lines: list[int], tick: Callable[[str], None] | None = None
) -> list[Filmed]:
    """Re-run and film each trial on ``lines`` into ``run_dir/replays/``."""
    out = []
    unique = by_index(records)
    for n in lines:
        rec = records[n]
        key = int(rec["index"]) if unique else n
        video = run_dir / REPLAY_DIR / f"trial-{key}.mp4"
        r = replay(run_dir, key, video, fps=FILM_FPS)
        still = png(r.final_frame) if r.final_frame is not None else b""
        steps = rec.get("steps")
        parts = [s["part"] for s in steps] if isinstance(steps, list) else []
        parts = parts or [str(rec.get("product") or rec.get("controller") or "the insertion")]
        fig = force_figure(r.trace, r.segments, r.thresholds, parts)
        name = f"trial {key}" if unique else f"line {key}"
        out.append(Filmed(r, video, still, None if fig is None else png_of(fig), key, name))
        if tick is not None:
            tick(f"trial {key}")
    return out


def failure_facts(kind: str | None, rec: dict[str, Any]) -> list[tuple[str, str]]:
    """What a failed trial's card says: the failed step, the evaluator's error against the tolerance, the
    skill's claim."""
    if kind == "joining" or (kind is None and "joined" in rec):
        return _joining_facts(rec)
    if kind == "td3":
        return [
            ("step", f"episode {rec['structure']} of the {rec['set']} set"),
            ("position error", f"{1e3 * rec['position_error_m']:.2f} mm (placed within 8 mm; a fit 2 mm)"),
            ("orientation error", f"{rec['orientation_error_deg']:.2f}°"),
            ("first block moved", f"{1e3 * rec['first_block_displacement_m']:.2f} mm"),
            ("cost", f"{rec['cost']:.3f}"),
        ]
    if kind is None:
        return [
            (k, f"{v:.4g}" if isinstance(v, float) else str(v))
            for k, v in rec.items()
            if not isinstance(v, dict | list)
        ]
    if kind == "artmap":
        return [
            (
                "step",
                f"insertion {rec['insertion']} of the {rec.get('sequence', '')} sequence: {rec['product']}",
            ),
            ("true depth", f"{rec['true_depth_mm']:.2f} mm (tilt {rec['tilt_deg']:.2f}°)"),
            ("agent claimed", "in" if rec["claimed"] else "not in"),
            (
                "motions",
                f"{rec['motions']} ({rec['alignment_motions']} alignment, {rec['recoveries']} recoveries)",
            ),
            ("peak force", f"{rec['peak_force_n']:.1f} N"),
            ("the agent says", str(rec.get("reason") or "-")),
        ]
    if kind == "cycle":
        model = rec.get("model_id")
        return [
            (
                "step",
                f"cycle {rec['index']}: {rec['decision']}" + ("" if model is None else f" (model {model})"),
            ),
            ("cell claimed", {"ok": "in", "not_inserted": "not in"}.get(rec["outcome"], rec["outcome"])),
            ("seat error", f"{rec['seat_error_m'] * 1e3:.3f} mm (tolerance {PLACE_TOL_XY_M * 1e3:.1f} mm)"),
            ("in-hand offset along the fingers", _mm(rec["inhand_offset"][1])),
            ("first look's error x, y", f"{_mm(rec['p_hat_error'][0])}, {_mm(rec['p_hat_error'][1])}"),
        ]
    if kind == "insertion":
        return [
            ("step", "insertion"),
            ("error x, y", f"{rec['error_xy_m'] * 1e3:.3f} mm (tolerance {PLACE_TOL_XY_M * 1e3:.1f} mm)"),
            ("error z", f"{rec['error_z_m'] * 1e3:.3f} mm (tolerance {PLACE_TOL_Z_M * 1e3:.1f} mm)"),
            ("strategy claimed", "in" if rec["claimed"] else "not in"),
            ("force limit hit", "yes" if rec["aborted"] else "no"),
            ("peak force", f"{rec['max_force_n']:.1f} N"),
            ("error", str(rec.get("error") or "-")),
        ]
    steps = rec["steps"]
    bad = next((s for s in steps if not s["place_success"]), steps[-1] if steps else None)
    if bad is None:
        return [("step", "none ran"), ("error", str(rec.get("error") or "-"))]
    k = steps.index(bad) + 1
    base = bad["joint"] == "base"
    tol_xy = BASE_AREA_TOL_M if base else PLACE_TOL_XY_M
    facts = [
        (
            "step",
            f"{k} of the plan: {bad['part']} ({bad['joint']}"
            + (f" into {bad['mates_with']})" if bad["mates_with"] else ")"),
        ),
        ("grasp", _claim(bad["grasp_claimed"], bad["grasp_success"])),
        ("place", _claim(bad["place_claimed"], bad["place_success"])),
        ("error x, y", f"{bad['error_xy_m'] * 1e3:.2f} mm (tolerance {tol_xy * 1e3:.1f} mm)"),
        (
            "error z",
            "-" if base else f"{bad['error_z_m'] * 1e3:.2f} mm (tolerance {PLACE_TOL_Z_M * 1e3:.1f} mm)",
        ),
        ("tilt", f"{bad['tilt_deg']:.1f}° (tolerance {PLACE_TOL_TILT_DEG:.0f}°)"),
    ]
    if bad.get("reason"):
        facts.append(("the skill says", str(bad["reason"])))
    if rec.get("error"):
        facts.append(("error", str(rec["error"])))
    return facts


def _joining_facts(rec: dict[str, Any]) -> list[tuple[str, str]]:
    from jigless.envs.block_join import BlockJoinConfig

    tol = BlockJoinConfig()
    return [
        ("step", f"joining {rec.get('trial', '?')} by {rec.get('controller', '?')}"),
        ("position error", f"{1e3 * rec['position_error_m']:.2f} mm"),
        (
            "lateral error",
            f"{1e3 * rec['lateral_error_m']:.2f} mm (tolerance {1e3 * tol.lateral_tol_m:.1f} mm)",
        ),
        (
            "height error",
            f"{1e3 * rec['height_error_m']:.2f} mm (seated within {1e3 * tol.seat_tol_m:.1f} mm)",
        ),
        ("jammed", "yes" if rec.get("jammed") else "no"),
        ("time", f"{rec.get('time_s', float('nan')):.1f} s"),
    ]


def _mm(v: float | None) -> str:
    return "-" if v is None or not math.isfinite(v) else f"{1e3 * v:.3f} mm"


def _claim(claimed: bool, ok: bool) -> str:
    return f"claimed {'yes' if claimed else 'no'}, evaluated {'ok' if ok else 'failed'}"


def replays_section(page: Page, filmed: list[Filmed]) -> None:
    """The films: one success and the first failures, each with whether its re-run matched the record."""
    page.section("replays", "Replays")
    page.text(
        "Each film re-runs the trial from its configuration and seed (trials are pure functions). A trial of "
        "the robot cell: the overview camera with the wrist camera inset, the step, phase and simulated time "
        "in the caption, played at twice the simulated speed; a block episode: a camera on the blocks with "
        "the fingers' tactile images inset, one frame per control step."
    )
    for f in filmed:
        bad = failed(f.replay.kind, f.replay.record)
        verdict = "failed" if bad else "succeeded"
        match = (
            "the re-run matches the record"
            if f.replay.matches
            else f"the re-run differs from the record by {f.replay.max_error_diff_m:.2e} m"
        )
        page.video(f.video, f"{f.name}: {verdict}; {match}", f"replay-{f.index}", f.final_png)
        if f.force_png is not None and not bad:
            page.section(f"forces-{f.index}", f"Forces of {f.name}", level=3)
            page.image(f.force_png, f"contact wrench of {f.name}")


def gallery_section(page: Page, records: list[dict[str, Any]], kinds: Kinds, filmed: list[Filmed]) -> None:
    """Every failed trial: a card with its facts and, where filmed, its final state, replay and wrench."""
    bad = [(n, r, k) for n, (r, k) in enumerate(zip(records, kinds, strict=True)) if failed(k, r)]
    page.section("failures", f"Failure gallery ({len(bad)} failed of {len(records)})")
    if not bad:
        page.text("No trial failed.")
        return
    by_line = {f.replay.line: f for f in filmed}
    named = by_index(records)
    for n, rec, kind in bad:
        idx = rec["index"] if named else n  # (what `jigless replay --trial` calls it)
        f = by_line.get(n)
        rows = "".join(f"<tr><th>{esc(k)}</th><td>{esc(v)}</td></tr>" for k, v in failure_facts(kind, rec))
        tags = " · ".join(str(rec[k]) for k in TAGS if k in rec)
        title = f"trial {idx}" if named else f"line {n} of trials.jsonl" + (f" ({tags})" if tags else "")
        body = [f"<div class='card' id='failure-{esc(idx)}'><h3 class='bad'>{esc(title)}</h3>"]
        body.append(f"<table>{rows}</table>")
        if f is None and kind is None:
            body.append("<p>Not replayable: this trial's configuration is not recorded.</p>")
        elif f is None:
            body.append(
                "<p>Not filmed (the report films the first few failures; "
                f"<code>jigless replay RUN_DIR --trial {esc(idx)}</code> films this one).</p>"
            )
        else:
            body.append(f"<p><a href='#replay-{f.index}'>its replay</a></p><div class='row'>")
            body.append(image_tag(f.final_png, f"final state of trial {idx}", 520))
            if f.force_png is not None:
                body.append(image_tag(f.force_png, f"contact wrench of trial {idx}", 520))
            body.append("</div>")
        body.append("</div>")
        page.raw("".join(body))
