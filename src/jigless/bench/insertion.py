"""`jigless bench insertion`: every insertion strategy on the same seeded trials, for each shaft–hole sample
(0.21 and 0.10 mm clearance, chamfered and chamferless): success rate, mean and 95th-percentile insertion
time, mean of the maximum contact force; a table, a plot, and every trial on record."""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from jigless.bench.base import Bench, option, out_option
from jigless.bench.seeds import held_out
from jigless.runs.campaign import append_jsonl, map_trials, trial_seed, write_json
from jigless.runs.insertion import InsertionResult, InsertionTrialConfig, insertion_job
from jigless.runs.replay import register
from jigless.samples import sample_path
from jigless.samples.peghole import PEGHOLE_VARIANTS
from jigless.skills.insertion import STRATEGIES

ROW_KEYS = (
    "strategy",
    "clearance_m",
    "chamfer",
    "success_rate",
    "mean_time_s",
    "p95_time_s",
    "mean_max_force_n",
)


def run_trials(
    cfg: InsertionTrialConfig,
    trials: int,
    seed: int,
    workers: int,
    record: Path | None = None,
    tag: dict[str, Any] | None = None,
    progress: Callable[[], None] | None = None,
) -> list[InsertionResult]:
    """``trials`` seeded insertion trials (trial i uses the same seed whatever the strategy or sample, so
    every strategy meets the same deviations and angles); each one appended to ``record`` as it ends."""
    jobs = [(cfg, trial_seed(seed, i), i) for i in range(trials)]
    key = None if record is None else register(record.parent, "insertion", cfg.to_dict())
    out = []
    for r in map_trials(insertion_job, jobs, workers):
        out.append(r)
        if record is not None:
            append_jsonl(record, {**(tag or {}), "replay": key, **r.to_dict()})
        if progress is not None:
            progress()
    return out


def row(results: list[InsertionResult], strategy: str, sample: str) -> dict[str, Any]:
    """One table row: rates in [0, 1]; times [s] and forces [N] over the successful trials (time) and all
    trials (force)."""
    p = PEGHOLE_VARIANTS[sample]
    ok = [r for r in results if r.success]
    times = [r.time_s for r in ok]
    return {
        "sample": sample,
        "strategy": strategy,
        "clearance_m": round(p.clearance * 1e-3, 6),
        "chamfer": p.chamfer > 0,
        "trials": len(results),
        "success_rate": len(ok) / len(results) if results else 0.0,
        "mean_time_s": float(np.mean(times)) if times else math.nan,
        "p95_time_s": float(np.percentile(times, 95)) if times else math.nan,
        "mean_max_force_n": float(np.mean([r.max_force_n for r in results])) if results else math.nan,
        "aborted_rate": sum(r.aborted for r in results) / len(results) if results else 0.0,
    }


def insertion_bench(
    out: Path,
    trials: int = 25,
    seed: int = 1,
    workers: int = 2,
    samples: tuple[str, ...] = tuple(PEGHOLE_VARIANTS),
    strategies: tuple[str, ...] = tuple(STRATEGIES),
    progress: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """Run the bench into ``out`` (``summary.json`` with one row per strategy and sample, ``insertion.csv``,
    ``trials.jsonl``, ``insertion.png``); returns the summary."""
    out.mkdir(parents=True, exist_ok=True)
    record = out / "trials.jsonl"
    record.unlink(missing_ok=True)
    rows = []
    for sample in samples:
        path = str(sample_path(sample))
        for strategy in strategies:
            cfg = InsertionTrialConfig(path, strategy=strategy)
            res = run_trials(cfg, trials, seed, workers, record, {"sample": sample}, progress)
            rows.append(row(res, strategy, sample))
            write_json(out / "summary.json", _summary(rows, trials, seed))
    summary = _summary(rows, trials, seed)
    write_json(out / "summary.json", summary)
    with (out / "insertion.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    plot_rows(rows, out / "insertion.png")
    return summary


def _summary(rows: list[dict[str, Any]], trials: int, seed: int) -> dict[str, Any]:
    return {"trials_per_row": trials, "seed": seed, "rows": rows}


def plot_rows(rows: list[dict[str, Any]], path: Path) -> None:
    """Success rate, mean time (p95 as a whisker) and mean peak force per strategy, one group per sample."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    samples = list(dict.fromkeys(r["sample"] for r in rows))
    strategies = list(dict.fromkeys(r["strategy"] for r in rows))
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    width = 0.8 / max(1, len(strategies))
    x = np.arange(len(samples))
    for k, s in enumerate(strategies):
        rr = [next(r for r in rows if r["sample"] == sm and r["strategy"] == s) for sm in samples]
        pos = x + (k - (len(strategies) - 1) / 2) * width
        axes[0].bar(pos, [100 * r["success_rate"] for r in rr], width, label=s)
        mean = np.array([r["mean_time_s"] for r in rr], dtype=float)
        p95 = np.array([r["p95_time_s"] for r in rr], dtype=float)
        # (equal times give a p95 a rounding below their mean: the whisker is never negative)
        above = np.maximum(0.0, np.nan_to_num(p95 - mean))
        axes[1].bar(pos, mean, width, yerr=[np.zeros_like(mean), above], capsize=2)
        axes[2].bar(pos, [r["mean_max_force_n"] for r in rr], width)
    for ax, title in zip(
        axes,
        ("success [%]", "insertion time [s] (bar: mean, whisker: p95)", "mean of the peak contact force [N]"),
        strict=True,
    ):
        ax.set_xticks(x, samples, rotation=15)
        ax.set_title(title)
        ax.grid(axis="y", alpha=0.3)
    axes[2].axhline(50.0, color="k", lw=0.8, ls="--")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(strategies), fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.93))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def format_rows(rows: list[dict[str, Any]]) -> list[str]:
    lines = [
        f"{'sample':20s} {'strategy':10s} {'success':>8s} {'mean t':>7s} {'p95 t':>7s} {'mean Fmax':>9s}"
    ]
    for r in rows:
        lines.append(
            f"{r['sample']:20s} {r['strategy']:10s} {100 * r['success_rate']:7.1f}% {r['mean_time_s']:6.2f}s "
            f"{r['p95_time_s']:6.2f}s {r['mean_max_force_n']:8.1f}N"
        )
    return lines


@dataclass(frozen=True)
class InsertionOptions:
    out: Path = out_option("insertion")
    trials: int = option(25, "Trials per strategy and sample.", minimum=1)
    seed: int = option(held_out("insertion"), "Campaign seed (trial i of every row gets the same seed).")
    workers: int = option(2, "Worker processes.", minimum=1)
    quick: bool = option(False, "3 trials per row: the same protocol, for tests.")

    @property
    def per_row(self) -> int:
        return 3 if self.quick else self.trials


BENCH = Bench(
    name="insertion",
    help="All insertion strategies on the same seeded trials, 0.21/0.10 mm clearance, with/without chamfer.",
    options=InsertionOptions,
    run=lambda o, tick: insertion_bench(o.out, o.per_row, o.seed, o.workers, progress=lambda: tick("trial")),
    tables=lambda s, _o: format_rows(s["rows"]),
    total=lambda o: o.per_row * len(PEGHOLE_VARIANTS) * len(STRATEGIES),
    headline=lambda s, _o: (
        "; ".join(f"{r['strategy']} on {r['sample']} {100 * r['success_rate']:.0f} %" for r in s["rows"])
        + f" ({s['trials_per_row']} trials a row, seed {s['seed']})"
    ),
)
