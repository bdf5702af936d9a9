"""`jigless bench seed001`: the protocol of seed 001 §5 on the precision cell.

1. The grasp choice is learned (equations 7–10) by Q-learning over the grasp candidates.
2. 50 seeded trials of the jamming-state strategy with the learned grasp, each with a random centre-distance
   deviation (0–15 mm) and shaft angle (≤ 8°): success rate (a trial fails if the contact force exceeds
   50 N), mean completion time, mean of the maximum contact force, and the Figure 8 picture.
3. The efficiency comparison: the same seeded assemblies (500 by default) with the learned grasp, the
   torque-minimising grasp and a naive grasp (the shaft's free end); total times and the fraction saved.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from jigless.bench.insertion import run_trials
from jigless.learning.grasp_q import GraspQRun, train_grasp_q
from jigless.runs.campaign import write_json
from jigless.runs.insertion import InsertionResult, InsertionTrialConfig, shaft_hole
from jigless.samples import sample_path
from jigless.skills.grasp_choice import naive_grasp, torque_minimising_grasp

PAPER = {
    "success_rate": 0.96,
    "mean_completion_time_s": 15.1,
    "mean_max_force_n": 14.8,
    "efficiency_gain": 0.159,
}


def seed001_bench(
    out: Path,
    sample: str = "peghole-c021",
    trials: int = 50,
    assemblies: int = 500,
    q_run: GraspQRun | None = None,
    seed: int = 1,
    workers: int = 2,
    progress: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the protocol into ``out``; returns (and writes as ``summary.json``) its figures."""
    out.mkdir(parents=True, exist_ok=True)
    path = str(sample_path(sample))
    base = InsertionTrialConfig(path, strategy="jamming")
    sh = shaft_hole(path)
    q_run = q_run or GraspQRun()

    def tick(what: str) -> Callable[[], None]:
        return lambda: progress(what) if progress else None

    q, cands, history = train_grasp_q(base, q_run, workers, lambda _e, _q: tick("learn")())
    _write_csv(out / "grasp_learning.csv", history)
    learned = cands[q.choose(np.random.default_rng(0), greedy=True)]
    tmin = torque_minimising_grasp(sh, q_run.candidates)
    naive = naive_grasp(sh, q_run.candidates)
    record = out / "trials.jsonl"
    record.unlink(missing_ok=True)
    main = run_trials(
        replace(base, grasp_from_bottom_m=learned.grasp_from_bottom_m),
        trials,
        seed,
        workers,
        record,
        {"phase": "main"},
        tick("trials"),
    )
    totals: dict[str, float] = {}
    grasp_of = {"learned": learned, "torque_min": tmin, "naive": naive}
    eff: dict[str, list[InsertionResult]] = {}
    for name, cand in grasp_of.items():
        eff[name] = run_trials(
            replace(base, grasp_from_bottom_m=cand.grasp_from_bottom_m),
            assemblies,
            seed + 1,
            workers,
            record,
            {"phase": f"efficiency-{name}"},
            tick(f"efficiency-{name}"),
        )
        totals[name] = assembly_time(eff[name])
    ok = [r for r in main if r.success]
    summary = {
        "sample": sample,
        "trials": trials,
        "success_rate": len(ok) / trials,
        "mean_completion_time_s": float(np.mean([r.time_s for r in ok])) if ok else math.nan,
        "mean_max_force_n": float(np.mean([r.max_force_n for r in main])),
        "aborted_rate": sum(r.aborted for r in main) / trials,
        "grasp_learned_m": learned.grasp_from_bottom_m,
        "grasp_torque_min_m": tmin.grasp_from_bottom_m,
        "grasp_naive_m": naive.grasp_from_bottom_m,
        "q_values": q.q.round(4).tolist(),
        "grasp_candidates_m": [c.grasp_from_bottom_m for c in cands],
        "assemblies": assemblies,
        "total_time_h": {k: v / 3600.0 for k, v in totals.items()},
        "efficiency_gain": 1.0 - totals["learned"] / totals["naive"],
        "efficiency_gain_torque_min": 1.0 - totals["torque_min"] / totals["naive"],
        "efficiency_success_rate": {k: sum(r.success for r in v) / assemblies for k, v in eff.items()},
        "paper": PAPER,
    }
    write_json(out / "summary.json", summary)
    plot_figure8(main, out / "figure8.png")
    plot_learning(history, out / "grasp_learning.png", [c.grasp_from_bottom_m for c in cands])
    return summary


def assembly_time(results: list[InsertionResult]) -> float:
    """Total time [s] of a series of assemblies: every attempt's duration, failures included."""
    return float(sum(r.time_s for r in results))


def _write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    if not rows:
        return
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)


def plot_figure8(results: list[InsertionResult], path: Path) -> None:
    """Seed 001 Figure 8: success and failure over centre-distance deviation × shaft angle."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for ok, color, marker, label in ((True, "tab:green", "o", "success"), (False, "tab:red", "x", "failure")):
        rr = [r for r in results if r.success == ok]
        xs = [1e3 * r.deviation_m for r in rr]
        ax.scatter(xs, [r.angle_deg for r in rr], c=color, marker=marker, label=f"{label} ({len(rr)})")
    ax.set_xlabel("centre-distance deviation [mm]")
    ax.set_ylabel("shaft angle [deg]")
    ax.set_title("insertion outcome over the initial conditions (seed 001 Fig. 8)")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_learning(history: list[dict[str, Any]], path: Path, cands: list[float]) -> None:
    """Reward (moving mean) and the Q-value of every grasp candidate over the training episodes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not history:
        return
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    r = np.array([h["reward"] for h in history])
    k = max(1, min(10, len(r)))
    a.plot(np.convolve(r, np.ones(k) / k, mode="valid"))
    a.set_xlabel("episode")
    a.set_ylabel(f"reward (mean of {k})")
    qs = np.array([h["q"] for h in history])
    for j, g in enumerate(cands):
        b.plot(qs[:, j], label=f"grasp {1e3 * g:.1f} mm")
    b.set_xlabel("episode")
    b.set_ylabel("Q")
    b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
