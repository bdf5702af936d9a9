"""Where the time went: a Gantt strip of phases per trial, and the mean time per phase and per step.

The phases come from the cell's timeline (:mod:`jigless.sim.timeline`), which every assembly trial
records in its steps (``StepOutcome.phases``), so a run's report needs no re-run to draw them.
"""

from __future__ import annotations

from typing import Any

from jigless.sim.timeline import phase_order, phase_totals

COLOURS = {
    "transfer": "#4477aa",
    "look": "#66ccee",
    "grasp": "#228833",
    "approach": "#bbbbbb",
    "place": "#ccbb44",
    "search": "#ee6677",
    "insert": "#aa3377",
    "press": "#882255",
    "contact": "#dd7733",
    "release": "#777777",
    "wait": "#dddddd",
}
"""A phase's colour in every chart (Paul Tol's bright and muted schemes)."""
MAX_STRIPS = 40
"""The Gantt chart shows at most this many trials (the first ones, in trial order)."""


def phase_rows(trial: dict[str, Any]) -> list[tuple[int, str, float, float]]:
    """(step index, phase, start [s], end [s]) of a trial record (empty for a record without phases)."""
    return [
        (k, str(p), float(a), float(b))
        for k, s in enumerate(trial["steps"])
        for p, a, b in s.get("phases", [])
    ]


def has_phases(trials: list[dict[str, Any]]) -> bool:
    return any(phase_rows(t) for t in trials if "steps" in t)


def mean_by_phase(trials: list[dict[str, Any]]) -> dict[str, float]:
    """Mean seconds per trial in each phase (over all the trials given)."""
    tot = phase_totals((p, a, b) for t in trials for _k, p, a, b in phase_rows(t))
    n = max(1, len(trials))
    return {p: v / n for p, v in tot.items()}


def mean_by_step(trials: list[dict[str, Any]]) -> tuple[list[str], dict[str, dict[str, float]]]:
    """(step names, {step name: {phase: mean seconds}}) over the trials that reached each step."""
    names: list[str] = []
    sums: dict[str, dict[str, float]] = {}
    counts: dict[str, int] = {}
    for t in trials:
        for k, s in enumerate(t["steps"]):
            name = f"{k + 1} {s['part']}"
            if name not in sums:
                names.append(name)
                sums[name], counts[name] = {}, 0
            counts[name] += 1
            for p, a, b in s.get("phases", []):
                sums[name][p] = sums[name].get(p, 0.0) + (b - a)
    means = {n: {p: v / counts[n] for p, v in sums[n].items()} for n in names}
    return names, means


def gantt(trials: list[dict[str, Any]], title: str = "Phases of each trial") -> Any:
    """A matplotlib figure: one horizontal strip per trial (up to :data:`MAX_STRIPS`), coloured by phase,
    step boundaries ticked, failed trials labelled in red."""
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    shown = trials[:MAX_STRIPS]
    fig, ax = plt.subplots(figsize=(10, 0.8 + 0.28 * len(shown)))
    seen: set[str] = set()
    for row, t in enumerate(shown):
        y = len(shown) - 1 - row
        for _k, p, a, b in phase_rows(t):
            ax.barh(y, b - a, left=a, height=0.8, color=COLOURS.get(p, "#000000"), linewidth=0)
            seen.add(p)
        for s in t["steps"][1:]:
            ph = s.get("phases") or []
            if ph:
                ax.plot([ph[0][1]] * 2, [y - 0.45, y + 0.45], color="black", linewidth=0.8)
    ax.set_yticks(range(len(shown)))
    labels = [f"trial {t.get('index', i)}" for i, t in enumerate(shown)][::-1]
    ax.set_yticklabels(labels, fontsize=7)
    for lab, t in zip(ax.get_yticklabels(), shown[::-1], strict=True):
        if not t.get("completed", True):
            lab.set_color("#cc3311")
    ax.set_xlabel("simulated time [s] (black ticks: a new step begins; red labels: failed trials)")
    ax.set_title(title)
    ax.legend(
        handles=[Patch(color=COLOURS.get(p, "#000000"), label=p) for p in phase_order(seen)],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.9 / max(1.0, 0.8 + 0.28 * len(shown))),
        ncol=min(8, max(1, len(seen))),
        fontsize=8,
        frameon=False,
    )
    return fig


def step_bars(trials: list[dict[str, Any]]) -> Any:
    """A matplotlib figure: per step, a stacked bar of the mean seconds in each phase."""
    import matplotlib.pyplot as plt

    names, means = mean_by_step(trials)
    phases = phase_order({p for m in means.values() for p in m})
    fig, ax = plt.subplots(figsize=(8, 3.2))
    left = [0.0] * len(names)
    for p in phases:
        vals = [means[n].get(p, 0.0) for n in names]
        ax.barh(names[::-1], vals[::-1], left=left[::-1], color=COLOURS.get(p, "#000000"), label=p)
        left = [a + b for a, b in zip(left, vals, strict=True)]
    ax.set_xlabel("mean simulated time [s] per trial that reached the step")
    ax.set_title("Time per step, by phase")
    ax.legend(fontsize=7, ncol=4, loc="lower right")
    return fig
