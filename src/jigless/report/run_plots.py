"""An ``assemble`` run's own plots: success rates per part and joint, completion over the base's
displacement, the cycle-time histogram (PNG bytes, for :mod:`jigless.report.html`)."""

from __future__ import annotations

from typing import Any

from jigless.report.page import png_of


def plots(trials: list[dict[str, Any]], summary: dict[str, Any]) -> list[tuple[str, bytes]]:
    """(title, PNG) of each plot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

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
    out.append(("Success rates", png_of(fig)))
    fig, ax = plt.subplots(figsize=(5, 4))
    for t in trials:
        dx, dy = t["displacement_m"]
        ax.scatter(dx * 1e3, dy * 1e3, c="#228833" if t["completed"] else "#cc3311", s=30)
    ax.set_xlabel("base displacement x [mm]")
    ax.set_ylabel("base displacement y [mm]")
    ax.set_title("Completion over base displacement (green = completed)")
    ax.set_aspect("equal")
    out.append(("Displacement", png_of(fig)))
    fig, ax = plt.subplots(figsize=(5, 3))
    ax.hist([t["cycle_time_s"] for t in trials if t["completed"]], bins=15, color="#4477aa")
    ax.set_xlabel("cycle time [s] (simulated)")
    ax.set_title("Cycle time of completed trials")
    out.append(("Cycle time", png_of(fig)))
    return out
