"""Product commands: ``analyze``, ``assemble`` (the main job) and ``samples``."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.table import Table
from rich.text import Text

from jigless.cli.app import app, lazy_bar, out, product_path

samples_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="Bundled sample products.")
app.add_typer(samples_app, name="samples")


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
            "file_units": product.file_units,
            "parts": [
                {
                    "name": p.name,
                    "bbox_min": list(p.bbox_min),
                    "bbox_max": list(p.bbox_max),
                    "volume": p.volume,
                    "mass": p.mass,
                    "center_of_mass": list(p.center_of_mass),
                    "material": p.material.name,
                    "density": p.material.density,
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
    # cells are Text, not markup: a name may hold brackets, and "[g]" in a header is a rich tag
    title = f"{product.name}: {len(product.parts)} parts (file units {product.file_units}, shown in mm)"
    t = Table(title=Text(title))
    for c in (
        "part",
        "size x×y×z [mm]",
        "bottom z [mm]",
        "volume [cm³]",
        "density [kg/m³]",
        "mass [g]",
        "material",
    ):
        t.add_column(Text(c))
    for p in product.parts:
        sz = p.size * 1e3
        t.add_row(
            Text(p.name),
            f"{sz[0]:.2f}×{sz[1]:.2f}×{sz[2]:.2f}",
            f"{p.bbox_min[2] * 1e3:.2f}",
            f"{p.volume * 1e6:.3f}",
            f"{p.material.density:.6g}",
            f"{p.mass * 1e3:.1f}",
            Text(p.material.name),
        )
    out.print(t)
    if plan is None:
        out.print(Text.assemble(("no assembly plan", "bold red"), f": {reason}"))
        return
    s = Table(title="assembly sequence")
    for c in ("step", "part", "joint", "mates with", "clearance [mm]", "depth [mm]", "force [N]"):
        s.add_column(Text(c))
    for st in plan.steps:
        j = st.joint
        s.add_row(
            str(st.index + 1),
            Text(st.part),
            str(j.type),
            Text(j.receiving or "—"),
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
    skills: Annotated[str, typer.Option(help="Skill set (jigless.skills.registry.SKILL_SETS).")] = "baseline",
    insert: Annotated[
        str | None,
        typer.Option(
            help="Insertion strategy of the peg-in-hole steps (straight, spiral, lissajous, jamming); "
            "default: the skill set's own place."
        ),
    ] = None,
    robot: Annotated[str, typer.Option(help="Robot model (jigless.sim.robots.ROBOTS).")] = "ur5e",
    resume: Annotated[
        Path | None,
        typer.Option(
            help="Finish the interrupted run in this directory: only its missing trials run (its "
            "config.json decides everything but --workers)."
        ),
    ] = None,
    replays: Annotated[
        bool,
        typer.Option(help="Film the first success and the first failures into the report (re-runs them)."),
    ] = True,
) -> None:
    """Assemble a product in simulation over many seeded trials; writes a run directory with a report."""
    from jigless.cli.report import write_report_with_bar
    from jigless.runs.assemble import assemble_run, resume_run
    from jigless.runs.trial import TrialConfig
    from jigless.sim.config import CellConfig, RandomizationConfig

    with lazy_bar("assembling", "{task.fields[ok]} ok") as update:

        def tick(done: list[Any], total: int) -> None:
            update(total, len(done), ok=sum(x.completed for x in done))

        if resume is not None:
            run = resume_run(resume, workers if workers > 1 else None, tick)
        else:
            cell = CellConfig(
                randomization=RandomizationConfig(
                    displacement_m=displacement, displaced_fraction=displaced_fraction
                ),
                robot=robot,
            )
            cfg = TrialConfig(product_path=product_path(file), cell=cell, skills=skills, insert=insert)
            run = assemble_run(cfg, trials, seed, workers, out_dir, tick)
    write_report_with_bar(run.run_dir, replays)
    _print_summary(run.summary, run.product)
    out.print(
        f"wall time {run.wall_s:.1f} s for {run.summary['trials']} trials on {workers} worker(s); "
        f"run directory: {run.run_dir}"
    )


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


@samples_app.command("structures")
def samples_structures(
    out_file: Annotated[Path, typer.Argument(metavar="OUT.json", help="JSON file to write.")],
    n: Annotated[int, typer.Option("--n", min=0, help="Number of structures.")] = 10_000,
    seed: Annotated[int, typer.Option(help="Seed of the draw.")] = 0,
    block_name: Annotated[
        str, typer.Option("--block", help="Block (jigless.samples.blocks.BLOCKS): sl or module.")
    ] = "sl",
    clearance: Annotated[
        float | None,
        typer.Option("--clearance", help="Total joint clearance [mm] (default: the block's, 1)."),
    ] = None,
    area: Annotated[float, typer.Option(help="Side of the square block 1's centre is drawn in [m].")] = 0.6,
    exclude: Annotated[
        Path | None, typer.Option(help="A structure file none of whose structures may be drawn (a test set).")
    ] = None,
) -> None:
    """Draw N seeded two-block goal structures (stable, joint-fitting placements) and write them as JSON."""
    from jigless.samples.blocks import block
    from jigless.sim.structures import draw_structures, load_structures, save_structures, stable_placements

    b = block(block_name, None if clearance is None else clearance * 1e-3)
    avoid = load_structures(exclude) if exclude is not None else []
    got = draw_structures(n, seed, block=b.name, clearance_m=b.clearance_m, area_m=area, exclude=avoid)
    k = len(stable_placements(b))
    path = save_structures(out_file, got, meta={"seed": seed, "area_m": area, "stable_placements": k})
    out.print(
        f"wrote {path}: {len(got)} structures of {b.name} blocks ({b.clearance_m * 1e3:g} mm), {k} placements"
    )
