"""``jigless bench cycle-time``: the same campaign under each motion profile of the Cell, per skill set.

Every (skill set, motion profile) pair runs the same ``--trials`` trials of the bundled sample from the bench
seed (the same draws of feeders and displacement); the bench reports completion, the mean simulated cycle
time, where it goes (per phase and per step: the Cell's timeline) and the wall time per trial, and the ratio
of the time-optimal profile's cycle to the quintic one's in the same run. ``quintic`` is the Cell's first
profile (quintic blends at 1.2 rad/s, every move settled to 5e-5 rad, pushes run to their timeouts, free
lifts at 0.25 m/s); ``time_optimal`` the default (``jigless.sim.joint_servo``).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from jigless.bench.base import Bench, Progress, names_option, option, out_option
from jigless.bench.seeds import held_out
from jigless.runs.campaign import append_jsonl
from jigless.sim.config import MOTIONS, profile_control


@dataclass(frozen=True)
class CycleTimeOptions:
    trials: int = option(50, "Trials per skill set and motion profile.", minimum=1)
    seed: int = option(held_out("cycle-time"), "Campaign seed.")
    skills: str = option("baseline,learned", "Comma-separated skill sets.")
    motions: str = option(",".join(reversed(MOTIONS)), "Comma-separated motion profiles to compare.")
    product: str = option("stack4-plastic", "Bundled sample product.")
    workers: int = option(1, "Worker processes.", minimum=1)
    out: Path = out_option("cycle-time")


def _settings(o: CycleTimeOptions) -> list[tuple[str, str]]:
    from jigless.skills.registry import SKILL_SETS

    skills = names_option(o.skills, list(SKILL_SETS), "skill set")
    return [(s, m) for s in skills for m in names_option(o.motions, MOTIONS, "motion profile")]


def _total(o: CycleTimeOptions) -> int:
    return o.trials * len(_settings(o))


def _setting_summary(rows: list[dict[str, Any]]) -> dict[str, Any]:
    done = [r for r in rows if r["completed"]]
    phases: dict[str, float] = defaultdict(float)
    steps: dict[str, list[float]] = defaultdict(list)
    for r in done:
        for st in r["steps"]:
            steps[st["part"]].append(st["duration_s"])
            for name, start, end in st["phases"]:
                phases[name] += end - start
    n = max(1, len(done))
    return {
        "trials": len(rows),
        "completed": len(done),
        "completion_rate": len(done) / len(rows),
        "mean_cycle_s": float(np.mean([r["cycle_time_s"] for r in done])) if done else None,
        "max_cycle_s": float(np.max([r["cycle_time_s"] for r in done])) if done else None,
        "phase_mean_s": dict(sorted(((k, v / n) for k, v in phases.items()), key=lambda kv: -kv[1])),
        "step_mean_s": {k: float(np.mean(v)) for k, v in steps.items()},
        "wall_per_trial_s": float(np.mean([r["wall_s"] for r in rows])),
        "realtime_factor": float(sum(r["cycle_time_s"] for r in rows) / sum(r["wall_s"] for r in rows)),
    }


def plot_phase_bars(phases: dict[str, dict[str, float]], path: Path, title: str) -> None:
    """One horizontal bar per setting, stacked by phase (mean seconds of a completed trial)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(dict.fromkeys(p for v in phases.values() for p in v))
    colours = plt.get_cmap("tab10")
    fig, ax = plt.subplots(figsize=(9, 0.7 * len(phases) + 1.6))
    for row, per in enumerate(phases.values()):
        left = 0.0
        for k, name in enumerate(names):
            width = per.get(name, 0.0)
            ax.barh(row, width, left=left, color=colours(k % 10), label=name if row == 0 else None)
            left += width
    ax.set_yticks(range(len(phases)), [k.replace("/", " · ") for k in phases])
    ax.invert_yaxis()
    ax.set_xlabel("simulated time [s]")
    ax.set_title(title)
    ax.legend(ncol=min(4, len(names)), fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def cycle_time_bench(o: CycleTimeOptions, progress: Progress | None = None) -> dict[str, Any]:
    """Run every setting's campaign; returns the summary (and writes trials.jsonl, the figure)."""
    from jigless.runs.campaign import run_campaign
    from jigless.runs.replay import register
    from jigless.runs.trial import TrialConfig
    from jigless.samples import sample_path
    from jigless.sim.config import CellConfig

    tick = progress or (lambda _what: None)
    settings = _settings(o)
    o.out.mkdir(parents=True, exist_ok=True)
    record = o.out / "trials.jsonl"
    record.write_text("")
    runs: dict[str, dict[str, Any]] = {}
    for skills, motion in settings:
        cfg = TrialConfig(
            product_path=str(sample_path(o.product)),
            skills=skills,
            cell=CellConfig(control=profile_control(motion)),
        )
        key = register(o.out, "assembly", cfg.to_dict())  # `jigless replay` re-runs any of them
        rows = []
        for r in run_campaign(cfg, o.trials, o.seed, o.workers):
            row = r.to_dict()
            rows.append(row)
            append_jsonl(record, {"skills": skills, "motion": motion, "replay": key, **row})
            tick(f"{skills} · {motion}")
        runs[f"{skills}/{motion}"] = {"skills": skills, "motion": motion, **_setting_summary(rows)}
    ratios = {}
    for skills in dict.fromkeys(s for s, _m in settings):
        fast, slow = runs.get(f"{skills}/time_optimal"), runs.get(f"{skills}/quintic")
        if fast and slow and fast["mean_cycle_s"] and slow["mean_cycle_s"]:
            ratios[skills] = {
                "cycle_time_optimal_over_quintic": fast["mean_cycle_s"] / slow["mean_cycle_s"],
                "wall_time_optimal_over_quintic": fast["wall_per_trial_s"] / slow["wall_per_trial_s"],
            }
    plot_phase_bars(
        {k: v["phase_mean_s"] for k, v in runs.items()},
        o.out / "cycle_phases.png",
        f"{o.product}: mean time per phase of a completed trial (seed {o.seed})",
    )
    return {
        "product": o.product,
        "trials": o.trials,
        "seed": o.seed,
        "runs": runs,
        "ratios": ratios,
        "options": {k: str(v) for k, v in asdict(o).items()},
    }


def tables(summary: dict[str, Any], _o: CycleTimeOptions) -> list[Any]:
    from rich.table import Table

    t = Table(
        title=f"{summary['product']}: {summary['trials']} trials (seed {summary['seed']}) per skill set and "
        "motion profile"
    )
    for col in (
        "skills",
        "motion",
        "completed",
        "mean cycle \\[s]",
        "max \\[s]",
        "wall/trial \\[s]",
        "× realtime",
    ):
        t.add_column(col, justify="right")
    phases: list[str] = []
    for r in summary["runs"].values():
        t.add_row(
            r["skills"],
            r["motion"],
            f"{r['completed']} / {r['trials']}",
            "-" if r["mean_cycle_s"] is None else f"{r['mean_cycle_s']:.1f}",
            "-" if r["max_cycle_s"] is None else f"{r['max_cycle_s']:.1f}",
            f"{r['wall_per_trial_s']:.2f}",
            f"{r['realtime_factor']:.1f}",
        )
        phases += [p for p in r["phase_mean_s"] if p not in phases]
    p = Table(title="Mean time per phase of a completed trial \\[s]")
    p.add_column("skills · motion")
    for name in phases:
        p.add_column(name, justify="right")
    for r in summary["runs"].values():
        p.add_row(f"{r['skills']} · {r['motion']}", *(f"{r['phase_mean_s'].get(n, 0.0):.2f}" for n in phases))
    out: list[Any] = [t, p]
    if summary["ratios"]:
        q = Table(title="Time-optimal over quintic, same trials")
        q.add_column("skills")
        q.add_column("cycle", justify="right")
        q.add_column("wall", justify="right")
        for skills, v in summary["ratios"].items():
            q.add_row(
                skills,
                f"{v['cycle_time_optimal_over_quintic']:.2f}",
                f"{v['wall_time_optimal_over_quintic']:.2f}",
            )
        out.append(q)
    return out


def headline(summary: dict[str, Any], _o: CycleTimeOptions) -> str:
    parts = []
    for r in summary["runs"].values():
        if r["motion"] == "time_optimal" and r["mean_cycle_s"] is not None:
            parts.append(
                f"{r['skills']} {r['mean_cycle_s']:.1f} s ({100 * r['completion_rate']:.0f} % completed)"
            )
    ratio = ", ".join(
        f"{k} ×{v['cycle_time_optimal_over_quintic']:.2f}" for k, v in summary["ratios"].items()
    )
    return (
        f"mean stack4 cycle with time-optimal motion: {'; '.join(parts)}; over the quintic profile: {ratio}"
    )


BENCH = Bench(
    name="cycle-time",
    help="Cycle time per motion profile and skill set: completion, mean cycle, per phase, wall time.",
    options=CycleTimeOptions,
    run=cycle_time_bench,
    tables=tables,
    total=_total,
    headline=headline,
)
