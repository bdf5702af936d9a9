"""Figure 13 of seed 002: the transition model's losses per modality, from the records of
:mod:`jigless.training.tactile_train`."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

GROUPS = ("robot", "blocks", "latent", "image")
"""The four losses of the paper's Figure 13."""


def plot_figure13(losses: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Figure 13: the robot-state, block-pose, latent and image-reconstruction losses of the transition
    model on training and validation windows vs epoch (log scale), with the validation "no change"
    baseline and the epoch kept (the best on validation); written atomically as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tr = losses["transition"]
    kept = tr.get("kept_epoch")
    titles = {
        "robot": "robot state",
        "blocks": "block pose",
        "latent": "latent",
        "image": "image reconstruction",
    }
    fig, axes = plt.subplots(2, 2, figsize=(9, 6), sharex=True)
    for ax, g in zip(axes.flat, GROUPS, strict=True):
        epochs = np.arange(1, len(tr["train"][g]) + 1)
        ax.plot(epochs, tr["train"][g], color="#4477aa", marker=".", label="train")
        ax.plot(epochs, tr["val"][g], color="#ee6677", marker=".", label="validation")
        ax.axhline(tr["no_change_val"][g], color="0.5", ls=":", lw=1, label="no change (val)")
        if kept is not None:
            ax.axvline(kept + 1, color="0.3", ls="--", lw=0.8, label="kept (best on val.)")
        ax.set_yscale("log")
        ax.set_title(f"{titles[g]} loss")
        ax.set_ylabel("MSE [intensity²]" if g == "image" else "MSE [σ²]")
    for ax in axes[1]:
        ax.set_xlabel("epoch")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Transition-model losses (seed 002, Fig. 13)")
    fig.tight_layout()
    out = Path(path)
    tmp = out.with_name(out.name + ".tmp")
    fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    os.replace(tmp, out)
    return out


__all__ = ["GROUPS", "plot_figure13"]
