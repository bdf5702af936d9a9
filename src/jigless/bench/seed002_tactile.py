"""``jigless bench seed002-tactile``: tactile joining at 1 mm by CEM model-predictive control (seed 002 §3.6).

``--trials`` joinings (the paper's 30) of SL-blocks at 1 mm clearance (``jigless/BlockJoin-v0``) on
held-out structures drawn with the bench seed, none a structure the model's data came from; trial ``i``'s
start (structure, sideways offset, yaw, grasp, sensor noise) is seeded from the bench seed and ``i``, and is
the same for every controller:

- ``cem_contact`` — CEM over the learned model, the paper's pose cost plus the predicted-contact penalty;
- ``cem_paper`` — the same planner and model with the paper's cost alone;
- ``cem_contact_untouched`` — ``cem_contact`` with the tactile images replaced by the reference image (the
  gel untouched): what touch adds to the model's predictions;
- ``scripted`` — the scripted joiner (align, then descend; the demonstrator of the data);
- ``td3`` — the shipped TD3 block placer alone (``td3_blockplace.zip``, :mod:`jigless.bench.seed002`), in
  its own task (``jigless/BlockPlaceResidual-v0``: from 30 cm above, 20 Hz joint velocities, 3 s) on the
  same structures at 1 mm, judged by the same tolerances (it has no tactile input and no separate joining
  phase; *jammed* for it: resting more than 0.5 mm above its seat).

Per controller: ``joining_success_rate``, ``jammed``, ``mean_time_s``, ``mean_final_error_mm`` (the held
block's position error after the release), and for the planners the MPC decision time. Writes
``trials.jsonl``, ``figure13.png`` (the model's training losses, from its ``losses.json``), tactile strips of
one success and one failure of the first planner (``strip_success.png``, ``strip_failure.png``),
``summary.json`` and ``results.md``.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from jigless.bench.base import Bench, Progress, option, out_option, pct
from jigless.bench.seeds import held_out
from jigless.errors import ConfigError
from jigless.skills.weights import PACKAGE_WEIGHTS

if TYPE_CHECKING:
    from jigless.envs.block_join import BlockJoinConfig

MODEL_DIR = "tactile_join"
"""The shipped model's directory name (in ``$JIGLESS_WEIGHTS`` or the package's weights)."""
VARIANTS = ("cem_contact", "cem_paper", "cem_contact_untouched", "scripted", "td3")
PAPER = {"joined": 19, "trials": 30, "precision_mm": 1.0}
"""§3.6: 19 of 30 joinings on the real robot, the failures jammed."""


@dataclass(frozen=True)
class Seed002TactileOptions:
    trials: int = option(30, "Joinings per controller (one held-out start each).", minimum=1)
    seed: int = option(held_out("seed002-tactile"), "Seed of the held-out structures and of every start.")
    model: Path | None = option(
        None, f"Trained model directory (`jigless train tactile-model`); default: {MODEL_DIR} in the weights."
    )
    contact_weight: float = option(10.0, "Weight of the predicted-contact penalty of cem_contact.", minimum=0)
    variants: str = option(",".join(VARIANTS), "Comma-separated controllers to run.")
    out: Path = out_option("seed002-tactile")


def model_path(o: Seed002TactileOptions) -> Path:
    """The model directory the bench uses."""
    if o.model is not None:
        return Path(o.model)
    return Path(os.environ.get("JIGLESS_WEIGHTS", PACKAGE_WEIGHTS)) / MODEL_DIR


def _variants(o: Seed002TactileOptions) -> list[str]:
    names = [v.strip() for v in o.variants.split(",") if v.strip()]
    bad = [v for v in names if v not in VARIANTS]
    if bad or not names:
        raise ConfigError(f"unknown controller(s) {', '.join(bad) or '(none)'}; known: {', '.join(VARIANTS)}")
    return names


def _total(o: Seed002TactileOptions) -> int | None:
    names = _variants(o)
    if any(n.startswith("cem") for n in names) and not (model_path(o) / "model").is_dir():
        return None  # no bar before the missing model's error
    return o.trials * len(names)


def _strip(frames: list[Any], reference: Any, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    picks = np.linspace(0, len(frames) - 1, min(6, len(frames))).round().astype(int)
    fig, axes = plt.subplots(2, len(picks) + 1, figsize=(1.6 * (len(picks) + 1), 5.2), squeeze=False)
    for row in range(2):
        axes[row, 0].imshow(reference)
        axes[row, 0].set_title("reference" if row == 0 else "", fontsize=8)
        for j, k in enumerate(picks, start=1):
            t, imgs = frames[k]
            axes[row, j].imshow(imgs[row])
            if row == 0:
                axes[row, j].set_title(f"t = {t:.1f} s", fontsize=8)
        axes[row, 0].set_ylabel(("left", "right")[row] + " finger", fontsize=8)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _td3_trials(
    structures: list[Any], seed: int, tol: BlockJoinConfig, tick: Progress
) -> list[dict[str, Any]]:
    """The shipped TD3 placer on ``structures`` at their clearance (see the module)."""
    from jigless.bench.seed002 import Seed002Options, policy_path
    from jigless.runs.campaign import trial_seed
    from jigless.runs.joining import td3_joiner, td3_row

    env, policy, hz = td3_joiner(structures, policy_path(Seed002Options()))
    rows = []
    for i in range(len(structures)):
        obs, _ = env.reset(seed=trial_seed(seed, i), options={"structure": i})
        done, decide = False, []
        info: dict[str, Any] = {}
        while not done:
            t0 = time.perf_counter()
            a, _ = policy.predict(obs, deterministic=True)
            decide.append(time.perf_counter() - t0)
            obs, _r, term, trunc, info = env.step(a)
            done = term or trunc
        rows.append(td3_row(info["final"], tol, hz, decide))
        tick(f"td3 {i}")
    return rows


def seed002_tactile_bench(o: Seed002TactileOptions, progress: Progress | None = None) -> dict[str, Any]:
    """Run the joinings into ``o.out``; returns the summary."""
    import torch

    from jigless.runs.campaign import trial_seed
    from jigless.runs.joining import join_trial, joiner, joining_config, joining_set, untouched_images
    from jigless.runs.replay import register
    from jigless.training.tactile_plots import plot_figure13

    tick = progress or (lambda _what: None)
    names = _variants(o)
    mdir = model_path(o)
    if any(n.startswith("cem") for n in names) and not (mdir / "model").is_dir():
        raise ConfigError(
            f"no tactile model at {mdir}: train one with `jigless train tactile-model --out DIR`"
        )
    record = json.loads((mdir / "train.json").read_text()) if (mdir / "train.json").is_file() else {}
    n_train = int(record.get("data", {}).get("config", {}).get("n_structures", 200))
    js = joining_set(mdir, n_train, o.trials, o.seed, any(n.startswith("cem") for n in names))
    cfg, structures, env = js.cfg, js.structures, js.env
    o.out.mkdir(parents=True, exist_ok=True)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    results: dict[str, Any] = {}
    untouched = untouched_images(cfg)
    reference = untouched[0]
    first_planner = next((n for n in names if n.startswith("cem")), None)
    strips: set[str] = set()
    try:
        with (o.out / "trials.jsonl").open("w") as f:
            for name in names:
                if name == "td3":
                    rows = _td3_trials(structures, o.seed, cfg, tick)
                    from jigless.bench.seed002 import Seed002Options, policy_path

                    placer = policy_path(Seed002Options())
                    replay = joining_config(name, mdir, n_train, o.trials, o.seed, o.contact_weight, placer)
                    key = register(o.out, "joining", replay)
                    for i, fin in enumerate(rows):
                        f.write(json.dumps({"controller": name, "trial": i, "replay": key, **fin}) + "\n")
                else:
                    rows = []
                    replay = joining_config(name, mdir, n_train, o.trials, o.seed, o.contact_weight)
                    key = register(o.out, "joining", replay)  # `jigless replay` re-runs any of them
                    for i in range(len(structures)):
                        seed = trial_seed(o.seed, i)
                        obs, _ = env.reset(seed=seed, options={"structure": i})
                        ctl = joiner(name, js, i, seed, o.contact_weight)
                        fin, frames = join_trial(
                            env, ctl, obs, untouched if name.endswith("untouched") else None
                        )
                        rows.append(fin)
                        line = {"controller": name, "trial": i, "replay": key, **fin}
                        f.write(json.dumps(line) + "\n")
                        f.flush()  # a killed bench keeps the trials it finished
                        kind = "success" if fin["joined"] else "failure"
                        if name == first_planner and kind not in strips:
                            strips.add(kind)
                            title = f"{name}, trial {i}: {kind} ({1e3 * fin['position_error_m']:.2f} mm)"
                            _strip(frames, reference, o.out / f"strip_{kind}.png", title)
                        tick(f"{name} {i}")
                results[name] = _summarize(rows)
    finally:
        torch.set_num_threads(threads)
    losses = mdir / "losses.json"
    if losses.is_file():
        plot_figure13(json.loads(losses.read_text()), o.out / "figure13.png")
    head = results.get("cem_contact") or next(iter(results.values()))
    return {
        "joining_success_rate": head["joining_success_rate"],
        "joined": head["joined"],
        "trials": o.trials,
        "seed": o.seed,
        "controllers": results,
        "model": str(mdir),
        "train": record,
        "paper": PAPER,
        "env": asdict(cfg),
        "options": {k: str(v) for k, v in asdict(o).items()},
    }


def _summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    joined = [r for r in rows if r["joined"]]
    return {
        "trials": len(rows),
        "joined": len(joined),
        "joining_success_rate": len(joined) / len(rows),
        "jammed": sum(bool(r["jammed"]) for r in rows),
        "mean_time_s": float(np.mean([r["time_s"] for r in rows])),
        "mean_time_joined_s": float(np.mean([r["time_s"] for r in joined])) if joined else None,
        "mean_final_error_mm": 1e3 * float(np.mean([r["position_error_m"] for r in rows])),
        "mean_lateral_error_mm": 1e3 * float(np.mean([r["lateral_error_m"] for r in rows])),
        "first_block_moved_mm_mean": 1e3 * float(np.mean([r["first_block_displacement_m"] for r in rows])),
        "decision_ms_mean": float(np.mean([r["decision_ms_mean"] for r in rows])),
        "decision_ms_max": float(np.max([r["decision_ms_max"] for r in rows])),
    }


def tables(summary: dict[str, Any], o: Seed002TactileOptions) -> list[Any]:
    from rich.markup import escape
    from rich.table import Table

    ctl = summary["controllers"]
    t = Table(
        title=f"Seed 002 tactile joining at 1 mm: {summary['trials']} held-out starts, seed {summary['seed']}"
    )
    t.add_column("measure")
    for name in ctl:
        t.add_column(name, justify="right")
    t.add_column("paper", justify="right")
    rows = (
        ("joined", lambda r: f"{r['joined']} / {r['trials']} ({pct(r['joining_success_rate'])})", "19 / 30"),
        ("jammed", lambda r: str(r["jammed"]), "11"),
        ("time per joining, mean \\[s]", lambda r: f"{r['mean_time_s']:.2f}", "-"),
        ("final position error, mean \\[mm]", lambda r: f"{r['mean_final_error_mm']:.2f}", "-"),
        ("first block moved, mean \\[mm]", lambda r: f"{r['first_block_moved_mm_mean']:.2f}", "-"),
        (
            "decision, mean / max \\[ms]",
            lambda r: f"{r['decision_ms_mean']:.1f} / {r['decision_ms_max']:.1f}",
            "-",
        ),
    )
    for label, fmt, paper in rows:
        t.add_row(label, *(fmt(r) for r in ctl.values()), paper)
    out: list[Any] = [t]
    rec = summary.get("train") or {}
    if rec.get("train"):
        d, tr = rec["data"], rec["train"]["transition"]
        m = Table(
            title="The model (its train.json): data, training and validation losses (σ², held-out episodes)"
        )
        m.add_column("measure")
        m.add_column("value", justify="right")
        m.add_column("paper", justify="right")
        m.add_row("samples (15 Hz steps), episodes", f"{d['samples']}, {d['episodes']}", "30 000")
        m.add_row("scripted demonstrations replayed", str(d["demonstrations"]), "~10")
        m.add_row(
            "data collection, training \\[s]", f"{rec['data_wall_s']:.0f}, {rec['train_wall_s']:.0f}", "-"
        )
        m.add_row(
            "transition epoch kept (best on validation)", f"{tr['kept_epoch'] + 1} of {tr['epochs']}", "-"
        )
        for g in ("robot", "blocks", "latent", "image"):
            m.add_row(
                f"{g} loss: validation / no change", f"{tr['val'][g]:.3g} / {tr['no_change_val'][g]:.3g}", "-"
            )
        out.append(m)
    shown = (
        ("figure13.png", "Figure 13: the transition model's losses per modality"),
        ("strip_success.png", "tactile images of a joining"),
        ("strip_failure.png", "tactile images of a failed joining"),
    )
    images = [escape(f"![{caption}]({name})") for name, caption in shown if (o.out / name).is_file()]
    return [*out, *images]


def headline(summary: dict[str, Any], _o: Seed002TactileOptions) -> str:
    parts = [
        f"{n} {r['joined']}/{r['trials']} (jammed {r['jammed']})" for n, r in summary["controllers"].items()
    ]
    return f"held-out seed {summary['seed']}: joined " + ", ".join(parts) + " (paper: 19/30)"


BENCH = Bench(
    name="seed002-tactile",
    help="Seed 002 §3.6: tactile joining at 1 mm by CEM MPC over the learned model, against the paper's "
    "cost.",
    options=Seed002TactileOptions,
    run=seed002_tactile_bench,
    tables=tables,
    total=_total,
    headline=headline,
)
