"""`jigless bench seed004`: the robotic agent of seed 004 — CA-Recognition and CA-Assembly on Fuzzy ARTMAP.

1. **The PKB** (Figures 9–10): the robot forms its primitive knowledge base in the simulation
   (:func:`jigless.training.artmap_pkb.form_pkb`: free space, a press, pushes in 8 directions, tilts on the
   round peg; twists of the square peg in its square hole) — 16 pairs, one ART_a category each.
2. **Table 1, in order**, learning on, the EKB carried from each insertion to the next: circular chamfered
   insertions 1–9 at offset (1.2, 0.8, 0) mm and 10–14 at (2.5, 2.5, 0); square chamfered 15–17 at (2.5, 2.5,
   0); radiused-square 18 at (−1.0, −1.0, 0) and 19 at (−1.5, −1.0, 0). Columns: new patterns, alignment
   motions, total motions, simulated time, learned pattern names. Then the same sequence on the chamferless
   holes with a fresh agent from the same PKB. Each start offset gets a jitter of the KR15's repeatability
   (±0.1 mm per axis), drawn from the seed; the block is clamped at the assembly zone.
3. **CA-Recognition**: ``--views`` random views of the three pegs under the ceiling camera
   (:func:`jigless.bench.recognition_views.recognition_trials`): accuracy per class, pose errors, times;
   then ``--picks`` picks whose grasp the recognised pose drives
   (:func:`jigless.bench.recognition_picks.recognition_picks`).

Writes ``pkb.json``, ``ekb_chamfered.json`` / ``ekb_chamferless.json`` (the agent after each sequence; a later
run can load them, §6.2.1), ``trials.jsonl`` (one row per insertion, as it finishes, each replayable:
``agents/`` holds the agent as it was before each one; :mod:`jigless.runs.artmap_insertion`),
``traces/`` (each insertion's motions and readings), ``recognition.json``,
Figure 10 (the PKB), Figure 15 (forces, moments and motions of insertion 14), Figure 16 (the learned
patterns), ``summary.json`` and ``results.md``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from jigless.bench.base import Bench, Progress, option, out_option, pct
from jigless.bench.recognition_picks import recognition_picks
from jigless.bench.recognition_views import recognition_trials
from jigless.bench.seeds import held_out
from jigless.errors import UnknownNameError
from jigless.runs.artmap_insertion import artmap_config, insert_once
from jigless.runs.campaign import append_jsonl, write_json
from jigless.runs.replay import register
from jigless.samples import sample_path
from jigless.skills.insertion.artmap import ArtmapParams, CAAssembly
from jigless.training.artmap_pkb import form_pkb

TABLE1: tuple[tuple[int, str, tuple[float, float]], ...] = (
    *((n, "circle", (1.2, 0.8)) for n in range(1, 10)),
    *((n, "circle", (2.5, 2.5)) for n in range(10, 15)),
    *((n, "square", (2.5, 2.5)) for n in range(15, 18)),
    (18, "rsquare", (-1.0, -1.0)),
    (19, "rsquare", (-1.5, -1.0)),
)
"""Seed 004 Table 1: (insertion, peg, start offset (δx, δy) [mm]); δRz = 0 throughout."""

DEV_SEQUENCE: tuple[tuple[int, str, tuple[float, float]], ...] = (
    *((n, "circle", (0.9, -1.1)) for n in range(1, 10)),
    *((n, "circle", (-2.2, 2.0)) for n in range(10, 15)),
    *((n, "square", (2.0, -2.4)) for n in range(15, 18)),
    (18, "rsquare", (1.2, -0.8)),
    (19, "rsquare", (-0.6, -1.6)),
)
"""The development sequence: Table 1's structure at other offsets, the only one looked at while the agent's
settings were chosen (``--sequence dev``); the bench reports on :data:`TABLE1`."""

SEQUENCES = {"table1": TABLE1, "dev": DEV_SEQUENCE}

PAPER = {
    "alignment_motions_circular_1p2": [15, 12, 12, 12, 12, 22, 17, 17, 17],
    "alignment_motions_circular_2p5": [26, 25, 25, 25, 25],
    "alignment_motions_square": [82, 73, 255],
    "alignment_motions_rsquare": [259, 148],
    "new_patterns_total": 9,
}
"""What Table 1 reports."""


@dataclass(frozen=True)
class Seed004Options:
    seed: int = option(held_out("seed004"), "Seed of the start jitters and the recognition views.")
    views: int = option(300, "Random views for CA-Recognition.", minimum=1)
    picks: int = option(30, "Picks driven by the recognised pose (0: none).", minimum=0)
    chamferless: bool = option(True, "Also run the sequence on the chamferless holes.")
    jitter_mm: float = option(0.1, "Start-offset jitter per axis [mm] (the KR15's repeatability).", minimum=0)
    max_motions: int = option(1500, "An insertion that needs more motions fails.", minimum=10)
    alpha: float = option(
        ArtmapParams.alpha, "Fuzzy ARTMAP choice parameter α (not in the paper).", minimum=0
    )
    rho_a: float = option(
        ArtmapParams.rho_a, "Fuzzy ARTMAP base vigilance of ART_a (the paper: 0.2).", minimum=0
    )
    sequence: str = option("table1", "Insertion sequence: table1 (the paper's), or dev (development only).")
    out: Path = out_option("seed004")

    def __post_init__(self) -> None:
        _sequence(self.sequence)  # an unknown name is one error line, before any work or progress bar


def _sequence(name: str) -> tuple[tuple[int, str, tuple[float, float]], ...]:
    if name not in SEQUENCES:
        raise UnknownNameError("insertion sequence", name, list(SEQUENCES))
    return SEQUENCES[name]


def _product(shape: str, chamfered: bool) -> str:
    return f"peg004-{shape}" + ("" if chamfered else "-sharp")


def seed004_bench(o: Seed004Options, progress: Progress | None = None) -> dict[str, Any]:
    """Run the protocol into ``o.out``; returns (and writes as ``summary.json``) its figures."""
    from jigless.bench import seed004_plots as plots

    tick = progress or (lambda _what: None)
    out = o.out
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(o.seed)
    params = replace(ArtmapParams(), max_motions=o.max_motions, alpha=o.alpha, rho_a=o.rho_a)
    pkb = form_pkb(str(sample_path("peg004-circle")), str(sample_path("peg004-square")), params)
    fresh = CAAssembly.from_pkb(pkb, params)
    fresh.save(out / "pkb.json")
    plots.plot_pkb(pkb, out / "fig10_pkb.png")
    tick("pkb")
    traces = out / "traces"
    traces.mkdir(exist_ok=True)
    record = out / "trials.jsonl"
    record.unlink(missing_ok=True)
    before = out / "agents"  # each agent as it was before an insertion: what a replay starts from
    before.mkdir(exist_ok=True)
    sequences: dict[str, list[dict[str, Any]]] = {}
    agents: dict[str, CAAssembly] = {}
    for chamfered in (True, False) if o.chamferless else (True,):
        kind = "chamfered" if chamfered else "chamferless"
        agent = CAAssembly.from_pkb(pkb, params)
        rows = []
        for n, shape, (dx, dy) in _sequence(o.sequence):
            jx, jy = rng.uniform(-o.jitter_mm, o.jitter_mm, 2)
            offset = (float(dx + jx), float(dy + jy))
            snap = agent.save(before / f"{kind}_{n:02d}.json")
            key = register(out, "artmap", artmap_config(_product(shape, chamfered), offset, n, snap.name))
            row, log = insert_once(agent, _product(shape, chamfered), offset, n)
            row["sequence"] = kind
            row["replay"] = key
            rows.append(row)
            append_jsonl(record, row)
            write_json(traces / f"{kind}_{n:02d}.json", [asdict(s) for s in log.steps])
            agent.save(out / f"ekb_{kind}.json")
            if n == 14:
                plots.plot_insertion(log, out / f"fig15_insertion14_{kind}.png", f"insertion 14 ({kind})")
            tick(f"{kind} {n}")
        sequences[kind] = rows
        agents[kind] = agent
        plots.plot_learned(agent.ekb, out / f"fig16_learned_{kind}.png", kind)
    rec = recognition_trials(o.views, o.seed)
    write_json(out / "recognition.json", rec)
    tick("recognition")
    picks = recognition_picks(o.picks, o.seed, varied_views=True) if o.picks else None
    if picks is not None:
        write_json(out / "recognition_picks.json", picks)
        rec = {
            **rec,
            "picks": {k: picks[k] for k in ("success_rate", "in_hand_offset_mm", "in_hand_yaw_error_deg")},
        }
    tick("picks")
    summary = _summary(o, sequences, agents, rec, len(pkb), fresh.net.n_categories)
    write_json(out / "summary.json", summary)
    return summary


def _mean(rows: list[dict[str, Any]], lo: int, hi: int, key: str = "alignment_motions") -> float:
    return float(np.mean([r[key] for r in rows if lo <= r["insertion"] <= hi]))


def _summary(
    o: Seed004Options,
    seqs: dict[str, list[dict[str, Any]]],
    agents: dict[str, CAAssembly],
    rec: dict[str, Any],
    pkb_pairs: int,
    pkb_categories: int,
) -> dict[str, Any]:
    ch = seqs["chamfered"]
    s: dict[str, Any] = {
        "seed": o.seed,
        "pkb_pairs": pkb_pairs,
        "pkb_categories": pkb_categories,
        "success_rate": float(np.mean([r["success"] for r in ch])),
        "alignment_motions_circular_1p2": _mean(ch, 1, 9),
        "alignment_motions_circular_2p5": _mean(ch, 10, 14),
        "alignment_motions_square": _mean(ch, 15, 17),
        "alignment_motions_rsquare": _mean(ch, 18, 19),
        "total_motions_mean": float(np.mean([r["motions"] for r in ch])),
        "new_patterns_total": int(sum(r["new_patterns"] for r in ch)),
        "ekb_patterns": len(agents["chamfered"].ekb),
        "recoveries_total": int(sum(r["recoveries"] for r in ch)),
        "recognition_accuracy": rec["accuracy"],
        "recognition_per_class": {k: v["accuracy"] for k, v in rec["per_class"].items()},
        "recognition_ms": rec["ms"]["recall"]["mean"],
        "recognition_cfd_ms": rec["ms"]["cfd"]["mean"],
        "recognition_position_error_mm_p95": rec["position_error_mm"]["all"].get("p95"),
        "recognition_pick_success": rec.get("picks", {}).get("success_rate"),
        "recognition_pick_offset_mm_max": rec.get("picks", {}).get("in_hand_offset_mm", {}).get("max"),
        "paper": PAPER,
        "options": {k: str(v) for k, v in asdict(o).items()},
    }
    if "chamferless" in seqs:
        cl = seqs["chamferless"]
        s["chamferless_success_rate"] = float(np.mean([r["success"] for r in cl]))
        s["chamferless_alignment_motions_circular_2p5"] = _mean(cl, 10, 14)
        s["chamferless_new_patterns_total"] = int(sum(r["new_patterns"] for r in cl))
    return s


def tables(summary: dict[str, Any], o: Seed004Options) -> list[Any]:
    from rich.table import Table

    out: list[Any] = []
    rows = [
        r
        for line in (Path(o.out) / "trials.jsonl").read_text().splitlines()
        if line.strip()
        for r in [json.loads(line)]
    ]
    for kind in ("chamfered", "chamferless"):
        mine = [r for r in rows if r.get("sequence") == kind]
        if not mine:
            continue
        t = Table(title=f"Table 1 — {kind} holes (seed {summary['seed']})")
        for col in (
            "insertion",
            "peg",
            "offset (mm)",
            "ok",
            "new patterns",
            "alignment",
            "total",
            "sim time (s)",
            "learned",
        ):
            t.add_column(col)
        for r in mine:
            t.add_row(
                str(r["insertion"]),
                r["product"].removeprefix("peg004-"),
                f"({r['offset_mm'][0]:.2f}, {r['offset_mm'][1]:.2f})",
                "yes" if r["success"] else "NO",
                str(r["new_patterns"]),
                str(r["alignment_motions"]),
                str(r["motions"]),
                f"{r['time_s']:.1f}",
                " ".join(r["learned"]) or "-",
            )
        out.append(t)
    m = Table(title="Seed 004: measured against the paper")
    m.add_column("measure")
    m.add_column("here", justify="right")
    m.add_column("paper", justify="right")
    p = summary["paper"]
    m.add_row("success (chamfered, 19)", pct(summary["success_rate"]), "100 %")
    if "chamferless_success_rate" in summary:
        m.add_row("success (chamferless, 19)", pct(summary["chamferless_success_rate"]), "-")
    for key, label in (
        ("alignment_motions_circular_1p2", "alignment motions, circular (1.2, 0.8), mean 1–9"),
        ("alignment_motions_circular_2p5", "alignment motions, circular (2.5, 2.5), mean 10–14"),
        ("alignment_motions_square", "alignment motions, square, mean 15–17"),
        ("alignment_motions_rsquare", "alignment motions, radiused square, mean 18–19"),
    ):
        m.add_row(label, f"{summary[key]:.1f}", f"{np.mean(p[key]):.1f}")
    m.add_row(
        "new patterns (EKB), chamfered sequence",
        str(summary["new_patterns_total"]),
        str(p["new_patterns_total"]),
    )
    m.add_row("PKB categories", str(summary["pkb_categories"]), "16")
    m.add_row("recognition accuracy", pct(summary["recognition_accuracy"]), "3 shapes recognised")
    m.add_row("recognition: one ARTMAP recall (ms)", f"{summary['recognition_ms']:.3f}", "< 2")
    if summary.get("recognition_pick_success") is not None:
        m.add_row(
            "picks driven by the recognised pose (lifted, centred, on the flats)",
            pct(summary["recognition_pick_success"]),
            "-",
        )
    out.append(m)
    return out


def headline(summary: dict[str, Any], _o: Seed004Options) -> str:
    s = (
        f"success {pct(summary['success_rate'])} of 19 chamfered; alignment motions circular (2.5, 2.5) "
        f"{summary['alignment_motions_circular_2p5']:.1f} (paper 25.2), "
        f"square {summary['alignment_motions_square']:.0f} "
        f"(paper 137), radiused square {summary['alignment_motions_rsquare']:.0f} (paper 204)"
    )
    if "chamferless_success_rate" in summary:
        s += f"; chamferless {pct(summary['chamferless_success_rate'])}"
    return (
        s
        + f"; recognition {pct(summary['recognition_accuracy'])}, {summary['recognition_ms']:.3f} ms a recall"
    )


BENCH = Bench(
    name="seed004",
    help="Seed 004: the PKB formed in simulation, Table 1 with Fuzzy ARTMAP insertions, CA-Recognition.",
    options=Seed004Options,
    run=seed004_bench,
    tables=tables,
    total=lambda o: 3 + len(TABLE1) * (2 if o.chamferless else 1),
    headline=headline,
)
