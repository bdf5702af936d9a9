"""``jigless train tactile-model``: collect the joining data (unless given), then train the model on it.

A run directory holds ``data/`` (:mod:`jigless.training.tactile_data`; kept, so a killed run resumes by
training on the data it already has), ``model/``, ``losses.json``, ``figure13.png``, ``summary.json``
(:mod:`jigless.training.tactile_train`) and ``train.json``: the data's record, the training's summary and
the wall times — the record the bench ``seed002-tactile`` reads (which structures the data came from).
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from jigless.errors import ConfigError
from jigless.training.tactile_data import TactileDataConfig, collect
from jigless.training.tactile_train import TactileTrainConfig, train_tactile_model


def _has_data(d: Path) -> bool:
    return (d / "data.npz").is_file() and (d / "data.json").is_file()


def check_data(data: Path) -> None:
    """Raise ConfigError unless ``data`` is a data directory (``data.npz`` with its ``data.json``)."""
    if not _has_data(data):
        raise ConfigError(
            f"{data} holds no data.npz with its data.json (written by `jigless train tactile-model`)"
        )


def run(
    out: Path,
    data_cfg: TactileDataConfig | None = None,
    train_cfg: TactileTrainConfig | None = None,
    data: Path | None = None,
    on_data: Callable[[int], None] | None = None,
    on_epoch: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Collect into ``out/data`` (or use ``data``, a directory with ``data.npz`` and ``data.json``) and
    train into ``out``; returns the ``train.json`` record."""
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    src = data if data is not None else out / "data"
    if data is not None:
        check_data(data)  # given data must be there; a run's own data/ is collected when it is not yet
    if _has_data(src):
        data_record: dict[str, Any] = json.loads((src / "data.json").read_text())
    else:
        data_record = collect(src, data_cfg, on_data)
    t_data = time.perf_counter() - t0
    summary = train_tactile_model(src / "data.npz", out, train_cfg, on_epoch)
    record = {
        "data": data_record,
        "train": summary,
        "data_wall_s": t_data,
        "train_wall_s": time.perf_counter() - t0 - t_data,
    }
    tmp = out / "train.tmp.json"
    tmp.write_text(json.dumps(record, indent=1, default=str))
    os.replace(tmp, out / "train.json")
    return record


__all__ = ["check_data", "run"]
