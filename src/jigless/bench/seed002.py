"""``jigless bench seed002``: the shipped TD3 block placer (seed 002 §3.4.2) on unseen structures.

The policy (``td3_blockplace.zip`` in ``$JIGLESS_WEIGHTS`` or the package's weights, or ``--policy``) runs one
episode per structure, deterministic actions, episode ``i`` seeded from the bench seed and ``i``
(:mod:`jigless.training.td3_eval`), on two sets:

- the first ``--episodes`` of the run's **test structures** (the paper's 1 000 unseen ones; the training
  evaluated on its own validation structures, :func:`jigless.envs.block_place.validation_structures`, so
  no part of it looked at these), and
- ``--episodes`` **held-out structures** drawn with the bench seed (never a training structure), which
  nobody looked at while developing either: the bench's headline figures;

and, as the baseline, the observation-only servo alone (:class:`jigless.envs.block_servo.Servo`: the
residual environment's zero policy) on the same held-out structures and seeds (``servo_held_out``).

The environment is rebuilt from the policy's record (``td3_blockplace.json`` next to it, written by
``jigless train td3``): its structure counts and ``BlockPlaceConfig``. Writes ``trials.jsonl`` (one row per
episode), ``fig9.png`` (Figure 9 of the shipped run, from its record), ``summary.json`` and ``results.md``.
"""

from __future__ import annotations

import functools
import json
import os
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from jigless.bench.base import Bench, Progress, option, out_option, pct
from jigless.bench.seeds import held_out
from jigless.errors import ConfigError
from jigless.skills.weights import PACKAGE_WEIGHTS

POLICY_FILE = "td3_blockplace.zip"
"""The shipped policy's file name (its record: the same name with ``.json``)."""

PAPER = {"position_error_mm_mean": 8.0, "train_steps": 12_000_000, "train_wall_s": 48 * 3600.0}
"""What §3.4.2 reports: a block-centre position error of about 8 mm after 12 M steps (48 h)."""

HEADLINE_KEYS = (
    "position_error_mm_mean",
    "position_error_mm_p95",
    "orientation_error_deg_mean",
    "success_rate_8mm",
    "success_rate_2mm",
    "first_block_displacement_mm_mean",
    "cost_mean",
)
"""The measures the summary gives at its top level (those of the held-out set)."""


@dataclass(frozen=True)
class Seed002Options:
    episodes: int = option(1000, "Structures per set (test and held-out), one episode each.", minimum=1)
    seed: int = option(held_out("seed002"), "Seed of the held-out structures and of every episode's draws.")
    policy: Path | None = option(
        None, f"SB3 policy zip; default: {POLICY_FILE} in $JIGLESS_WEIGHTS or the package's weights."
    )
    n_envs: int = option(2, "Evaluation worker processes.", minimum=1)
    out: Path = out_option("seed002")


def policy_path(o: Seed002Options) -> Path:
    """The policy the bench evaluates."""
    if o.policy is not None:
        return Path(o.policy)
    return Path(os.environ.get("JIGLESS_WEIGHTS", PACKAGE_WEIGHTS)) / POLICY_FILE


def _record(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise ConfigError(
            f"no TD3 policy at {path}: train one with `jigless train td3 --out DIR` and pass "
            f"--policy DIR/{POLICY_FILE} (or ship it with its .json in src/jigless/weights)"
        )
    rec_path = path.with_suffix(".json")
    if not rec_path.is_file():
        raise ConfigError(f"{path} has no record {rec_path.name} beside it (written by `jigless train td3`)")
    rec: dict[str, Any] = json.loads(rec_path.read_text())
    return rec


def _tick(tick: Progress, name: str, _done: int) -> None:
    tick(name)


def _total(o: Seed002Options) -> int | None:
    return 3 * o.episodes if policy_path(o).is_file() else None  # (no bar before a missing file's error)


def seed002_bench(o: Seed002Options, progress: Progress | None = None) -> dict[str, Any]:
    """Evaluate the policy on both sets into ``o.out``; returns the summary."""
    import torch
    from stable_baselines3 import TD3

    from jigless.envs.block_place import BlockPlaceConfig, task_structures, train_test_structures
    from jigless.envs.block_residual import ZeroResidual
    from jigless.runs.replay import register
    from jigless.runs.td3_episode import td3_config
    from jigless.training.td3_eval import (
        BLOCK_PLACE_IDS,
        RESIDUAL_ID,
        close_quietly,
        dataclass_from_dict,
        eval_envs,
        evaluate,
        summarize,
    )
    from jigless.training.td3_plots import plot_fig9

    tick = progress or (lambda _what: None)
    path = policy_path(o)
    rec = _record(path)
    env_info = rec["config"]["env"]
    env_id = env_info.get("id")
    if env_id not in BLOCK_PLACE_IDS:
        raise ConfigError(f"{path} was trained on {env_id!r}, not one of {', '.join(BLOCK_PLACE_IDS)}")
    cfg = dataclass_from_dict(BlockPlaceConfig, env_info.get("config", {}))
    train, test = train_test_structures(cfg, int(env_info["n_train"]), int(env_info["n_test"]))
    held_out = task_structures(o.episodes, o.seed, cfg, exclude=train)
    sets = {"test": test[: o.episodes], "held_out": held_out, "servo_held_out": held_out}
    o.out.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    results: dict[str, dict[str, Any]] = {}
    rows = o.out / "trials.jsonl"
    try:
        model = TD3.load(path, device="cpu")
        with rows.open("w") as f:
            for name, structures in sets.items():
                servo = name.startswith("servo")
                kind = RESIDUAL_ID if servo else env_id
                envs = eval_envs(kind, {"structures": structures, "config": cfg}, o.n_envs)
                try:
                    finals = evaluate(
                        ZeroResidual() if servo else model,
                        envs,
                        len(structures),
                        o.seed,
                        functools.partial(_tick, tick, name),
                    )
                finally:
                    close_quietly(envs)
                key = register(o.out, "td3", td3_config(path, name, o.episodes, o.seed, o.n_envs))
                for i, fin in enumerate(finals):
                    f.write(json.dumps({"set": name, "structure": i, "replay": key, **fin}) + "\n")
                results[name] = summarize(finals)
    finally:
        torch.set_num_threads(threads)
    curves = rec.get("curves", [])
    if curves:
        plot_fig9(curves, o.out / "fig9.png", f"Figure 9 of the shipped run ({path.name})")
    return {
        **{k: results["held_out"][k] for k in HEADLINE_KEYS},
        "seed": o.seed,
        "episodes": o.episodes,
        "policy": str(path),
        "train_steps": rec.get("train_steps"),
        "train_wall_s": rec.get("train_wall_s"),
        "sets": results,
        "curves": curves,
        "env": env_info,
        "paper": PAPER,
        "options": {k: str(v) for k, v in asdict(o).items()},
    }


def tables(summary: dict[str, Any], _o: Seed002Options) -> list[Any]:
    from rich.table import Table

    t = Table(title=f"Seed 002: the TD3 placer after {summary['train_steps']} training steps")
    t.add_column("measure")
    t.add_column(f"test structures ({summary['sets']['test']['episodes']})", justify="right")
    t.add_column(
        f"held-out, seed {summary['seed']} ({summary['sets']['held_out']['episodes']})", justify="right"
    )
    t.add_column("servo alone, held-out", justify="right")
    t.add_column("paper", justify="right")
    rows = (
        ("position error, mean \\[mm]", "position_error_mm_mean", "{:.2f}", "≈ 8"),
        ("position error, 95th percentile \\[mm]", "position_error_mm_p95", "{:.2f}", "-"),
        ("orientation error, mean \\[°]", "orientation_error_deg_mean", "{:.2f}", "-"),
        ("success: error < 8 mm", "success_rate_8mm", None, "-"),
        ("success: error < 2 mm", "success_rate_2mm", None, "-"),
        ("first block displaced, mean \\[mm]", "first_block_displacement_mm_mean", "{:.2f}", "-"),
        ("cost, mean", "cost_mean", "{:.3f}", "-"),
    )
    for label, key, fmt, paper in rows:
        vals = [summary["sets"][s][key] for s in ("test", "held_out", "servo_held_out")]
        t.add_row(label, *(pct(v) if fmt is None else fmt.format(v) for v in vals), paper)
    wall = summary.get("train_wall_s")
    t.add_row("training steps", str(summary["train_steps"]), "", "-", "12 000 000")
    t.add_row("training wall time \\[h]", "-" if wall is None else f"{wall / 3600:.2f}", "", "-", "48")
    return [t]


def headline(summary: dict[str, Any], _o: Seed002Options) -> str:
    servo = summary["sets"].get("servo_held_out")
    alone = (
        ""
        if servo is None
        else f"; the servo alone {servo['position_error_mm_mean']:.1f} mm, {pct(servo['success_rate_8mm'])}"
    )
    return (
        f"held-out seed {summary['seed']}: position error {summary['position_error_mm_mean']:.1f} mm mean "
        f"(p95 {summary['position_error_mm_p95']:.1f}), {pct(summary['success_rate_8mm'])} within 8 mm, "
        f"first block moved {summary['first_block_displacement_mm_mean']:.2f} mm, after "
        f"{summary['train_steps']} steps (paper: ≈ 8 mm after 12 M){alone}"
    )


BENCH = Bench(
    name="seed002",
    help="Seed 002: the shipped TD3 block placer on the test structures and held-out ones (Figure 9).",
    options=Seed002Options,
    run=seed002_bench,
    tables=tables,
    total=_total,
    headline=headline,
)
