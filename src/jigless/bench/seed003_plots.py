"""The pictures of ``jigless bench seed003``: Figure 11 (cycle time in 5-cycle groups, pick and assembly),
Figure 12 (the decision per cycle) and the in-hand error before correction over the pick area."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from jigless.runs.sample_store import SampleStore

BRANCH_COLOURS = {
    "no_model": "#9e9e9e",
    "score": "#ff9800",
    "drift": "#2196f3",
    "deploy": "#4caf50",
    "fallback": "#e53935",
    "none": "#000000",
}


def _plt():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plots(out: Path, summary: dict[str, Any], group: int = 5) -> list[Path]:
    """Write the three PNGs into ``out``; their paths."""
    plt = _plt()
    with SampleStore(out / "samples.sqlite", resume=True) as store:
        rows = store.rows()
    truth = [json.loads(ln) for ln in (out / "trials.jsonl").read_text().splitlines() if ln]
    pick = np.array([r.pick_s for r in rows])
    asm = np.array([r.assembly_s for r in rows])
    ng = len(rows) // group
    paths = []
    fig, ax = plt.subplots(figsize=(8, 3.6))
    g = np.arange(1, ng + 1)
    gp = pick[: ng * group].reshape(ng, group).mean(1) if ng else np.zeros(0)
    ga = asm[: ng * group].reshape(ng, group).mean(1) if ng else np.zeros(0)
    ax.bar(g, gp, label="pick", color="#5c6bc0")
    ax.bar(g, ga, bottom=gp, label="assembly", color="#ffa726")
    if ng > 1:
        fit = np.polyfit(g, gp + ga, 1)
        ax.plot(g, np.polyval(fit, g), "k--", lw=1, label="trend")
    if summary.get("drift_at") is not None:
        ax.axvline(summary["drift_at"] / group + 0.5, color="r", lw=1, label="drift")
    ax.set_xlabel(f"group of {group} cycles")
    ax.set_ylabel("mean cycle time [s] (simulated)")
    ax.set_title("Figure 11 — cycle time")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    paths.append(out / "figure11_cycle_time.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 2.6))
    names = list(BRANCH_COLOURS)
    for k, r in enumerate(rows):
        ax.scatter(k, names.index(r.branch), color=BRANCH_COLOURS.get(r.branch, "k"), s=12)
    ax.set_yticks(range(len(names)), names)
    ax.set_xlabel("cycle")
    ax.set_title("Figure 12 — decision per cycle")
    fig.tight_layout()
    paths.append(out / "figure12_decisions.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)

    lay = np.array([t["wheel_xy"] for t in truth], dtype=float)
    err = np.array([t["inhand_at_p_hat_m"] for t in truth], dtype=float)
    ok = np.isfinite(err)
    fig, ax = plt.subplots(figsize=(5.4, 4.2))
    lim = max(1e-6, float(np.max(np.abs(err[ok])))) if ok.any() else 1e-3
    sc = ax.scatter(
        lay[ok, 0], lay[ok, 1], c=1e3 * err[ok], cmap="coolwarm", vmin=-1e3 * lim, vmax=1e3 * lim, s=28
    )
    fig.colorbar(sc, label="in-hand error along the fingers, grasped at P̂ [mm]")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.set_title("in-hand error before correction over the pick area", fontsize=9)
    fig.tight_layout()
    paths.append(out / "inhand_error_map.png")
    fig.savefig(paths[-1], dpi=120)
    plt.close(fig)
    return paths
