"""`jigless bench seed000`: the protocol of seed 000 §IV.C–D with the shipped (or given) weights.

1. Table I: the STN's RMSE of scaling, Δx and Δy [px] on 5 000 transformed copies of the reference
   heightmaps, as `jigless bench stn` measures it: on continuous draws from the test stream of
   ``--seed`` (no image a training image; ``stn_rmse_*``), beside the training set's own images
   (``train_stn_rmse_*``) and the paper's protocol — grid draws, 93 % of them training images
   (``paper_protocol_stn_rmse_*``, the set `jigless train stn` tests on).
2. Table II: 50 seeded assembly trials per product (stack4-plastic, stack4-metal), the target — the base,
   once placed — displaced by up to 5 cm in 80 % of the trials, with the learned skills (grasp, place, STN
   compensation), models trained on the plastic product only. Grasp success per part, place & insert success
   per joint, completion.
3. Ablations on the same seeded trials: the learned skills without the STN; both with the paper's straight
   insertion instead of the stall search (what each of the two buys); the CAD-guided baseline.
4. Figure 8 (:mod:`jigless.bench.figure8`, also its own bench, `jigless bench figure8`): real
   place-training runs, three seeds per setting, and their mean success-rate curves; plus the learning
   curves of the shipped grasp and place models.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from jigless.bench.base import Bench, Progress, option, out_option, pct
from jigless.bench.figure8 import FIGURE8_SETTINGS, figure8, figure8_lines, plot_success_curves
from jigless.bench.seed000_plots import plot_aim_errors, plot_completion
from jigless.bench.seeds import held_out
from jigless.runs.campaign import append_jsonl, run_campaign, summarize, write_json
from jigless.runs.replay import register
from jigless.runs.trial import TrialConfig, TrialResult, load
from jigless.samples import sample_path

PAPER = {
    "completion_rate_plastic": 0.96,
    "completion_rate_metal": 0.94,
    "stn_rmse_scale": 0.0149,
    "stn_rmse_dx_px": 0.672,
    "stn_rmse_dy_px": 0.606,
}
PRODUCTS = ("stack4-plastic", "stack4-metal")
SKILL_SETS = ("learned", "learned-no-stn", "learned-no-search", "learned-no-stn-no-search", "baseline")
TABLE2_SETS = ("learned", "learned-no-stn", "baseline")
"""The skill sets in Table II's cells; every set is in the completion ablation."""


def stn_table(test_size: int, seed: int) -> dict[str, Any]:
    """Table I: the shipped STN on stack4-plastic's reference views, as `jigless bench stn --test-seed SEED`
    measures it — ``stn_rmse_*`` on ``test_size`` continuous draws from the test stream of ``seed``
    (disjoint from the training set), ``train_stn_rmse_*`` on the training set's first images and
    ``paper_protocol_stn_rmse_*`` on the paper's grid draws."""
    from jigless.bench.stn import stn_summary

    return stn_summary(test_size, seed)


def _campaign(
    product: str, skills: str, trials: int, seed: int, workers: int, record: Path, tick: Callable[[], None]
) -> list[TrialResult]:
    cfg = TrialConfig(product_path=str(sample_path(product)), skills=skills)
    key = register(record.parent, "assembly", cfg.to_dict())  # `jigless replay` re-runs any of them
    results = []
    for r in run_campaign(cfg, trials, seed, workers):
        results.append(r)
        append_jsonl(record, {"product": product, "skills": skills, "replay": key, **r.to_dict()})
        tick()
    return results


def _table2(results: list[TrialResult], product: str) -> dict[str, Any]:
    _product, plan = load(str(sample_path(product)))
    joints = [(s.part, s.joint.receiving) for s in plan.steps]
    s = summarize(results, [st.part for st in plan.steps], joints)
    s["completion_rate_displaced"] = completion_rate(results, displaced=True)
    s["displaced_trials"] = sum(_displaced(r) for r in results)
    s["aim_error_mm"] = aim_stats(results)
    return s


def _displaced(r: TrialResult) -> bool:
    return r.displacement_m != (0.0, 0.0)


def completion_rate(results: list[TrialResult], displaced: bool = False) -> float | None:
    """Share of ``results`` (with ``displaced``, of those whose target was displaced) that completed;
    None where there are none."""
    rs = [r for r in results if _displaced(r)] if displaced else results
    return sum(r.completed for r in rs) / len(rs) if rs else None


def aim_errors(results: list[TrialResult]) -> list[tuple[float, float]]:
    """(target displacement [m], aim error [m]) of every place that reported an aim (non-base steps)."""
    return [
        (float(np.hypot(*r.displacement_m)), o.aim_error_m)
        for r in results
        for o in r.steps
        if o.aim_error_m is not None
    ]


def aim_stats(results: list[TrialResult]) -> dict[str, float | int | None]:
    """Median, 95th percentile and largest aim error [mm] over the places of ``results`` (None: no aims)."""
    e = np.array([a for _d, a in aim_errors(results)]) * 1e3
    if not len(e):
        return {"places": 0, "median": None, "p95": None, "max": None}
    return {
        "places": len(e),
        "median": float(np.median(e)),
        "p95": float(np.percentile(e, 95)),
        "max": float(e.max()),
    }


def shipped_training(weights: Path) -> dict[str, Any]:
    """Training time and greedy test figures of the shipped grasp and place models (their metrics files)."""
    res: dict[str, Any] = {}
    for kind in ("grasp", "place"):
        m = weights / f"{kind}.metrics.json"
        if m.exists():
            blob = json.loads(m.read_text())
            res[kind] = {
                k: blob.get(k) for k in ("episodes", "train_s", "eval_success_rate", "eval_mean_reward")
            }
    return res


def seed000_bench(
    out: Path,
    trials: int = 50,
    seed: int = 0,
    workers: int = 2,
    stn_test_size: int = 5000,
    figure8_episodes: int = 250,
    progress: Callable[[str], None] | None = None,
    figure8_seeds: int = 3,
) -> dict[str, Any]:
    """Run the protocol into ``out``; returns (and writes as ``summary.json``) its figures."""
    from jigless.skills.learned import weights_file

    out.mkdir(parents=True, exist_ok=True)
    weights = weights_file("stn.pt").parent
    for name in ("grasp.pt", "place.pt"):
        weights_file(name)  # a missing weight file is one clear error before any work

    def tick(what: str) -> Callable[[], None]:
        return lambda: progress(what) if progress else None

    t0 = time.perf_counter()
    table1 = stn_table(stn_test_size, seed)
    tick("stn")()
    record = out / "trials.jsonl"
    record.write_text("")
    per: dict[str, dict[str, list[TrialResult]]] = {}
    for skills in SKILL_SETS:
        per[skills] = {p: _campaign(p, skills, trials, seed, workers, record, tick(skills)) for p in PRODUCTS}
    table2 = {s: {p: _table2(per[s][p], p) for p in PRODUCTS} for s in SKILL_SETS}

    def pooled(skills: str, displaced: bool = False) -> float:
        return completion_rate([r for p in PRODUCTS for r in per[skills][p]], displaced) or 0.0

    fig8 = (
        figure8(out / "figure8", figure8_episodes, seed, workers, tick("figure8"), figure8_seeds)
        if figure8_episodes
        else {}
    )
    plot_success_curves(
        {k: weights / f"{k}.episodes.csv" for k in ("grasp", "place")}, out / "shipped_learning_curves.png"
    )
    plot_completion(table2, out / "completion.png")
    plot_aim_errors(
        {k: aim_errors([r for p in PRODUCTS for r in per[k][p]]) for k in TABLE2_SETS}, out / "aim_error.png"
    )
    summary = {
        "trials_per_product": trials,
        "seed": seed,
        "completion_rate_plastic": table2["learned"][PRODUCTS[0]]["completion_rate"],
        "completion_rate_metal": table2["learned"][PRODUCTS[1]]["completion_rate"],
        "completion_rate_no_stn": pooled("learned-no-stn"),
        "completion_rate_baseline": pooled("baseline"),
        "completion_rate_learned": pooled("learned"),
        "completion_rate_no_search": pooled("learned-no-search"),
        "completion_rate_no_stn_no_search": pooled("learned-no-stn-no-search"),
        "completion_rate_displaced": {s: pooled(s, displaced=True) for s in SKILL_SETS},
        **{
            f"aim_{stat}_mm_{key}_{p.split('-')[1]}": table2[skills][p]["aim_error_mm"][stat]
            for stat in ("p95", "median")
            for key, skills in (
                ("learned", "learned"),
                ("no_stn", "learned-no-stn"),
                ("baseline", "baseline"),
            )
            for p in PRODUCTS
        },
        **{k: v for k, v in table1.items() if "stn_rmse_" in k},
        "stn_test_size": stn_test_size,
        "stn_test_seed": table1["test_seed"],
        "stn_table": {k: v for k, v in table1.items() if "stn_rmse_" not in k},
        "table2": table2,
        "figure8": fig8,
        "shipped_training": shipped_training(weights),
        "weights": str(weights),
        "wall_s": time.perf_counter() - t0,
        "workers": workers,
        "paper": PAPER,
        "cpu_count": os.cpu_count(),
    }
    write_json(out / "summary.json", summary)
    return summary


@dataclass(frozen=True)
class Seed000Options:
    out: Path = out_option("seed000")
    trials: int = option(50, "Assembly trials per product and skill set.", minimum=1)
    seed: int = option(
        held_out("seed000"),
        "Seed of Table I's test draws, the campaigns and the Figure 8 trainings (SEED, SEED+1, …).",
    )
    workers: int = option(2, "Worker processes.", minimum=1)
    figure8_episodes: int = option(250, "Episodes of each Figure 8 place-training run (0: skip).", minimum=0)
    figure8_seeds: int = option(
        3, "Figure 8 place-training runs per setting (seeds SEED, SEED+1, …).", minimum=1
    )
    quick: bool = option(False, "A reduced run of the same protocol, for tests.")

    def effective(self) -> Seed000Options:
        """The options the run uses (--quick: 2 trials, Figure 8 runs of 4 episodes × 2 seeds)."""
        return replace(self, trials=2, figure8_episodes=4, figure8_seeds=2) if self.quick else self

    @property
    def stn_test_size(self) -> int:
        return 200 if self.quick else 5000


def _run(o: Seed000Options, progress: Progress) -> dict[str, Any]:
    e = o.effective()
    return seed000_bench(
        e.out,
        e.trials,
        e.seed,
        e.workers,
        e.stn_test_size,
        e.figure8_episodes,
        progress=progress,
        figure8_seeds=e.figure8_seeds,
    )


def _total(o: Seed000Options) -> int:
    e = o.effective()
    n_fig8 = len(FIGURE8_SETTINGS) * e.figure8_seeds if e.figure8_episodes else 0
    return 1 + e.trials * len(PRODUCTS) * len(SKILL_SETS) + n_fig8


def _tables(summary: dict[str, Any], o: Seed000Options) -> list[Any]:
    from rich.table import Table

    trials = o.effective().trials
    from jigless.bench.stn import describe, table_one

    n1 = summary["stn_test_size"]
    t1 = table_one(summary, f"Table I: STN RMSE on {n1} images per set (paper in brackets)")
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

    def completion(s: str, p: str) -> str:
        return f"{pct(tab[s][p]['completion_rate'])} | {pct(tab[s][p]['completion_rate_displaced'])}"

    def aim(s: str, p: str) -> str:
        a = tab[s][p]["aim_error_mm"]
        return "-" if a["median"] is None else f"{a['median']:.2f} | {a['p95']:.2f}"

    out: list[Any] = [
        t1,
        describe(summary["stn_table"]),
        t2,
        _per_set_table(
            "Ablation: completion [%] on the same seeded trials (all | target displaced)",
            SKILL_SETS,
            completion,
        ),
        _per_set_table(
            "Aim error of the places \\[mm] before any search: median | 95th percentile", TABLE2_SETS, aim
        ),
    ]
    out.extend(figure8_lines(summary["figure8"]))
    for kind, m in summary["shipped_training"].items():
        out.append(
            f"shipped {kind} model: {m['episodes']} episodes, trained in {m['train_s']:.0f} s; "
            f"greedy test success {pct(m['eval_success_rate'])}"
        )
    return out


def _per_set_table(title: str, sets: tuple[str, ...], cell: Callable[[str, str], str]) -> Any:
    """A row per skill set, a column per product, ``cell(set, product)`` in each."""
    from rich.table import Table

    t = Table(title=title)
    t.add_column("skill set")
    for p in PRODUCTS:
        t.add_column(p, justify="right")
    for s in sets:
        t.add_row(s, *(cell(s, p) for p in PRODUCTS))
    return t


def _headline(s: dict[str, Any], o: Seed000Options) -> str:
    return (
        f"completion learned {pct(s['completion_rate_plastic'])} plastic / "
        f"{pct(s['completion_rate_metal'])} metal (paper 96 / 94 %), without the STN "
        f"{pct(s['completion_rate_no_stn'])}, CAD baseline {pct(s['completion_rate_baseline'])}; STN RMSE "
        f"{s['stn_rmse_scale']:.4f} / {s['stn_rmse_dx_px']:.3f} px / {s['stn_rmse_dy_px']:.3f} px; "
        f"seed {o.seed}"
    )


BENCH = Bench(
    name="seed000",
    help="Seed 000 §IV: Table I (STN), Table II (learned skills on both products), ablations, Figure 8.",
    options=Seed000Options,
    run=_run,
    tables=_tables,
    total=_total,
    headline=_headline,
)
