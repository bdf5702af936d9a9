"""``jigless bench seed003``: seed 003's online self-supervised in-hand error correction, one production run.

The run directory holds the SQLite store (``samples.sqlite``, one row per cycle), the bench's ground truth
(``trials.jsonl``, a line per cycle, which ``jigless replay RUN_DIR --trial K`` re-runs), ``summary.json``,
Figure 11 (cycle time in 5-cycle groups, pick and assembly), Figure 12 (the decision per cycle) and the map
of the in-hand error over the pick area before correction.

Cycle times are simulated (robot motion, settling and exposure, the search); the trainer's wall time is
reported apart (``train_wall_s``) and never enters a cycle.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from jigless.bench.base import Bench, Progress, measures_table, option, out_option, pct
from jigless.bench.seeds import held_out
from jigless.errors import ConfigError
from jigless.learning.inhand_transfer import OFFSET_SUFFIX
from jigless.runs.inhand_run import InhandRun
from jigless.runs.inhand_setup import InhandRunConfig
from jigless.skills.inhand_correction import Thresholds

GROUP = 5
"""Cycles per group of Figure 11 (the paper's)."""


@dataclass(frozen=True)
class Seed003Options:
    cycles: int = option(100, "Production cycles.", minimum=1)
    seed: int = option(
        held_out("seed003"), "Seed of the wheels' places, the robot's mastering and the noise."
    )
    drift_at: int = option(-1, "Cycle at which the drift happens (-1: none).", minimum=-1)
    drift: str = option(
        "camera", "What drifts: camera (mount knocked 1°, 1 mm) or station (moved 0.5 mm along the fingers)."
    )
    mastering_deg: float = option(0.05, "The robot's mastering offsets, σ per joint [deg].", minimum=0)
    datadrift_mm: float = option(15.0, "T_datadrift [mm] (the paper: the wheel's radius).", minimum=0)
    r2_min: float = option(0.9, "T_R², the least cross-validated R² on each axis (the paper: 0.9).")
    mae_max_mm: float = option(
        0.1, "T_MAE, the largest cross-validated MAE on each axis [mm] (the paper: 0.1)."
    )
    r2_axes: str = option(
        "xy", "Axes whose R² T_score asks: xy (the paper), y (the fingers' axis only) or none (T_MAE alone)."
    )
    transfer: bool = option(
        True,
        "After a drift, deploy the old model plus an offset fit to the new samples while it meets T_score "
        "(--no-transfer: the paper's way, a model of the new samples alone).",
    )
    wait_for_training: bool = option(False, "Let each cycle wait for its training (reproducible runs).")
    resume: str = option("", "Continue the killed run whose store is this file (its folder is the run).")
    out: Path = out_option("seed003")

    def __post_init__(self) -> None:
        if self.r2_axes not in ("xy", "y", "none"):
            raise ConfigError(f"r2_axes must be 'xy', 'y' or 'none', got {self.r2_axes!r}")
        if self.drift not in ("camera", "station"):
            raise ConfigError(f"drift must be 'camera' or 'station', got {self.drift!r}")
        if self.drift_at >= self.cycles:
            raise ConfigError(f"drift_at {self.drift_at} is past the last cycle ({self.cycles - 1})")
        if self.resume and not Path(self.resume).is_file():
            raise ConfigError(f"cannot resume {self.resume}: no such file")
        run_config(self)  # thresholds and the run's settings: one error line before any work


def run_config(o: Seed003Options) -> InhandRunConfig:
    return InhandRunConfig(
        cycles=o.cycles,
        seed=o.seed,
        drift_at=None if o.drift_at < 0 else o.drift_at,
        drift=o.drift,  # type: ignore[arg-type]
        mastering_sigma_deg=o.mastering_deg,
        thresholds=Thresholds(
            r2_min=o.r2_min,
            mae_max_m=1e-3 * o.mae_max_mm,
            datadrift_m=1e-3 * o.datadrift_mm,
            r2_axes=() if o.r2_axes == "none" else tuple(o.r2_axes),
        ),
        transfer=o.transfer,
        wait_for_training=o.wait_for_training,
    )


def seed003_bench(o: Seed003Options, progress: Progress | None = None) -> dict[str, Any]:
    out = Path(o.resume).parent if o.resume else o.out
    config = run_config(o)
    if o.resume:
        saved = json.loads((out / "config.json").read_text())
        if saved != json.loads(json.dumps(config.to_dict())):
            raise ConfigError(f"{out}/config.json differs from these options: resume with the same options")
    run = InhandRun(config, out, resume=bool(o.resume))
    (out / "config.json").write_text(json.dumps(config.to_dict(), indent=1))

    def tick(row: Any, _truth: Any, model: Any) -> None:
        if progress is not None:
            score = "" if model is None else f" R² {min(s.r2 for s in model.scores):.2f}"
            progress(f"cycle {row.cycle} {row.branch} {row.cycle_s:.1f} s{score}")

    try:
        if progress is not None:
            for _ in range(run.store.next_cycle):
                progress("resumed")
        run.run(tick)
        run.finish()
        summary = _summary(run, config)
    finally:
        run.close()
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    from jigless.bench.seed003_plots import plots

    plots(out, summary)
    return summary


def _summary(run: InhandRun, config: InhandRunConfig) -> dict[str, Any]:
    rows = run.store.rows()
    truth = [json.loads(ln) for ln in run.truth_path.read_text().splitlines() if ln]
    n = len(rows)
    times = np.array([r.cycle_s for r in rows])
    first5, last5 = float(times[:GROUP].mean()), float(times[-GROUP:].mean())
    deployed = [int(r.cycle or 0) for r in rows if r.decision == "deploy"]
    models = run.store.model_rows()
    adapted = {int(str(m["model_id"])) for m in models if str(m["name_y"]).endswith(OFFSET_SUFFIX)}
    latest = run.store.latest_model()
    model = latest[1] if latest else None
    # the in-hand error before correction: along the fingers, where a grasp at P̂ would have left the wheel
    along = np.abs(np.array([t["inhand_at_p_hat_m"] for t in truth], dtype=float))
    along = along[np.isfinite(along)]
    clearance = 0.5 * (run.setup.plan.bore_d_m - run.setup.plan.stub_d_m)
    seated = [bool(t["seated"]) for t in truth]
    residual = _deployed_residual(rows, truth)
    summary: dict[str, Any] = {
        "cycles": n,
        "seed": config.seed,
        "cycle_time_first5_s": round(first5, 3),
        "cycle_time_last5_s": round(last5, 3),
        "cycle_time_reduction": round(1.0 - last5 / first5, 4),
        "pick_time_first5_s": round(float(np.mean([r.pick_s for r in rows[:GROUP]])), 3),
        "pick_time_last5_s": round(float(np.mean([r.pick_s for r in rows[-GROUP:]])), 3),
        "assembly_time_first5_s": round(float(np.mean([r.assembly_s for r in rows[:GROUP]])), 3),
        "assembly_time_last5_s": round(float(np.mean([r.assembly_s for r in rows[-GROUP:]])), 3),
        "success_rate": round(float(np.mean(seated)), 4),
        "claimed_rate": round(float(np.mean([r.outcome == "ok" for r in rows])), 4),
        "first_deployment_cycle": deployed[0] if deployed else None,
        "deployments": len(deployed),
        "fallbacks": sum(r.branch == "fallback" for r in rows),
        "decisions": {b: sum(r.branch == b for r in rows) for b in sorted({r.branch for r in rows})},
        "model_mae_x_mm": round(1e3 * model.scores[0].mae_m, 4) if model else None,
        "model_mae_y_mm": round(1e3 * model.scores[1].mae_m, 4) if model else None,
        "model_r2": [round(s.r2, 4) for s in model.scores] if model else None,
        "selected_models": list(model.names) if model else None,
        "models_trained": len(models) - len(adapted),
        "transfer": config.transfer,
        "models_adapted": len(adapted),
        "adapted_deployments": sum(r.decision == "deploy" and r.model_id in adapted for r in rows),
        "train_wall_s": round(float(sum(float(str(m["train_wall_s"])) for m in models)), 2),
        "calibration_reprojection_px": round(run.setup.calibration["calibration_reprojection_px"], 4),
        "handeye_errors": run.setup.calibration["handeye_errors"],
        "inhand_error_before_mm": {
            "median_along_fingers": round(1e3 * float(np.median(along)), 4),
            "p90_along_fingers": round(1e3 * float(np.quantile(along, 0.9)), 4),
            "fraction_over_tolerance": round(float(np.mean(along > clearance)), 4),
            "tolerance": round(1e3 * clearance, 4),
        },
        "deployed_residual_mm": residual,
        "t_score": {
            "r2_min": config.thresholds.r2_min,
            "mae_max_mm": round(1e3 * config.thresholds.mae_max_m, 6),
            "r2_axes": "".join(config.thresholds.r2_axes) or "none",
        },
        "drift_at": config.drift_at,
        "drift": config.drift if config.drift_at is not None else None,
    }
    if config.drift_at is not None:
        summary["recovery"] = _recovery(rows, config.drift_at)
    return summary


def _deployed_residual(rows: list[Any], truth: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The true in-hand offset along each tool axis after grasps at the model's P* [mm]."""
    off = np.array([t["inhand_offset"] for r, t in zip(rows, truth, strict=True) if r.decision == "deploy"])
    if not len(off) or not np.isfinite(off).all():
        return None
    return {
        "n": len(off),
        "mean_abs_stroke": round(1e3 * float(np.mean(np.abs(off[:, 0]))), 4),
        "mean_abs_fingers": round(1e3 * float(np.mean(np.abs(off[:, 1]))), 4),
        "max_abs_fingers": round(1e3 * float(np.max(np.abs(off[:, 1]))), 4),
    }


def _recovery(rows: list[Any], drift_at: int) -> dict[str, Any]:
    """Cycles after the drift until a 5-cycle window is again as fast as the last 5 before it (+10 %), where
    the model was deployed in those 5 (else there is nothing to recover: None)."""
    t = np.array([r.cycle_s for r in rows])
    lo = max(0, drift_at - GROUP)
    before = float(t[lo:drift_at].mean()) if drift_at > 0 else math.nan
    deployed = sum(r.decision == "deploy" for r in rows[lo:drift_at])
    after = None
    if deployed:
        for k in range(drift_at, len(t) - GROUP + 1):
            if float(t[k : k + GROUP].mean()) <= 1.1 * before:
                after = k - drift_at
                break
    return {"cycle_time_before_s": round(before, 3), "deployed_before": deployed, "cycles_to_recover": after}


def tables(summary: dict[str, Any], _o: Seed003Options) -> list[Any]:
    keys = (
        "cycles",
        "success_rate",
        "cycle_time_first5_s",
        "cycle_time_last5_s",
        "cycle_time_reduction",
        "first_deployment_cycle",
        "deployments",
        "fallbacks",
        "model_mae_x_mm",
        "model_mae_y_mm",
        "calibration_reprojection_px",
    )
    flat = {k: summary[k] for k in keys}
    flat["selected_models"] = summary["selected_models"]
    flat["tsai_translation_mm"] = round(summary["handeye_errors"]["tsai"]["translation_mm"], 4)
    flat.update({f"inhand_before_{k}": v for k, v in summary["inhand_error_before_mm"].items()})
    res = summary.get("deployed_residual_mm") or {}
    flat.update({f"deployed_residual_{k}": v for k, v in res.items()})
    if summary.get("drift_at") is not None:
        flat["drift"] = f"{summary['drift']} at cycle {summary['drift_at']}"
        flat["cycles_to_recover"] = summary["recovery"]["cycles_to_recover"]
        flat["transfer"] = summary["transfer"]
        flat["adapted_deployments"] = summary["adapted_deployments"]
    return [measures_table(flat, "seed 003 — online in-hand error correction", 4)]


def headline(summary: dict[str, Any], _o: Seed003Options) -> str:
    s = (
        f"success {pct(summary['success_rate'])} of {summary['cycles']} cycles; cycle time "
        f"{summary['cycle_time_first5_s']:.1f} s → {summary['cycle_time_last5_s']:.1f} s "
        f"({100 * summary['cycle_time_reduction']:.0f} %, paper 45 %); first deployment at cycle "
        f"{summary['first_deployment_cycle']} (paper 25)"
    )
    if summary.get("t_score", {}).get("r2_axes", "xy") != "xy":
        axes = summary["t_score"]["r2_axes"]
        s += " (T_score's R² asked of no axis)" if axes == "none" else f" (T_score's R² asked of {axes} only)"
    if summary.get("drift_at") is not None:
        rec = summary["recovery"]
        n = rec["cycles_to_recover"]
        back = f"recovered after {n} cycles" if n is not None else "not recovered by the last cycle"
        if not rec.get("deployed_before", 1):
            back = "no model was deployed before it"
        how = (
            f" ({summary['adapted_deployments']} deployments of the adapted model)"
            if summary.get("transfer", False)
            else " (no transfer: the paper's way)"
        )
        s += f"; {summary['drift']} drift at cycle {summary['drift_at']}: {back}{how}"
    return s


BENCH = Bench(
    name="seed003",
    help="Seed 003: a toy-car production run that learns its in-hand error online (Figures 11–12).",
    options=Seed003Options,
    run=seed003_bench,
    tables=tables,
    total=lambda o: o.cycles,
    headline=headline,
)
