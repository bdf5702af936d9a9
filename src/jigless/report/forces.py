"""Force panels: the wrench a replayed trial's skills felt in its contact steps, with their thresholds.

The trace is the F/T sensor's gravity-compensated contact wrench in the tool frame (what the skills read),
one sample per control step (:class:`jigless.sim.recording.Trace`). A step has contact where one of its
phases is a contact phase (:data:`CONTACT_PHASES`) and the force there exceeds :data:`CONTACT_N`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from jigless.report.phases import COLOURS
from jigless.sim.recording import Threshold, Trace
from jigless.sim.timeline import Segment

CONTACT_PHASES = frozenset({"place", "search", "insert", "press", "contact"})
CONTACT_N = 5.0
"""A step whose contact phases never feel more than this [N] is not drawn."""
MAX_PANELS = 4

_AXIAL = {
    "contact_force_n": ("F_Z (contact)", -1.0),
    "push_force_n": ("N_Z (push)", -1.0),
    "search_push_n": ("search push", -1.0),
    "insert_push_n": ("CAD push", -1.0),
    "press_force_n": ("press force", -1.0),
}
"""Thresholds drawn on the tool-z force (pushing down reads negative), with the sign they are drawn at."""


def contact_windows(trace: Trace, segments: list[Segment]) -> list[tuple[int, float, float]]:
    """(step, start [s], end [s]) of each step's contact phases, where the force exceeded CONTACT_N."""
    t, step, w = trace.arrays()
    if len(t) == 0:
        return []
    out = []
    for k in sorted(set(step.tolist()) - {-1}):
        ts = t[step == k]
        lo, hi = float(ts[0]), float(ts[-1])
        spans = [g for g in segments if g.phase in CONTACT_PHASES and g.end_s > lo and g.start_s < hi]
        if not spans:
            continue
        a, b = min(g.start_s for g in spans), max(g.end_s for g in spans)
        sel = (t >= a) & (t <= b)
        if sel.any() and float(np.max(np.linalg.norm(w[sel, :3], axis=1))) > CONTACT_N:
            out.append((k, a - 0.2, b + 0.2))
    return out


def force_figure(
    trace: Trace, segments: list[Segment], thresholds: list[Threshold], parts: list[str], title: str = ""
) -> Any | None:
    """A matplotlib figure with one row per contact step (force above, torque below, phases shaded,
    thresholds dashed); None when no step had contact."""
    import matplotlib.pyplot as plt

    windows = contact_windows(trace, segments)[:MAX_PANELS]
    if not windows:
        return None
    t, _step, w = trace.arrays()
    fig, axes = plt.subplots(2 * len(windows), 1, figsize=(10, 3.6 * len(windows)), squeeze=False)
    for row, (k, a, b) in enumerate(windows):
        af, at = axes[2 * row, 0], axes[2 * row + 1, 0]
        sel = (t >= a) & (t <= b)
        ts = t[sel]
        for g in segments:
            if g.end_s > a and g.start_s < b:
                for ax in (af, at):
                    ax.axvspan(
                        max(g.start_s, a), min(g.end_s, b), color=COLOURS.get(g.phase, "#000"), alpha=0.12
                    )
                lo, hi = max(g.start_s, a), min(g.end_s, b)
                if hi - lo > 0.06 * (b - a):  # (no label on a sliver)
                    af.text(lo, 1.0, g.phase, transform=af.get_xaxis_transform(), fontsize=7, va="bottom")
        for i, (lab, c) in enumerate(
            zip(("F_x", "F_y", "F_z"), ("#4477aa", "#228833", "#cc3311"), strict=True)
        ):
            af.plot(ts, w[sel, i], color=c, linewidth=1, label=lab)
        af.plot(
            ts, np.linalg.norm(w[sel, :3], axis=1), color="black", linewidth=0.8, linestyle=":", label="|F|"
        )
        for th in thresholds:
            if th.step != k:
                continue
            if th.name in _AXIAL:
                lab, sign = _AXIAL[th.name]
                af.axhline(sign * th.value, color="#cc3311", linestyle="--", linewidth=0.8)
                af.text(
                    b, sign * th.value, f" {lab} {th.value:g} N", fontsize=7, va="center", color="#cc3311"
                )
            elif th.name == "force_limit_n":
                af.axhline(th.value, color="black", linestyle="--", linewidth=0.8)
                af.text(b, th.value, f" force limit {th.value:g} N", fontsize=7, va="center")
        af.set_ylabel("force [N]")
        name = parts[k] if 0 <= k < len(parts) else str(k)
        af.set_title(f"{title}step {k + 1} ({name}): contact wrench, tool frame", fontsize=9)
        af.legend(fontsize=7, loc="upper left", ncol=4)
        for i, (lab, c) in enumerate(
            zip(("M_x", "M_y", "M_z"), ("#4477aa", "#228833", "#cc3311"), strict=True)
        ):
            at.plot(ts, w[sel, 3 + i], color=c, linewidth=1, label=lab)
        jam = [th for th in thresholds if th.step == k and th.name == "jam_moment_change_nm"]
        if jam:
            at.text(
                0.99,
                0.92,
                f"jam detection: ΔM_x,y > {jam[0].value:g} N·m per control step",
                transform=at.transAxes,
                fontsize=7,
                va="top",
                ha="right",
            )
        at.set_ylabel("torque [N·m]")
        at.set_xlabel("simulated time [s]")
        at.legend(fontsize=7, loc="upper left", ncol=3)
    fig.tight_layout()
    return fig
