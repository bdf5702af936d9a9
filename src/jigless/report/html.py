"""The run report: plots and a rendered image of an assembled product, in one HTML page."""

from __future__ import annotations

import base64
import html
import io
import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def plots(trials: list[dict[str, Any]], summary: dict[str, Any]) -> list[tuple[str, str]]:
    out = []
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.2))
    g = summary["grasp_rate"]
    p = summary["place_insert_rate"]
    ax[0].bar(list(g), [100 * v for v in g.values()], color="#4477aa")
    ax[0].set_title("Grasping success per part (%)")
    ax[0].set_ylim(0, 105)
    ax[1].bar(list(p), [100 * v for v in p.values()], color="#228833")
    ax[1].set_title("Placing & inserting success per joint (%)")
    ax[1].set_ylim(0, 105)
    for a in ax:
        a.tick_params(axis="x", rotation=20)
    out.append(("Success rates", _png(fig)))
    fig, ax = plt.subplots(figsize=(5, 4))
    for t in trials:
        dx, dy = t["displacement_m"]
        ax.scatter(dx * 1e3, dy * 1e3, c="#228833" if t["completed"] else "#cc3311", s=30)
    ax.set_xlabel("base displacement x [mm]")
    ax.set_ylabel("base displacement y [mm]")
    ax.set_title("Completion over base displacement (green = completed)")
    ax.set_aspect("equal")
    out.append(("Displacement", _png(fig)))
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.hist([t["cycle_time_s"] for t in trials if t["completed"]], bins=15, color="#4477aa")
    ax.set_xlabel("cycle time [s] (simulated)")
    ax.set_title("Cycle time of completed trials")
    out.append(("Cycle time", _png(fig)))
    return out


def write_report(run_dir: Path, image_png: bytes | None = None) -> Path:
    """Write ``run_dir/report.html`` from its summary.json, trials.jsonl and config.json."""
    summary = json.loads((run_dir / "summary.json").read_text())
    from jigless.runs.campaign import read_trials

    trials = read_trials(run_dir / "trials.jsonl")
    config = json.loads((run_dir / "config.json").read_text())
    img_path = run_dir / "assembled.png"
    if image_png is None and img_path.exists():
        image_png = img_path.read_bytes()
    parts = [
        "<html><head><meta charset='utf-8'><title>jigless run report</title>",
        "<style>body{font-family:sans-serif;max-width:1000px;margin:2em auto}td,th{padding:2px 10px}"
        "table{border-collapse:collapse}tr:nth-child(even){background:#f3f3f3}</style></head><body>",
        f"<h1>jigless run: {html.escape(run_dir.name)}</h1>",
        f"<p>product: <code>{html.escape(str(config.get('product_path')))}</code>, "
        f"trials: {summary['trials']}, "
        f"seed: {config.get('seed')}, skills: {html.escape(str(config.get('skills')))}</p>",
        "<h2>Results (seed 000 Table II layout)</h2><table><tr><th>measure</th><th>success</th></tr>",
    ]
    for k, v in summary["grasp_rate"].items():
        parts.append(f"<tr><td>Grasping — {html.escape(k)}</td><td>{100 * v:.0f} %</td></tr>")
    for k, v in summary["place_insert_rate"].items():
        parts.append(f"<tr><td>Placing &amp; inserting — {html.escape(k)}</td><td>{100 * v:.0f} %</td></tr>")
    parts.append(f"<tr><th>Completion</th><th>{100 * summary['completion_rate']:.0f} %</th></tr></table>")
    mct = summary.get("mean_cycle_time_s")
    parts.append(f"<p>Mean cycle time (simulated): {mct:.1f} s</p>" if mct else "<p>No trial completed.</p>")
    if image_png:
        parts.append(
            "<h2>An assembled product</h2><img src='data:image/png;base64,"
            + base64.b64encode(image_png).decode()
            + "' width='640'>"
        )
    for title, b64 in plots(trials, summary):
        parts.append(f"<h2>{html.escape(title)}</h2><img src='data:image/png;base64,{b64}'>")
    parts.append("</body></html>")
    out = run_dir / "report.html"
    tmp = out.with_name("report.html.tmp")
    tmp.write_text("\n".join(parts))
    tmp.replace(out)
    return out
