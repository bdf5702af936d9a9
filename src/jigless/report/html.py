"""The run report: ``report.html`` for any run directory the project writes — an ``assemble`` run, a
bench's run directory or a training run — from what the directory holds, with replays filmed by
re-running trials (:mod:`jigless.report.gallery`).

Sections (each where the run has what it needs): the results, the replays, where the time went (a Gantt
strip per trial, the mean time per phase and step), the forces of a filmed success, the failure gallery,
the run's own plots; for a training run its learning curves, checkpoints and a replay of the policy.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from jigless.errors import ConfigError
from jigless.report.gallery import Filmed, choose, film, gallery_section, kinds_of, replays_section
from jigless.report.page import Page, esc
from jigless.report.phases import gantt, has_phases, mean_by_phase, step_bars
from jigless.report.run_plots import plots
from jigless.runs.replay import trial_records

MAX_FILMED_FAILURES = 3
"""A report films the first success and at most this many failures (each costs a re-run)."""

Tick = Callable[[str], None]


def run_kind(run_dir: Path) -> str:
    """``assemble``, ``bench`` or ``training``: what ``run_dir`` is, from the files it holds."""
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: no such run directory")
    summary = run_dir / "summary.json"
    if (
        (run_dir / "config.json").exists()
        and summary.exists()
        and "grasp_rate" in json.loads(summary.read_text())
    ):
        return "assemble"
    if (run_dir / "results.md").exists():
        return "bench"
    from jigless.report.training import is_training_run

    if is_training_run(run_dir):
        return "training"
    raise ConfigError(
        f"{run_dir}: not a run directory (no summary.json with config.json, no results.md, no training logs)"
    )


def films_planned(run_dir: Path, max_failures: int = MAX_FILMED_FAILURES) -> int:
    """How many trials :func:`write_report` will film (for a progress bar)."""
    if run_kind(run_dir) == "training" or not (run_dir / "trials.jsonl").exists():
        return 0
    records = trial_records(run_dir)
    return len(choose(records, kinds_of(run_dir, records), max_failures))


def write_report(
    run_dir: Path,
    image_png: bytes | None = None,
    max_failures: int = MAX_FILMED_FAILURES,
    film_trials: bool = True,
    tick: Tick | None = None,
) -> Path:
    """Write ``run_dir/report.html``; ``film_trials=False`` skips the replays (no re-runs). ``tick`` is
    told each filmed trial."""
    kind = run_kind(run_dir)
    if kind == "training":
        from jigless.report.training import training_page

        return training_page(run_dir, film_trials, tick).write(run_dir / "report.html")
    page = Page(f"jigless run: {run_dir.name}")
    records = trial_records(run_dir) if (run_dir / "trials.jsonl").exists() else []
    if kind == "assemble":
        _assemble_results(page, run_dir, records)
    else:
        page.section("results", "Results")
        page.raw(f"<pre>{esc((run_dir / 'results.md').read_text())}</pre>")
    kinds = kinds_of(run_dir, records)
    filmed: list[Filmed] = []
    if any(k is not None for k in kinds) and film_trials:
        filmed = film(run_dir, records, choose(records, kinds, max_failures), tick)
        replays_section(page, filmed)
    _time_section(page, [r for r in records if isinstance(r.get("steps"), list)])  # (assembly trials)
    if records:
        gallery_section(page, records, kinds, filmed)
    if kind == "assemble":
        _assemble_plots(page, run_dir, records, image_png)
    else:
        _dir_images(page, run_dir)
    return page.write(run_dir / "report.html")


def _assemble_results(page: Page, run_dir: Path, records: list[dict[str, Any]]) -> None:
    summary = json.loads((run_dir / "summary.json").read_text())
    config = json.loads((run_dir / "config.json").read_text())
    page.text(
        f"product: {config.get('product_path')}, trials: {summary['trials']}, seed: {config.get('seed')}, "
        f"skills: {config.get('skills')}"
    )
    page.section("results", "Results (seed 000 Table II layout)")
    rows: list[list[object]] = [
        [f"Grasping — {k}", f"{100 * v:.0f} %"] for k, v in summary["grasp_rate"].items()
    ]
    rows += [
        [f"Placing & inserting — {k}", f"{100 * v:.0f} %"] for k, v in summary["place_insert_rate"].items()
    ]
    rows.append(["Completion", f"{100 * summary['completion_rate']:.0f} %"])
    mct = summary.get("mean_cycle_time_s")
    rows.append(["Mean cycle time (simulated)", f"{mct:.1f} s" if mct else "no trial completed"])
    page.table(["measure", "value"], rows)


def _time_section(page: Page, trials: list[dict[str, Any]]) -> None:
    if not has_phases(trials):
        return
    page.section("time", "Where the time went")
    page.figure(gantt(trials), "phases of each trial")
    means = mean_by_phase(trials)
    total = sum(means.values())
    page.table(
        ["phase", "mean per trial [s]", "share"],
        [[p, f"{v:.2f}", f"{100 * v / total:.0f} %"] for p, v in means.items()]
        + [["all", f"{total:.2f}", ""]],
    )
    page.figure(step_bars(trials), "time per step by phase")


def _assemble_plots(
    page: Page, run_dir: Path, records: list[dict[str, Any]], image_png: bytes | None
) -> None:
    summary = json.loads((run_dir / "summary.json").read_text())
    for title, png in plots(records, summary):
        page.section(title.lower().replace(" ", "-"), title)
        page.image(png, title)
    img = image_png if image_png is not None else _read(run_dir / "assembled.png")
    if img:
        page.section("assembled", "The product as CAD assembles it")
        page.image(img, "the product assembled at the assembly area", width=640)


def _dir_images(page: Page, run_dir: Path) -> None:
    pngs = sorted(run_dir.glob("*.png"))
    if pngs:
        page.section("figures", "Figures")
        for p in pngs:
            page.section(f"fig-{p.stem}", p.name, level=3)
            page.image(p.read_bytes(), p.stem)


def _read(p: Path) -> bytes | None:
    return p.read_bytes() if p.exists() else None
