"""``jigless bench scaling``: the same campaign on 1 and 2 workers with each backend (local processes, Ray).

Every (backend, workers) pair runs the same ``--trials`` trials of the default assembly (the bundled sample,
baseline skills) from the bench seed; the bench checks that each run's trials equal the first run's, trial
for trial (everything but the wall time), and reports the wall time, the per-trial cost and the speed-up of 2
workers over 1 per backend. It also measures Ray's per-task overhead (``--overhead-tasks`` empty tasks on the
same instance) and, on paper, what a cluster of ``--cluster-cores`` cores would take for a campaign of
``--cluster-trials`` trials: the larger of the compute bound (trials / cores × (the per-trial cost on one core
+ the per-task overhead)) and the driver's bound (trials × the driver's submit-and-collect time per task).
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from jigless.bench.base import Bench, Progress, names_option, option, out_option
from jigless.bench.seeds import held_out

BACKEND_NAMES = ("process", "ray")


@dataclass(frozen=True)
class ScalingOptions:
    trials: int = option(
        12, "Trials per campaign (every backend × worker count runs the same ones).", minimum=2
    )
    seed: int = option(held_out("scaling"), "Campaign seed.")
    backends: str = option(",".join(BACKEND_NAMES), "Comma-separated backends to compare.")
    overhead_tasks: int = option(200, "Empty Ray tasks timed for the per-task overhead.", minimum=10)
    cluster_cores: int = option(1000, "Cores of the projected cluster.", minimum=1)
    cluster_trials: int = option(100_000, "Trials of the projected campaign.", minimum=1)
    out: Path = out_option("scaling")


def _backends(o: ScalingOptions) -> list[str]:
    return names_option(o.backends, BACKEND_NAMES, "backend")


def _total(o: ScalingOptions) -> int:
    return 2 * len(_backends(o))


def _ray_overhead(tasks: int) -> dict[str, float]:
    """Per-task cost of Ray on the running instance [s]: empty tasks two in flight (the driver's submit and
    collect), and all submitted at once (the throughput)."""
    import ray

    from jigless.runs.campaign import _call, map_trials

    list(map_trials(abs, list(range(20)), 2))  # warm the workers
    t0 = time.perf_counter()
    list(map_trials(abs, list(range(tasks)), 2))
    serial = (time.perf_counter() - t0) / tasks
    t0 = time.perf_counter()
    empty: Any = ray.remote(num_cpus=1)(_call)
    ray.get([empty.remote(abs, i) for i in range(tasks)])
    batch = (time.perf_counter() - t0) / tasks
    return {"per_task_in_order_s": serial, "per_task_batched_s": batch}


def scaling_bench(o: ScalingOptions, progress: Progress | None = None) -> dict[str, Any]:
    """Run the campaigns; returns the summary."""
    from jigless.runs.campaign import BACKEND_ENV, run_campaign
    from jigless.runs.trial import TrialConfig
    from jigless.samples import DEFAULT_SAMPLE, sample_path

    tick = progress or (lambda _what: None)
    names = _backends(o)
    cfg = TrialConfig(product_path=str(sample_path(DEFAULT_SAMPLE)))
    before = os.environ.get(BACKEND_ENV)
    runs: dict[str, dict[str, Any]] = {}
    reference: list[dict[str, Any]] | None = None
    overhead: dict[str, float] = {}
    try:
        for name in names:
            os.environ[BACKEND_ENV] = name
            if name == "ray":
                import ray

                if not ray.is_initialized():
                    ray.init(
                        num_cpus=2, include_dashboard=False, log_to_driver=False, configure_logging=False
                    )
            for workers in (1, 2):
                t0 = time.perf_counter()
                rows = [r.to_dict() for r in run_campaign(cfg, o.trials, o.seed, workers)]
                wall = time.perf_counter() - t0
                trial_wall = sum(r.pop("wall_s") for r in rows)
                reference = rows if reference is None else reference
                runs[f"{name}-{workers}"] = {
                    "backend": name,
                    "workers": workers,
                    "wall_s": wall,
                    "per_trial_s": wall / o.trials,
                    "trial_compute_s": trial_wall / o.trials,
                    "identical_to_first": rows == reference,
                    "completed": sum(bool(r["completed"]) for r in rows),
                }
                tick(f"{name} × {workers}")
            if name == "ray":
                overhead = _ray_overhead(o.overhead_tasks)
    finally:
        if before is None:
            os.environ.pop(BACKEND_ENV, None)
        else:
            os.environ[BACKEND_ENV] = before
    speedup = {n: runs[f"{n}-1"]["wall_s"] / runs[f"{n}-2"]["wall_s"] for n in names}
    per_trial = runs[f"{names[0]}-1"]["trial_compute_s"]
    projection: dict[str, Any] = {}
    if overhead:
        compute = math.ceil(o.cluster_trials / o.cluster_cores) * (per_trial + overhead["per_task_batched_s"])
        driver = o.cluster_trials * overhead["per_task_batched_s"]
        projection = {
            "cores": o.cluster_cores,
            "trials": o.cluster_trials,
            "compute_bound_s": compute,
            "driver_bound_s": driver,
            "wall_s": max(compute, driver),
            "one_core_s": o.cluster_trials * per_trial,
        }
    return {
        "trials": o.trials,
        "seed": o.seed,
        "runs": runs,
        "speedup_2_over_1": speedup,
        "identical": all(r["identical_to_first"] for r in runs.values()),
        "per_trial_compute_s": per_trial,
        "ray_overhead": overhead,
        "projection": projection,
        "options": {k: str(v) for k, v in asdict(o).items()},
    }


def tables(summary: dict[str, Any], _o: ScalingOptions) -> list[Any]:
    from rich.table import Table

    t = Table(
        title=f"One campaign of {summary['trials']} trials (seed {summary['seed']}) per backend × workers"
    )
    for col in (
        "backend",
        "workers",
        "wall \\[s]",
        "per trial \\[s]",
        "trial compute \\[s]",
        "same trials",
        "done",
    ):
        t.add_column(col, justify="right")
    for r in summary["runs"].values():
        t.add_row(
            r["backend"],
            str(r["workers"]),
            f"{r['wall_s']:.1f}",
            f"{r['per_trial_s']:.2f}",
            f"{r['trial_compute_s']:.2f}",
            "yes" if r["identical_to_first"] else "NO",
            f"{r['completed']} / {summary['trials']}",
        )
    out: list[Any] = [t]
    s = Table(title="Speed-up of 2 workers over 1")
    s.add_column("backend")
    s.add_column("speed-up", justify="right")
    for name, v in summary["speedup_2_over_1"].items():
        s.add_row(name, f"{v:.2f}×")
    out.append(s)
    p, ov = summary.get("projection") or {}, summary.get("ray_overhead") or {}
    if p:
        c = Table(title=f"On paper: {p['trials']} trials on {p['cores']} cores with Ray")
        c.add_column("measure")
        c.add_column("value", justify="right")
        c.add_row(
            "Ray per-task overhead, in order / batched \\[ms]",
            (f"{1e3 * ov['per_task_in_order_s']:.2f} / {1e3 * ov['per_task_batched_s']:.2f}"),
        )
        c.add_row("one trial on one core \\[s]", f"{summary['per_trial_compute_s']:.2f}")
        c.add_row("compute bound \\[min]", f"{p['compute_bound_s'] / 60:.1f}")
        c.add_row("driver bound \\[min]", f"{p['driver_bound_s'] / 60:.1f}")
        c.add_row(
            "projected wall \\[min] (one core: \\[h])",
            f"{p['wall_s'] / 60:.1f} ({p['one_core_s'] / 3600:.0f})",
        )
        out.append(c)
    return out


def headline(summary: dict[str, Any], _o: ScalingOptions) -> str:
    sp = ", ".join(f"{n} {v:.2f}×" for n, v in summary["speedup_2_over_1"].items())
    same = "identical trials on every backend" if summary["identical"] else "TRIALS DIFFER between runs"
    p = summary.get("projection") or {}
    tail = f"; {p['trials']} trials on {p['cores']} cores ≈ {p['wall_s'] / 60:.0f} min on paper" if p else ""
    return f"2 workers over 1: {sp}; {same}{tail}"


BENCH = Bench(
    name="scaling",
    help="One campaign on 1 and 2 workers with each backend (processes, Ray): speed-ups, identity, on paper.",
    options=ScalingOptions,
    run=scaling_bench,
    tables=tables,
    total=_total,
    headline=headline,
)
