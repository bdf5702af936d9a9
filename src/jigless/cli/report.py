"""Run-directory commands: ``report`` (report.html of any run; ``report figures``: docs/results.md) and
``replay`` (a trial re-run and filmed)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from jigless.cli.app import app, lazy_bar, out
from jigless.errors import ConfigError


def write_report_with_bar(run_dir: Path, films: bool = True, failures: int | None = None) -> Path:
    """``write_report`` with a progress bar over the trials it films."""
    from jigless.report.html import MAX_FILMED_FAILURES, films_planned, write_report

    n_fail = MAX_FILMED_FAILURES if failures is None else failures
    total = films_planned(run_dir, n_fail) if films else 0
    with lazy_bar("filming replays", "{task.fields[what]}") as update:
        done = [0]
        if total:
            update(total, 0, what="")

        def tick(what: str) -> None:
            done[0] += 1
            update(max(total, done[0]), done[0], what=what)

        return write_report(run_dir, max_failures=n_fail, film_trials=films, tick=tick)


@app.command()
def report(
    paths: Annotated[list[Path], typer.Argument(help="RUN_DIR, or: figures RUN_DIR...")],
    out_file: Annotated[Path, typer.Option("--out", help="With figures: the Markdown file to write.")] = Path(
        "docs/results.md"
    ),
    readme: Annotated[
        Path | None, typer.Option(help="With figures: also replace this file's generated figure table.")
    ] = None,
    replays: Annotated[
        bool, typer.Option(help="Film trials (re-runs them: the first success and the first failures).")
    ] = True,
    failures: Annotated[int, typer.Option(min=0, help="At most this many failed trials are filmed.")] = 3,
) -> None:
    """(Re)write RUN_DIR/report.html — an assemble run, a bench's or a training run's directory (an
    interrupted assemble run gets its summary.json from the trials it finished); or `report figures
    RUN_DIR...`: assemble docs/results.md from benches' run directories."""
    if paths[0] == Path("figures") and not (paths[0] / "trials.jsonl").exists():
        from jigless.report.figures import figures_md, readme_block, replace_block

        dirs = paths[1:]
        if not dirs:
            raise ConfigError("report figures needs at least one bench run directory")
        argv = ["report", "figures", *map(str, dirs), "--out", str(out_file)]
        if readme is not None:
            argv += ["--readme", str(readme)]
        text = figures_md(dirs, argv, out_file.parent)
        block = replace_block(readme.read_text(), readme_block(dirs), str(readme)) if readme else None
        out_file.parent.mkdir(parents=True, exist_ok=True)
        out_file.write_text(text)
        out.print(f"wrote {out_file} from {len(dirs)} run directories")
        if readme is not None and block is not None:
            readme.write_text(block)
            out.print(f"replaced the figure table of {readme}")
        return
    if len(paths) != 1:
        raise ConfigError("report takes one run directory (or: report figures RUN_DIR...)")
    from jigless.runs.campaign import summary_from_run_dir, write_json

    run_dir = paths[0]
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: no such run directory")
    interrupted = not (run_dir / "summary.json").exists()
    assemble_run = (run_dir / "config.json").exists() and not (run_dir / "replays.json").exists()
    if interrupted and assemble_run and (run_dir / "trials.jsonl").exists():
        write_json(run_dir / "summary.json", summary_from_run_dir(run_dir))
        out.print(f"summarised the {run_dir.name} trials that finished")
    out.print(f"wrote {write_report_with_bar(run_dir, replays, failures)}")


@app.command()
def replay(
    run_dir: Annotated[Path, typer.Argument(help="A run directory with trials.jsonl.")],
    trial: Annotated[
        int,
        typer.Option(
            min=0,
            help="The trial: its index in an assemble run; in a bench run of several configurations, its "
            "line in trials.jsonl (0-based).",
        ),
    ] = 0,
    out_file: Annotated[
        Path | None,
        typer.Option("--out", help="The film: .mp4 or .gif (default RUN_DIR/replays/trial-K.mp4)."),
    ] = None,
    fps: Annotated[float, typer.Option(min=0.5, max=60.0, help="Frames per simulated second.")] = 8.0,
    speed: Annotated[
        float, typer.Option(min=0.1, max=20.0, help="Playback speed over simulated time.")
    ] = 2.0,
) -> None:
    """Re-run one trial of RUN_DIR from its configuration and seed and film it (the overview camera, the
    wrist camera inset, the step and phase on each frame); checks that the re-run ends as recorded."""
    from jigless.runs.replay import KINDS, config_of, select, trial_records
    from jigless.runs.replay import replay as run_replay

    target = out_file or run_dir / "replays" / f"trial-{trial}.mp4"
    if target.suffix.lower() not in (".mp4", ".gif"):
        raise ConfigError(f"{target}: a replay is written as .mp4 or .gif")
    _line, record = select(trial_records(run_dir), trial)  # a bad trial number: one line, before any work
    length = float(record.get("cycle_time_s") or record.get("time_s") or 0.0) or None
    if (note := KINDS[config_of(run_dir, record)[0]].before(record)) is not None:
        out.print(note)
    with lazy_bar("replaying (simulated s)") as update:
        r = run_replay(run_dir, trial, target, fps, speed, progress=lambda t: update(length, int(t)))
    idx = r.record.get("index", r.line)
    out.print(f"wrote {target}: trial {idx}, {r.frames} frames")
    if r.matches:
        out.print(f"the re-run matches the record (evaluated errors within {r.max_error_diff_m:.1e} m)")
    else:
        out.print(
            f"[bold red]the re-run differs from the record[/] (largest error difference "
            f"{r.max_error_diff_m:.2e} m): the machine, the code or the weights differ from the run's"
        )
        raise typer.Exit(2)
