"""``jigless train stn|grasp|place``: the trainers, with progress bars and their figures at the end."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from jigless.cli.app import app, bar, err, out, product_path

train_app = typer.Typer(no_args_is_help=True, rich_markup_mode=None, help="Train the learned modules.")
app.add_typer(train_app, name="train")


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
    from jigless.training.stn_train import STNRun
    from jigless.training.stn_train import train as _train

    product = read_step(product_path(file))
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
    from jigless.training.q_train import QTrainRun, train_q

    product = read_step(product_path(file))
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
    if metrics.get("selected"):
        sel = metrics["selected"]
        out.print(
            f"selected on validation: episode {sel['episode']} "
            f"({sel['successes']}/{run.val_episodes} placed, mean error {1e3 * sel['mean_error_m']:.3f} mm); "
            f"rounds in {out_dir / 'validation.csv'}"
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
    val_every: Annotated[
        int,
        typer.Option(
            min=0,
            help="Episodes between validation rounds; the model is the best round's network (0: the last).",
        ),
    ] = 0,
    val_episodes: Annotated[int, typer.Option(min=1, help="Greedy episodes per validation round.")] = 20,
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
        val_every=val_every,
        val_episodes=val_episodes,
    )


@train_app.command("pkb")
def train_pkb_cmd(
    round_file: Annotated[
        Path | None, typer.Argument(help="Round peg-in-hole STEP file; default: the bundled peg004-circle")
    ] = None,
    square_file: Annotated[
        Path | None,
        typer.Option("--square", help="Square peg-in-hole STEP file for the twists; default: peg004-square"),
    ] = None,
    out_file: Annotated[Path, typer.Option("--out", help="Where to write the agent (JSON).")] = Path(
        "runs/train-pkb/ca_assembly.json"
    ),
) -> None:
    """Form CA-Assembly's primitive knowledge base in simulation (seed 004 Figure 9) and save the agent."""
    from jigless.samples import sample_path
    from jigless.skills.insertion.artmap import CAAssembly
    from jigless.training.artmap_pkb import LESSONS, form_pkb

    t0 = time.perf_counter()
    round_path = str(round_file) if round_file else str(sample_path("peg004-circle"))
    square_path = str(square_file) if square_file else str(sample_path("peg004-square"))
    with bar("forming the PKB", "{task.fields[motion]}") as progress:
        task = progress.add_task("lessons", total=LESSONS, motion="")
        pkb = form_pkb(round_path, square_path, progress=lambda m: progress.update(task, advance=1, motion=m))
    agent = CAAssembly.from_pkb(pkb)
    agent.save(out_file)
    t = Table(title=f"Primitive knowledge base: {len(pkb)} pairs, {agent.net.n_categories} ART_a categories")
    for col in ("motion", "fx [N]", "fy [N]", "fz [N]", "mx [N·m]", "my [N·m]", "mz [N·m]"):
        t.add_column(col, justify="right")
    for k in pkb:
        t.add_row(k.motion, *(f"{v:.2f}" for v in k.wrench))
    out.print(t)
    out.print(f"{time.perf_counter() - t0:.1f} s; agent in {out_file}")


def _merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
    """``a`` updated by ``b``, nested dictionaries merged key by key."""
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


@train_app.command("td3")
def train_td3_cmd(
    steps: Annotated[
        int | None, typer.Option(min=1, help="Env steps of the whole run [default 1000000].")
    ] = None,
    out_dir: Annotated[Path, typer.Option("--out", help="Run directory.")] = Path("runs/train-td3"),
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue the run in --out from its checkpoint.")
    ] = False,
    eval_every: Annotated[
        int | None, typer.Option(min=1, help="Env steps between evaluations [default 100000].")
    ] = None,
    eval_episodes: Annotated[
        int | None,
        typer.Option(min=1, help="Validation structures per evaluation, one episode each [default 200]."),
    ] = None,
    n_envs: Annotated[
        int | None, typer.Option(min=1, help="Environment worker processes [default 2].")
    ] = None,
    seed: Annotated[int | None, typer.Option(help="Seed of the run [default 0].")] = None,
    demos: Annotated[
        int | None,
        typer.Option(
            min=0,
            help="Demonstrations (the observation-only servo's episodes) in the replay buffer before TD3, "
            "the actor cloned from the successful ones [default 1000; 0: TD3 from scratch, the paper's].",
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(
            help="JSON of the run's settings, as a run's config.json: {'td3': {TD3Config fields}, 'env': "
            "{'n_train', 'n_test', 'config': {BlockPlaceConfig fields}}}; the options above override it."
        ),
    ] = None,
    export: Annotated[
        Path | None, typer.Option(help="Copy the final td3_blockplace.zip and .json into this directory.")
    ] = None,
    preset: Annotated[
        str,
        typer.Option(
            help="residual: TD3 corrects the observation-only servo (the shipped policy's); direct: TD3 "
            "from scratch commands the arm (the paper's). --config and the options override it."
        ),
    ] = "residual",
) -> None:
    """Train the TD3 block placer (seed 002 §3.4) on jigless/BlockPlace-v0; Figure 9 in --out."""
    import json

    from jigless.errors import ConfigError
    from jigless.training import td3_eval as e
    from jigless.training import td3_presets
    from jigless.training import td3_train as t

    record: dict[str, Any] = {}
    if resume and (out_dir / "config.json").exists():
        record = json.loads((out_dir / "config.json").read_text())
    else:
        base = td3_presets.preset(preset)
        given_file = json.loads(config.read_text()) if config is not None else {}
        if set(given_file) - {"td3", "env"}:
            bad = sorted(set(given_file) - {"td3", "env"})
            raise ConfigError(f"{config}: unknown sections {bad}; valid: td3, env")
        record = {
            "td3": {**base["td3"], **given_file.get("td3", {})},
            "env": _merge(base["env"], given_file.get("env", {})),
        }
    given = {"total_steps": steps, "eval_every": eval_every, "eval_episodes": eval_episodes}
    given |= {"n_envs": n_envs, "seed": seed, "demo_episodes": demos}
    cfg = t.TD3Config.from_dict(
        {**record.get("td3", {}), **{k: v for k, v in given.items() if v is not None}}
    )
    env = {"id": e.BLOCK_PLACE_ID, **e.DEFAULT_SETS, **record.get("env", {})}
    source = e.source_from_info(env)
    with Progress(
        TextColumn("training TD3"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
        console=err,
    ) as progress:
        task = progress.add_task("steps", total=cfg.total_steps, info="")

        def tick(step: int, f: dict[str, Any]) -> None:
            cost = "-" if f["train_cost"] is None else f"{f['train_cost']:.3f}"
            test = "-" if f["eval_cost"] is None else f"{f['eval_cost']:.3f}"
            info = f"lr {f['lr']:.1e} · cost {cost} · test {test} · {f['steps_per_s']:.0f}/s"
            phase = f["phase"]
            if phase == "eval":
                info = "evaluating…"
            elif phase != "train":
                info = phase
            progress.update(task, completed=step, info=info)

        meta = t.train_td3(cfg, source, out_dir, resume=resume, progress=tick)
    final = meta["final"]
    tab = Table(title=f"TD3 after {meta['train_steps']} steps: {final['episodes']} validation structures")
    tab.add_column("measure")
    tab.add_column("mean", justify="right")
    tab.add_column("5 %", justify="right")
    tab.add_column("95 %", justify="right")
    for key, label in (("cost", "cost"), ("position_error_mm", "position error \\[mm]")):
        tab.add_row(label, *(f"{final[f'{key}_{s}']:.3f}" for s in ("mean", "p5", "p95")))
    tab.add_row("orientation error \\[°]", f"{final['orientation_error_deg_mean']:.2f}", "", "")
    tab.add_row("success (< 8 mm)", f"{100 * final['success_rate_8mm']:.1f} %", "", "")
    out.print(tab)
    where = f"policy {out_dir / (t.POLICY_NAME + '.zip')}, Figure 9 {out_dir / 'fig9.png'}"
    if export is not None:
        where += f"; exported to {t.export_policy(out_dir, export)[0]}"
    out.print(f"{meta['train_steps']} steps in {meta['train_wall_s']:.0f} s; {where}")


@train_app.command("tactile-model")
def train_tactile_cmd(
    out_dir: Annotated[Path, typer.Option("--out", help="Run directory.")] = Path("runs/train-tactile"),
    data: Annotated[
        Path | None, typer.Option(help="A run's data directory to train on instead of collecting.")
    ] = None,
    steps: Annotated[int, typer.Option(min=1, help="Samples to collect (15 Hz control steps).")] = 30_000,
    demos: Annotated[int, typer.Option(min=1, help="Scripted demonstrations the replays perturb.")] = 10,
    minutes: Annotated[float, typer.Option(min=0.1, help="Time limit of the training (both stages).")] = 25.0,
    seed: int = 0,
) -> None:
    """Collect the tactile joining data and train the autoencoder and transition model (seed 002 §3.6)."""
    from jigless.training.tactile_data import TactileDataConfig
    from jigless.training.tactile_run import check_data, run
    from jigless.training.tactile_train import TactileTrainConfig

    if data is not None:
        check_data(data)
    data_cfg = TactileDataConfig(steps=steps, demos=demos, seed=seed)
    train_cfg = TactileTrainConfig(time_limit_min=minutes, seed=seed)
    with bar("{task.description}", "{task.fields[info]}") as progress:
        collecting = progress.add_task("collecting", total=steps, info="")
        training = progress.add_task("training", total=None, info="", visible=False)

        def on_data(n: int) -> None:
            progress.update(collecting, completed=min(n, steps))

        def on_epoch(rec: dict[str, Any]) -> None:
            val = rec.get("val")
            loss = (
                " ".join(f"{k} {v:.2e}" for k, v in val.items() if k in ("robot", "blocks"))
                if isinstance(val, dict)
                else f"{val:.2e}"
            )
            info = f"{rec['stage']} epoch {rec['epoch'] + 1} · validation {loss}"
            progress.update(training, visible=True, advance=1, info=info)

        record = run(out_dir, data_cfg, train_cfg, data, on_data, on_epoch)
    d, s = record["data"], record["train"]
    out.print(
        f"{d['samples']} samples from {d['episodes']} episodes ({d['demonstrations']} demonstrations) in "
        f"{record['data_wall_s']:.0f} s; trained in {record['train_wall_s']:.0f} s; model in "
        f"{out_dir / 'model'}, Figure 13 {out_dir / 'figure13.png'}"
    )
    if isinstance(s, dict):
        out.print(json.dumps({k: v for k, v in s.items() if not isinstance(v, dict | list)}, default=str))
