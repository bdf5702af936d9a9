"""The `jigless` command line. Humans get tables and progress bars; machines get files and --json."""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, NoReturn

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from jigless.errors import JiglessError

# MuJoCo picks its OpenGL backend when it is first imported: headless EGL unless the user chose another
os.environ.setdefault("MUJOCO_GL", "egl")

app = typer.Typer(
    add_completion=False, no_args_is_help=True, help="Learning-based robotic assembly from STEP files."
)
samples_app = typer.Typer(no_args_is_help=True, help="Bundled sample products.")
bench_app = typer.Typer(no_args_is_help=True, help="Benchmarks that produce the project's figures.")
train_app = typer.Typer(no_args_is_help=True, help="Train the learned modules.")
app.add_typer(train_app, name="train")
app.add_typer(samples_app, name="samples")
app.add_typer(bench_app, name="bench")
out = Console()
err = Console(stderr=True)
_STATE = {"debug": False}


@app.callback()
def _main(
    debug: Annotated[bool, typer.Option("--debug", help="Show tracebacks and debug logs.")] = False,
) -> None:
    _STATE["debug"] = debug
    logging.basicConfig(
        level=logging.DEBUG if debug else logging.WARNING, format="%(levelname)s %(name)s: %(message)s"
    )


def _product_path(file: Path | None) -> str:
    from jigless.samples import DEFAULT_SAMPLE, sample_path

    if file is None:
        return str(sample_path(DEFAULT_SAMPLE))
    return str(file)


@app.command()
def analyze(
    file: Path, as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False
) -> None:
    """Parts, joints and the assembly sequence of a STEP file."""
    from jigless.cad import read_step, try_analyze

    product = read_step(file)
    plan, reason = try_analyze(product)
    if as_json:
        obj: dict[str, Any] = {
            "schema": 1,
            "units": "m",
            "parts": [
                {
                    "name": p.name,
                    "bbox_min": list(p.bbox_min),
                    "bbox_max": list(p.bbox_max),
                    "volume": p.volume,
                    "mass": p.mass,
                    "center_of_mass": list(p.center_of_mass),
                    "material": p.material.name,
                }
                for p in product.parts
            ],
            "plan": None
            if plan is None
            else {
                "steps": [
                    {
                        "part": s.part,
                        "joint": str(s.joint.type),
                        "mates_with": s.joint.receiving,
                        "clearance": s.joint.clearance,
                        "depth": s.joint.depth,
                        "required_force": s.joint.required_force,
                    }
                    for s in plan.steps
                ]
            },
            "plan_error": reason,
        }
        sys.stdout.write(json.dumps(obj, indent=2) + "\n")
        return
    t = Table(
        title=f"{product.name}: {len(product.parts)} parts (file units {product.file_units}, shown in mm)"
    )
    for c in ("part", "size x×y×z", "bottom z", "volume [cm³]", "mass [g]", "material"):
        t.add_column(c)
    for p in product.parts:
        sz = p.size * 1e3
        t.add_row(
            p.name,
            f"{sz[0]:.2f}×{sz[1]:.2f}×{sz[2]:.2f}",
            f"{p.bbox_min[2] * 1e3:.2f}",
            f"{p.volume * 1e6:.3f}",
            f"{p.mass * 1e3:.1f}",
            p.material.name,
        )
    out.print(t)
    if plan is None:
        out.print(f"[bold red]no assembly plan[/]: {reason}")
        return
    s = Table(title="assembly sequence")
    for c in ("step", "part", "joint", "mates with", "clearance \\[mm]", "depth \\[mm]", "force \\[N]"):
        s.add_column(c)
    for st in plan.steps:
        j = st.joint
        s.add_row(
            str(st.index + 1),
            st.part,
            str(j.type),
            j.receiving or "—",
            f"{j.clearance * 1e3:+.3f}" if j.receiving else "—",
            f"{j.depth * 1e3:.2f}" if j.receiving else "—",
            f"{j.required_force:.1f}" if j.required_force else "—",
        )
    out.print(s)


@app.command()
def assemble(
    file: Annotated[
        Path | None, typer.Argument(help="STEP file; default: the bundled stack4-plastic")
    ] = None,
    trials: Annotated[int, typer.Option(min=1, help="Number of trials.")] = 20,
    seed: Annotated[int, typer.Option(help="Campaign seed.")] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Worker processes.")] = 1,
    out_dir: Annotated[
        Path | None, typer.Option("--out", help="Run directory (default runs/<product>-<time>).")
    ] = None,
    displacement: Annotated[float, typer.Option(help="Largest base displacement [m].")] = 0.05,
    displaced_fraction: Annotated[float, typer.Option(help="Fraction of trials displaced.")] = 0.8,
    skills: Annotated[str, typer.Option(help="Skill set.")] = "baseline",
) -> None:
    """Assemble a product in simulation over many seeded trials; writes a run directory with a report."""
    from jigless.cad.plan import AssemblyPlan
    from jigless.report.html import write_report
    from jigless.runs.campaign import append_jsonl, run_campaign, summarize, write_json
    from jigless.runs.trial import TrialConfig
    from jigless.sim.config import CellConfig, RandomizationConfig
    from jigless.sim.render import render_assembled
    from jigless.skills.registry import skill_set

    path = _product_path(file)
    from jigless.cad import read_step
    from jigless.cad.analyze import analyze as _analyze

    product = read_step(path)
    plan: AssemblyPlan = _analyze(product)  # a PlanError here is a clear one-line error
    skill_set(skills)
    cell = CellConfig(
        randomization=RandomizationConfig(displacement_m=displacement, displaced_fraction=displaced_fraction)
    )
    cfg = TrialConfig(product_path=path, cell=cell, skills=skills)
    run_dir = out_dir or Path("runs") / f"{product.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    run_dir.mkdir(parents=True, exist_ok=True)
    write_json(run_dir / "config.json", {**cfg.to_dict(), "trials": trials, "seed": seed, "workers": workers})
    trials_path = run_dir / "trials.jsonl"
    trials_path.write_text("")
    results = []
    t0 = time.perf_counter()
    with Progress(
        TextColumn("assembling"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[ok]} ok"),
        TimeElapsedColumn(),
        console=err,
    ) as bar:
        task = bar.add_task("trials", total=trials, ok=0)
        for r in run_campaign(cfg, trials, seed, workers):
            results.append(r)
            append_jsonl(trials_path, r.to_dict())
            bar.update(task, advance=1, ok=sum(x.completed for x in results))
    wall = time.perf_counter() - t0
    joints = [(s.part, s.joint.receiving) for s in plan.steps]
    summary = summarize(results, [s.part for s in plan.steps], joints)
    write_json(run_dir / "summary.json", summary)
    write_json(run_dir / "timing.json", {"wall_s": wall, "workers": workers, "trials": trials})
    (run_dir / "assembled.png").write_bytes(render_assembled(product, plan, cell))
    write_report(run_dir)
    _print_summary(summary, product.name)
    out.print(f"wall time {wall:.1f} s for {trials} trials on {workers} worker(s); run directory: {run_dir}")


def _print_summary(summary: dict[str, Any], name: str) -> None:
    t = Table(title=f"{name}: success rate (%) over {summary['trials']} trials")
    t.add_column("")
    t.add_column("")
    t.add_column("success [%]", justify="right")
    first = True
    for k, v in summary["grasp_rate"].items():
        t.add_row("Grasping" if first else "", k, f"{100 * v:.0f}")
        first = False
    first = True
    for k, v in summary["place_insert_rate"].items():
        t.add_row("Placing & Inserting" if first else "", k, f"{100 * v:.0f}")
        first = False
    t.add_row("[bold]Completion[/]", "", f"[bold]{100 * summary['completion_rate']:.0f}[/]")
    out.print(t)
    mct = summary.get("mean_cycle_time_s")
    out.print(f"mean cycle time (simulated): {mct:.1f} s" if mct else "no trial completed")


@app.command()
def report(run_dir: Path) -> None:
    """(Re)write RUN_DIR/report.html; an interrupted run gets its summary.json from the trials it finished."""
    from jigless.errors import ConfigError
    from jigless.report.html import write_report
    from jigless.runs.campaign import summary_from_run_dir, write_json

    for f in ("trials.jsonl", "config.json"):
        if not (run_dir / f).exists():
            raise ConfigError(f"{run_dir}: not a run directory (no {f})")
    if not (run_dir / "summary.json").exists():
        write_json(run_dir / "summary.json", summary_from_run_dir(run_dir))
        out.print(f"summarised the {run_dir.name} trials that finished")
    out.print(f"wrote {write_report(run_dir)}")


@samples_app.command("list")
def samples_list() -> None:
    """List the bundled sample products."""
    from jigless.samples import SAMPLES

    t = Table()
    t.add_column("name")
    t.add_column("description")
    for k, (desc, _) in sorted(SAMPLES.items()):
        t.add_row(k, desc)
    out.print(t)


@samples_app.command("export")
def samples_export(name: str, out_file: Path) -> None:
    """Write sample NAME as a STEP file."""
    from jigless.samples import export_sample

    out.print(f"wrote {export_sample(name, out_file)}")


@train_app.command("stn")
def train_stn_cmd(
    file: Annotated[Path | None, typer.Argument(help="STEP file; default: stack4-plastic")] = None,
    steps: Annotated[int, typer.Option(min=1, help="Optimiser steps.")] = 3000,
    train_size: Annotated[int, typer.Option(min=1)] = 60_000,
    test_size: Annotated[int, typer.Option(min=1)] = 5_000,
    seed: int = 0,
    out_dir: Annotated[Path, typer.Option("--out", help="Training directory.")] = Path("runs/train-stn"),
    resume: Annotated[bool, typer.Option(help="Continue from the checkpoint in --out.")] = True,
) -> None:
    """Train the STN compensation module (seed 000 §III.E) on the product's reference heightmaps."""
    from dataclasses import replace

    from jigless.cad import analyze as _analyze
    from jigless.cad import read_step
    from jigless.learning.stn_train import STNRun
    from jigless.learning.stn_train import train as _train

    product = read_step(_product_path(file))
    plan = _analyze(product)
    base = STNRun()
    run = STNRun(train_size=train_size, test_size=test_size, seed=seed, net=replace(base.net, steps=steps))
    t0 = time.perf_counter()
    with Progress(
        TextColumn("training STN"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("loss {task.fields[loss]}"),
        TimeElapsedColumn(),
        console=err,
    ) as bar:
        task = bar.add_task("steps", total=steps, loss="-")

        def tick(step: int, loss: float) -> None:
            bar.update(task, completed=step + 1, loss=f"{loss:.2e}")

        metrics = _train(product, plan, run, out_dir, resume=resume, progress=tick)
    t = Table(title=f"STN on {product.name}: RMSE on {metrics['test_size']} test images (seed 000 Table I)")
    t.add_column("parameter")
    t.add_column("RMSE", justify="right")
    t.add_row("scaling", f"{metrics['scale']:.4f}")
    t.add_row("Δx \\[px]", f"{metrics['dx_px']:.3f}")
    t.add_row("Δy \\[px]", f"{metrics['dy_px']:.3f}")
    out.print(t)
    out.print(f"{metrics['steps']} steps, {time.perf_counter() - t0:.0f} s; weights in {out_dir / 'stn.pt'}")


def _train_q(
    kind: str, file: Path | None, episodes: int, seed: int, out_dir: Path, resume: bool, **kw: Any
) -> None:
    from dataclasses import replace

    from jigless.cad import analyze as _analyze
    from jigless.cad import read_step
    from jigless.learning.q_train import QTrainRun, train_q

    product = read_step(_product_path(file))
    plan = _analyze(product)
    random_target = bool(kw.pop("random_target", False))
    cad_prior = bool(kw.pop("cad_prior", False))
    run = QTrainRun(kind=kind, episodes=episodes, seed=seed, **kw)
    if kind == "place":
        run = replace(run, place_env=replace(run.place_env, random_target=random_target, cad_prior=cad_prior))
    t0 = time.perf_counter()
    with Progress(
        TextColumn(f"training {kind}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("reward {task.fields[r]}"),
        TimeElapsedColumn(),
        console=err,
    ) as bar:
        task = bar.add_task("episodes", total=episodes, r="-")
        metrics = train_q(
            product, plan, run, out_dir, resume, lambda ep, r: bar.update(task, completed=ep, r=f"{r:.2f}")
        )
    out.print(
        f"{episodes} episodes in {time.perf_counter() - t0:.0f} s; greedy tests: mean reward "
        f"{metrics['eval_mean_reward']:.3f}, success {100 * metrics['eval_success_rate']:.0f} %; "
        f"weights in {out_dir / (kind + '.pt')}"
    )


@train_app.command("grasp")
def train_grasp_cmd(
    file: Annotated[Path | None, typer.Argument(help="STEP file; default: stack4-plastic")] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Training episodes (one grasp each).")] = 500,
    seed: int = 0,
    out_dir: Annotated[Path, typer.Option("--out", help="Training directory.")] = Path("runs/train-grasp"),
    resume: Annotated[bool, typer.Option(help="Continue from the checkpoint in --out.")] = True,
) -> None:
    """Train the heightmap deep-Q grasp model (seed 000 §III.C) on the product's parts."""
    _train_q("grasp", file, episodes, seed, out_dir, resume)


@train_app.command("place")
def train_place_cmd(
    file: Annotated[Path | None, typer.Argument(help="STEP file; default: stack4-plastic")] = None,
    episodes: Annotated[int, typer.Option(min=1, help="Training episodes (one place each).")] = 400,
    seed: int = 0,
    out_dir: Annotated[Path, typer.Option("--out", help="Training directory.")] = Path("runs/train-place"),
    resume: Annotated[bool, typer.Option(help="Continue from the checkpoint in --out.")] = True,
    prior: Annotated[bool, typer.Option(help="Explore and act within the action prior (eq. 3-4).")] = True,
    random_target: Annotated[bool, typer.Option(help="Displace the target by up to 5 cm.")] = False,
    cad_prior: Annotated[bool, typer.Option(help="Act only on the receiving part's CAD top face.")] = False,
) -> None:
    """Train the heightmap deep-Q place model (seed 000 §III.D) with a grasped part over its target."""
    _train_q(
        "place",
        file,
        episodes,
        seed,
        out_dir,
        resume,
        use_prior=prior,
        random_target=random_target,
        cad_prior=cad_prior,
    )


@bench_app.command("sim-speed")
def bench_sim_speed(
    file: Annotated[Path | None, typer.Argument(help="STEP file; default: stack4-plastic")] = None,
    repeats: int = 5,
    as_json: Annotated[bool, typer.Option("--json")] = False,
) -> None:
    """Realtime factor of the cell on one core, and the Cell-control-step over raw-mj_step ratio."""
    from jigless.bench.sim_speed import sim_speed

    _print_measures(sim_speed(_product_path(file), repeats=repeats), "sim-speed", as_json, 3)


@bench_app.command("inference")
def bench_inference(
    repeats: int = 30,
    as_json: Annotated[bool, typer.Option("--json")] = False,
) -> None:
    """Time of one grasp/place decision (16 rotations, 224×224) and one STN estimate on one CPU core."""
    from jigless.bench.inference import inference

    _print_measures(inference(repeats=repeats), "inference, one core, one torch thread (median)", as_json, 2)


def _print_measures(res: dict[str, Any], title: str, as_json: bool, digits: int) -> None:
    """A bench's measures as JSON on stdout or as a table."""
    if as_json:
        sys.stdout.write(json.dumps(res, indent=2) + "\n")
        return
    t = Table(title=title)
    t.add_column("measure")
    t.add_column("value", justify="right")
    for k, v in res.items():
        t.add_row(k, f"{v:.{digits}f}" if isinstance(v, float) else str(v))
    out.print(t)


@bench_app.command("insertion")
def bench_insertion(
    out_dir: Annotated[Path, typer.Option("--out", help="Run directory.")] = Path("runs/bench-insertion"),
    trials: Annotated[int, typer.Option(min=1, help="Trials per strategy and sample.")] = 25,
    seed: int = 1,
    workers: Annotated[int, typer.Option(min=1)] = 2,
    quick: Annotated[bool, typer.Option(help="3 trials per row: the same protocol, for tests.")] = False,
) -> None:
    """All insertion strategies on the same seeded trials, 0.21/0.10 mm clearance, with/without chamfer."""
    from jigless.bench.insertion import format_rows, insertion_bench
    from jigless.samples.peghole import PEGHOLE_VARIANTS
    from jigless.skills.insertion import STRATEGIES

    n = 3 if quick else trials
    total = n * len(PEGHOLE_VARIANTS) * len(STRATEGIES)
    t0 = time.perf_counter()
    with _bar("insertion trials") as bar:
        task = bar.add_task("trials", total=total)
        summary = insertion_bench(out_dir, n, seed, workers, progress=lambda: bar.advance(task))
    for line in format_rows(summary["rows"]):
        out.print(line, highlight=False)
    out.print(f"{total} trials in {time.perf_counter() - t0:.0f} s; results in {out_dir}")


@bench_app.command("seed001")
def bench_seed001(
    out_dir: Annotated[Path, typer.Option("--out", help="Run directory.")] = Path("runs/bench-seed001"),
    trials: Annotated[int, typer.Option(min=1, help="Seeded trials of the jamming strategy.")] = 50,
    assemblies: Annotated[int, typer.Option(min=1, help="Assemblies per grasp in the comparison.")] = 500,
    episodes: Annotated[int, typer.Option(min=1, help="Q-learning episodes of the grasp choice.")] = 120,
    time_threshold: Annotated[float, typer.Option(help="r_AM's assembly-time threshold [s].")] = 7.6,
    sample: str = "peghole-c021",
    seed: int = 1,
    workers: Annotated[int, typer.Option(min=1)] = 2,
    quick: Annotated[bool, typer.Option(help="A reduced run of the same protocol, for tests.")] = False,
) -> None:
    """Seed 001 §5: success, completion time and peak force over 50 trials; learned vs naive grasp."""
    from jigless.bench.seed001 import PAPER, seed001_bench
    from jigless.learning.grasp_q import GraspQRun

    if quick:
        trials, assemblies, episodes = 6, 8, 8
    q_run = GraspQRun(episodes=episodes, time_threshold_s=time_threshold)
    t0 = time.perf_counter()
    with _bar("seed001") as bar:
        task = bar.add_task("trials", total=episodes + trials + 3 * assemblies)
        summary = seed001_bench(
            out_dir, sample, trials, assemblies, q_run, seed, workers, progress=lambda _w: bar.advance(task)
        )
    t = Table(title=f"seed 001 on {sample}: {trials} trials (paper in brackets)")
    t.add_column("measure")
    t.add_column("value", justify="right")
    t.add_column("paper", justify="right")
    t.add_row(
        "success rate", f"{100 * summary['success_rate']:.1f} %", f"{100 * PAPER['success_rate']:.0f} %"
    )
    t.add_row("mean completion time", f"{summary['mean_completion_time_s']:.2f} s", "15.1 s")
    t.add_row("mean max contact force", f"{summary['mean_max_force_n']:.2f} N", "14.8 N")
    h = summary["total_time_h"]
    t.add_row(
        f"total time of {assemblies} assemblies",
        f"learned {h['learned']:.3f} h, torque-min {h['torque_min']:.3f} h, naive {h['naive']:.3f} h",
        "3.38 h vs 4.02 h",
    )
    t.add_row("efficiency gain (learned vs naive)", f"{100 * summary['efficiency_gain']:.1f} %", "15.9 %")
    t.add_row(
        "grasp: learned / torque-min / naive",
        f"{1e3 * summary['grasp_learned_m']:.1f} / {1e3 * summary['grasp_torque_min_m']:.1f} / "
        f"{1e3 * summary['grasp_naive_m']:.1f} mm",
        "",
    )
    out.print(t)
    out.print(f"{time.perf_counter() - t0:.0f} s; results in {out_dir}")


@bench_app.command("seed000")
def bench_seed000(
    out_dir: Annotated[Path, typer.Option("--out", help="Run directory.")] = Path("runs/bench-seed000"),
    trials: Annotated[int, typer.Option(min=1, help="Assembly trials per product and skill set.")] = 50,
    seed: int = 0,
    workers: Annotated[int, typer.Option(min=1)] = 2,
    figure8_episodes: Annotated[
        int, typer.Option(min=0, help="Episodes of each Figure 8 place-training run (0: skip).")
    ] = 250,
    figure8_seeds: Annotated[
        int, typer.Option(min=1, help="Figure 8 place-training runs per setting (seeds SEED, SEED+1, …).")
    ] = 3,
    quick: Annotated[bool, typer.Option(help="A reduced run of the same protocol, for tests.")] = False,
) -> None:
    """Seed 000 §IV: Table I (STN), Table II (learned skills on both products), ablations, Figure 8."""
    from jigless.bench.seed000 import (
        FIGURE8_SETTINGS,
        PAPER,
        PRODUCTS,
        SKILL_SETS,
        TABLE2_SETS,
        seed000_bench,
    )

    stn_test = 5000
    if quick:
        trials, figure8_episodes, figure8_seeds, stn_test = 2, 4, 2, 200
    t0 = time.perf_counter()
    with _bar("seed000") as bar:
        n_fig8 = len(FIGURE8_SETTINGS) * figure8_seeds if figure8_episodes else 0
        task = bar.add_task("trials", total=1 + trials * len(PRODUCTS) * len(SKILL_SETS) + n_fig8)
        summary = seed000_bench(
            out_dir,
            trials,
            seed,
            workers,
            stn_test,
            figure8_episodes,
            progress=lambda _w: bar.advance(task),
            figure8_seeds=figure8_seeds,
        )
    t1 = Table(title=f"Table I: STN on {summary['stn_test_size']} test images (paper in brackets)")
    for c in ("", "scaling", "Δx \\[px]", "Δy \\[px]"):
        t1.add_column(c, justify="right")
    t1.add_row(
        "RMSE",
        f"{summary['stn_rmse_scale']:.4f} ({PAPER['stn_rmse_scale']})",
        f"{summary['stn_rmse_dx_px']:.3f} ({PAPER['stn_rmse_dx_px']})",
        f"{summary['stn_rmse_dy_px']:.3f} ({PAPER['stn_rmse_dy_px']})",
    )
    out.print(t1)
    t2 = Table(title=f"Table II: success [%] over {trials} trials per product (learned | no STN | baseline)")
    t2.add_column("")
    t2.add_column("")
    for p in PRODUCTS:
        t2.add_column(p, justify="right")
    tab = summary["table2"]

    def cells(section: str, key: str | None) -> list[str]:
        row = []
        for p in PRODUCTS:
            vals = [tab[s][p][section] if key is None else tab[s][p][section][key] for s in TABLE2_SETS]
            row.append(" | ".join("-" if v is None else f"{100 * v:.0f}" for v in vals))
        return row

    first = tab["learned"][PRODUCTS[0]]
    for i, k in enumerate(first["grasp_rate"]):
        t2.add_row("Grasping" if i == 0 else "", k, *cells("grasp_rate", k))
    for i, k in enumerate(first["place_insert_rate"]):
        t2.add_row("Placing & inserting" if i == 0 else "", k, *cells("place_insert_rate", k))
    t2.add_row("Completion", "all trials", *cells("completion_rate", None))
    t2.add_row("", "target displaced", *cells("completion_rate_displaced", None))
    out.print(t2)

    def completion(s: str, p: str) -> str:
        return f"{_pct(tab[s][p]['completion_rate'])} | {_pct(tab[s][p]['completion_rate_displaced'])}"

    def aim(s: str, p: str) -> str:
        a = tab[s][p]["aim_error_mm"]
        return "-" if a["median"] is None else f"{a['median']:.2f} | {a['p95']:.2f}"

    title = "Ablation: completion [%] on the same seeded trials (all | target displaced)"
    out.print(_per_set_table(title, SKILL_SETS, PRODUCTS, completion))
    title = "Aim error of the places \\[mm] before any search: median | 95th percentile"
    out.print(_per_set_table(title, TABLE2_SETS, PRODUCTS, aim))
    for name, f in summary["figure8"].items():
        runs = ", ".join(
            f"{_pct(r['success_first_half'])} → {_pct(r['success_last_half'])}" for r in f["runs"]
        )
        half = f["episodes_to_half_success"]
        out.print(
            f"Figure 8 {name}: {f['seeds']} runs × {f['episodes']} episodes, {f['train_s']:.0f} s training; "
            f"mean success {_pct(f['success_first_half'])} (first half) → {_pct(f['success_last_half'])} "
            f"(second half), 50 % {'never' if half is None else f'at episode {half}'}; per seed {runs}"
        )
    for kind, m in summary["shipped_training"].items():
        out.print(
            f"shipped {kind} model: {m['episodes']} episodes, trained in {m['train_s']:.0f} s; "
            f"greedy test success {_pct(m['eval_success_rate'])}"
        )
    out.print(f"{time.perf_counter() - t0:.0f} s; results in {out_dir}")


def _per_set_table(
    title: str, sets: tuple[str, ...], products: tuple[str, ...], cell: Callable[[str, str], str]
) -> Table:
    """A row per skill set, a column per product, ``cell(set, product)`` in each."""
    t = Table(title=title)
    t.add_column("skill set")
    for p in products:
        t.add_column(p, justify="right")
    for s in sets:
        t.add_row(s, *(cell(s, p) for p in products))
    return t


def _pct(v: float | None) -> str:
    return "-" if v is None else f"{100 * v:.0f} %"


def _bar(label: str) -> Progress:
    return Progress(TextColumn(label), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), console=err)


def _fail(message: str) -> NoReturn:
    """One line on stderr (never wrapped), exit status 1."""
    sys.stderr.write("error: " + " ".join(message.split()) + "\n")
    sys.exit(1)


def main() -> None:
    """Entry point: JiglessError and bad input become one line on stderr and exit status 1."""
    try:
        app(standalone_mode=False)
    except JiglessError as e:
        if _STATE["debug"]:
            raise
        _fail(str(e))
    except (FileNotFoundError, PermissionError, IsADirectoryError) as e:
        if _STATE["debug"]:
            raise
        _fail(str(e))
    except (typer.Exit, SystemExit) as e:
        code = getattr(e, "exit_code", getattr(e, "code", 0))
        sys.exit(code)
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        sys.exit(130)
    except Exception as e:
        # command-line usage errors (typer's click exceptions carry format_message and exit_code)
        fmt = getattr(e, "format_message", None)
        if callable(fmt) and isinstance(getattr(e, "exit_code", None), int) and not _STATE["debug"]:
            msg = " ".join(str(fmt()).split())
            if msg:  # (no arguments at all: the help was shown, nothing more to say)
                sys.stderr.write(f"error: {msg}\n")
            sys.exit(e.exit_code)  # type: ignore[attr-defined]
        if type(e).__name__ == "Abort":
            sys.stderr.write("aborted\n")
            sys.exit(130)
        raise


if __name__ == "__main__":
    main()
