"""Training the tactile model of seed 002 §3.6 from a recorded dataset, with Figure 13's loss curves.

A dataset is an ``.npz`` of N samples in episode order at 15 Hz (see :func:`tactile_data`). Training runs
in two stages under one time limit:

1. the autoencoder, as a static autoencoder (MSE reconstruction) of single finger images from the training
   episodes, both fingers through the same network;
2. the transition model, the autoencoder frozen and the latents precomputed, on windows of W past and H
   future samples cut from the training episodes (:func:`window_index`: never across an episode boundary).

The episodes are split into training and validation sets by ``np.random.default_rng(seed)``; batches are
drawn by torch generators seeded from ``seed``; the networks are initialised under ``seed``.

Figure 13's four losses, per epoch, on the training windows (running mean over the epoch; the image loss on
a fixed subset) and on the validation windows: robot-state, block-pose and latent losses — the mean squared
error of the predicted o_{t+1..t+H} in normalised observation units, (ô − o)/σ per channel — and the image
reconstruction loss, the MSE (intensities in [0, 1]) between the decoded predicted latents and the true
future images. The "no change" baseline (o_{t+k} = o_t) is recorded with them.
"""

from __future__ import annotations

import copy
import json
import logging
import math
import os
import time
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch.nn import functional as F

from jigless.errors import ConfigError
from jigless.learning.jsonio import save_json
from jigless.learning.tactile_model import (
    ObsStats,
    TactileDims,
    TactileModel,
    TactileModelConfig,
    split_episodes,
    window_index,
)
from jigless.training.tactile_plots import GROUPS, plot_figure13

log = logging.getLogger(__name__)

DATA_ARRAYS = ("tactile", "robot", "blocks", "action", "episode")
"""The arrays a dataset must hold (``channels``, a JSON list of the robot then block channel names, is
optional)."""
EVAL_BATCH = 1024
"""Windows or images per evaluation forward pass."""
RESERVE_SHARE = 0.04
"""Share of the time limit kept for the last evaluation and the files."""


@dataclass(frozen=True)
class TactileTrainConfig:
    """Training settings (the paper's batch 16 and learning rate 2·10⁻⁴ by default; the latent size,
    window W = 7 and horizon H = 3 are ``model``'s).

    Attributes:
        model: network sizes, window and horizon.
        ae_epochs: passes over the training images; ae_steps: cap on the autoencoder's optimiser steps.
        transition_epochs: passes over the training windows; transition_steps: cap on its steps.
        batch: batch size of both stages (images, windows).
        lr: Adam learning rate of both stages.
        val_fraction: share of the episodes held out for validation, in (0, 1).
        seed: the split, the batches and the initial weights.
        time_limit_min: wall-clock limit of the whole training [min]; each stage stops where it is when
            its share runs out, and the files are written.
        ae_time_share: share of the limit the autoencoder may use (the transition model gets the rest).
        eval_images: validation images the autoencoder's loss is measured on per epoch.
        eval_windows: windows (per split) the image-reconstruction loss is measured on per epoch.
        threads: torch's CPU thread count during training (None: leave torch's default).
        log_every_s: seconds between progress lines in the log within an epoch.
        patience: a stage stops after this many epochs without a better validation score (None: it runs
            all its epochs); the best epoch's weights are kept either way.
    """

    model: TactileModelConfig = field(default_factory=TactileModelConfig)
    ae_epochs: int = 20
    ae_steps: int | None = None
    transition_epochs: int = 100
    transition_steps: int | None = None
    batch: int = 16
    lr: float = 2e-4
    val_fraction: float = 0.15
    seed: int = 0
    time_limit_min: float = 25.0
    ae_time_share: float = 0.6
    eval_images: int = 1024
    eval_windows: int = 256
    threads: int | None = None
    log_every_s: float = 30.0
    patience: int | None = 20

    def __post_init__(self) -> None:
        for name in ("ae_epochs", "transition_epochs", "batch", "eval_images", "eval_windows"):
            if getattr(self, name) < 1:
                raise ConfigError(f"{name} must be ≥ 1, got {getattr(self, name)}")
        for name in ("ae_steps", "transition_steps", "threads", "patience"):
            v = getattr(self, name)
            if v is not None and v < 1:
                raise ConfigError(f"{name} must be ≥ 1 or None, got {v}")
        if not self.lr > 0.0:
            raise ConfigError(f"lr must be > 0, got {self.lr}")
        if not 0.0 < self.val_fraction < 1.0:
            raise ConfigError(f"val_fraction must be in (0, 1), got {self.val_fraction}")
        if not self.time_limit_min > 0.0:
            raise ConfigError(f"time_limit_min must be > 0, got {self.time_limit_min}")
        if not 0.0 < self.ae_time_share < 1.0:
            raise ConfigError(f"ae_time_share must be in (0, 1), got {self.ae_time_share}")


@dataclass(frozen=True)
class TactileData:
    """A validated dataset: images uint8 (N, 2, H, W, 3), robot (N, Dr), blocks (N, Db) and actions
    (N, A) float32, episode ids (N,) int64 (contiguous, in time order), and its dimensions and names."""

    tactile: NDArray[np.uint8] = field(repr=False)
    robot: NDArray[np.float32] = field(repr=False)
    blocks: NDArray[np.float32] = field(repr=False)
    action: NDArray[np.float32] = field(repr=False)
    episode: NDArray[np.int64] = field(repr=False)
    dims: TactileDims

    def __len__(self) -> int:
        return int(self.episode.shape[0])


def tactile_data(arrays: Mapping[str, Any], source: str = "dataset") -> TactileData:
    """Validate the arrays of a dataset (names :data:`DATA_ARRAYS`, optional ``channels``); ConfigError
    naming ``source`` and the problem otherwise."""
    missing = [k for k in DATA_ARRAYS if k not in arrays]
    if missing:
        raise ConfigError(f"{source}: missing arrays {', '.join(missing)} (needs {', '.join(DATA_ARRAYS)})")
    img = np.asarray(arrays["tactile"])
    if img.dtype != np.uint8 or img.ndim != 5 or img.shape[1] != 2 or img.shape[4] != 3:
        raise ConfigError(f"{source}: tactile must be uint8 (N, 2, H, W, 3), got {img.dtype} {img.shape}")
    vec = {}
    for k in ("robot", "blocks", "action"):
        a = np.asarray(arrays[k])
        if a.ndim != 2 or not np.issubdtype(a.dtype, np.number):
            raise ConfigError(f"{source}: {k} must be a numeric (N, D) array, got {a.dtype} {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"{source}: {k} holds non-finite values")
        vec[k] = a.astype(np.float32)
    ep = np.asarray(arrays["episode"])
    if ep.ndim != 1 or not np.issubdtype(ep.dtype, np.integer):
        raise ConfigError(f"{source}: episode must be an integer (N,) array, got {ep.dtype} {ep.shape}")
    lengths = {k: len(v) for k, v in (("tactile", img), *vec.items(), ("episode", ep))}
    if len(set(lengths.values())) != 1:
        raise ConfigError(f"{source}: arrays have different lengths: {lengths}")
    runs = ep[np.r_[True, ep[1:] != ep[:-1]]]
    if len(np.unique(runs)) != len(runs):
        raise ConfigError(f"{source}: the samples of an episode must be contiguous")
    dr, db = vec["robot"].shape[1], vec["blocks"].shape[1]
    names = [f"robot_{i}" for i in range(dr)] + [f"blocks_{i}" for i in range(db)]
    if "channels" in arrays:
        try:
            names = json.loads(str(np.asarray(arrays["channels"])))
        except json.JSONDecodeError as exc:
            raise ConfigError(f"{source}: channels is not a JSON list: {exc}") from None
        if not isinstance(names, list) or len(names) != dr + db:
            raise ConfigError(f"{source}: channels must name the {dr} robot and {db} block channels")
    names = [str(n) for n in names]
    hw, da = (int(img.shape[2]), int(img.shape[3])), vec["action"].shape[1]
    dims = TactileDims(hw, dr, db, da, tuple(names[:dr]), tuple(names[dr:]))
    return TactileData(img, vec["robot"], vec["blocks"], vec["action"], ep.astype(np.int64), dims)


def load_tactile_data(path: str | os.PathLike[str]) -> TactileData:
    """The dataset in the ``.npz`` file ``path`` (see :func:`tactile_data`)."""
    try:
        with np.load(Path(path), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise ConfigError(f"{path}: cannot read a tactile dataset: {exc}") from None
    return tactile_data(arrays, str(path))


def _images(tactile: torch.Tensor, flat: torch.Tensor) -> torch.Tensor:
    """Float images (B, 3, H, W) in [0, 1] of flat image indices (sample·2 + finger)."""
    return tactile.view(-1, *tactile.shape[2:])[flat].permute(0, 3, 1, 2).float().div_(255.0)


@dataclass(frozen=True)
class _Stage:
    """One stage's loop: its name, network, training items (image or window indices) and limits."""

    name: str
    net: torch.nn.Module
    items: torch.Tensor
    epochs: int
    steps: int | None
    deadline: float
    score: Callable[[dict[str, Any]], float] | None = None  # lower is better; the best epoch is kept


def _fit(
    stage: _Stage,
    step_loss: Callable[[torch.Tensor, dict[str, Any]], torch.Tensor],
    evaluate: Callable[[dict[str, Any]], dict[str, Any]],
    cfg: TactileTrainConfig,
    gen: torch.Generator,
    progress: Callable[[dict[str, Any]], None] | None,
) -> tuple[list[dict[str, Any]], int, float, int]:
    """Adam on ``step_loss(batch, acc)`` (which also sums what the epoch's training record needs into
    ``acc``) over shuffled batches of ``stage.items``; after every epoch, ``evaluate(acc)`` makes its record.
    Stops after ``stage.epochs``, ``stage.steps`` or at ``stage.deadline`` (mid-epoch: that epoch is then
    evaluated as far as it went). With ``stage.score``, the network ends with the weights of the epoch that
    scored best (on validation). Returns the records, the steps, the seconds spent on steps, the kept
    epoch."""
    opt = torch.optim.Adam(stage.net.parameters(), lr=cfg.lr)
    records: list[dict[str, Any]] = []
    step, spent, last_log = 0, 0.0, time.monotonic()
    cap = stage.steps or math.inf
    best: tuple[float, int, dict[str, torch.Tensor]] | None = None
    for epoch in range(stage.epochs):
        stage.net.train()
        perm = stage.items[torch.randperm(len(stage.items), generator=gen)]
        acc: dict[str, Any] = {}
        t0, first = time.monotonic(), step
        for i in range(0, len(perm), cfg.batch):
            if step >= cap or time.monotonic() > stage.deadline:
                break
            loss = step_loss(perm[i : i + cfg.batch], acc)
            opt.zero_grad()
            loss.backward()
            opt.step()
            step += 1
            if time.monotonic() - last_log > cfg.log_every_s:
                last_log = time.monotonic()
                log.info("%s epoch %d step %d loss %.3g", stage.name, epoch, step, float(loss.detach()))
        spent += time.monotonic() - t0
        if step == first:
            break
        stage.net.eval()
        with torch.no_grad():
            rec = evaluate(acc)
        records.append(rec)
        score = None if stage.score is None else stage.score(rec)
        if score is not None and (best is None or score < best[0]):
            best = (score, epoch, copy.deepcopy(stage.net.state_dict()))
        if best is not None and cfg.patience is not None and epoch - best[1] >= cfg.patience:
            log.info("%s: no better validation for %d epochs; stopping", stage.name, cfg.patience)
            break
        log.info("%s epoch %d: %s", stage.name, epoch, rec)
        if progress is not None:
            progress({"stage": stage.name, "epoch": epoch, "step": step, **rec})
        if step >= cap or time.monotonic() > stage.deadline:
            break
    if best is not None:
        stage.net.load_state_dict(best[2])
    stage.net.eval()
    return records, step, spent, len(records) - 1 if best is None else best[1]


def _train_autoencoder(
    model: TactileModel,
    tactile: torch.Tensor,
    train_img: torch.Tensor,
    val_img: torch.Tensor,
    cfg: TactileTrainConfig,
    deadline: float,
    progress: Callable[[dict[str, Any]], None] | None,
) -> dict[str, Any]:
    ae = model.autoencoder
    gen = torch.Generator().manual_seed(cfg.seed * 1_000_003 + 1)
    ev = val_img[torch.randperm(len(val_img), generator=gen)[: cfg.eval_images]]
    sub = train_img[torch.randperm(len(train_img), generator=gen)[: cfg.eval_images]]
    with torch.no_grad():
        mean_img = _images(tactile, sub).mean(0, keepdim=True)
        baseline = float(F.mse_loss(_images(tactile, ev), mean_img.expand(len(ev), -1, -1, -1)))

    def step_loss(batch: torch.Tensor, acc: dict[str, Any]) -> torch.Tensor:
        x = _images(tactile, batch)
        loss = F.mse_loss(ae(x)[0], x)
        acc["sum"], acc["n"] = acc.get("sum", 0.0) + float(loss.detach()) * len(x), acc.get("n", 0) + len(x)
        return loss

    def evaluate(acc: dict[str, Any]) -> dict[str, Any]:
        err = 0.0
        for j in range(0, len(ev), EVAL_BATCH):
            x = _images(tactile, ev[j : j + EVAL_BATCH])
            err += float(F.mse_loss(ae(x)[0], x, reduction="sum")) / x[0].numel()
        return {"train": acc["sum"] / acc["n"], "val": err / len(ev)}

    stage = _Stage("autoencoder", ae, train_img, cfg.ae_epochs, cfg.ae_steps, deadline, lambda r: r["val"])
    recs, steps, spent, kept = _fit(stage, step_loss, evaluate, cfg, gen, progress)
    curves = {k: [r[k] for r in recs] for k in ("train", "val")}
    return curves | {"mean_image_val": baseline, "steps": steps, "train_s": spent, "kept_epoch": kept}


class _Windows:
    """The transition model's inputs and targets for present indices t, and Figure 13's losses on them."""

    def __init__(self, model: TactileModel, obs: torch.Tensor, action: torch.Tensor, tactile: torch.Tensor):
        w, h = model.cfg.window, model.cfg.horizon
        self.model, self.obs, self.action, self.tactile = model, obs, action, tactile
        self.obs_n = model.normalise(obs)
        self.error_scale = torch.from_numpy(model.stats.delta_std / model.stats.std)
        """σ_Δ/σ per channel: turns a scaled-delta error into normalised observation units."""
        self.past, self.future = torch.arange(-w + 1, 1), torch.arange(1, h + 1)

    def batch(self, t: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        """Normalised window (B, W, D), its inner actions (B, W−1, A), plans (B, H, A), targets (B, H, D)."""
        past = t[:, None] + self.past
        plans = self.action[t[:, None] + self.future - 1]
        target = self.model.scaled_deltas(self.obs[t[:, None] + self.future], self.obs[t])
        return self.obs_n[past], self.action[past[:, :-1]], plans, target

    def sse(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Per-channel sums (D,) of squared errors in normalised observation units."""
        return (((pred - target) * self.error_scale) ** 2).reshape(-1, pred.shape[-1]).sum(0)

    def group_means(self, sse: torch.Tensor, rows: int) -> dict[str, float]:
        """Mean squared error of the robot, block and latent channels from channel sums over ``rows``."""
        s = self.model.slices
        return {g: float(sse[s[k]].sum()) / max(rows * (s[k].stop - s[k].start), 1) for g, k in _PARTS}

    def losses(self, t: torch.Tensor, no_change: bool = False) -> dict[str, float]:
        """Robot, block and latent losses on the windows ``t`` (of "no change" predictions if asked)."""
        total = torch.zeros(self.model.obs_dim)
        for j in range(0, len(t), EVAL_BATCH):
            on, acts, plans, target = self.batch(t[j : j + EVAL_BATCH])
            pred = torch.zeros_like(target) if no_change else self.model.transition(on, acts, plans)
            total += self.sse(pred, target)
        return self.group_means(total, len(t) * self.model.cfg.horizon)

    def image_loss(self, t: torch.Tensor, no_change: bool = False) -> float:
        """MSE between the decoded predicted latents and the true future images of the windows ``t``."""
        m, per = self.model, max(1, EVAL_BATCH // (2 * self.model.cfg.horizon))
        total, count = 0.0, 0
        for j in range(0, len(t), per):
            tb = t[j : j + per]
            on, acts, plans, target = self.batch(tb)
            d = torch.zeros_like(target) if no_change else m.transition(on, acts, plans)
            z = m.unscale(d, self.obs[tb])[..., m.slices["latents"]].reshape(-1, m.cfg.latent)
            flat = ((tb[:, None] + self.future)[..., None] * 2 + torch.arange(2)).reshape(-1)
            y = m.autoencoder.decode(z).clamp(0.0, 1.0)
            total += float(F.mse_loss(y, _images(self.tactile, flat), reduction="sum"))
            count += y.numel()
        return total / max(count, 1)


_PARTS = (("robot", "robot"), ("blocks", "blocks"), ("latent", "latents"))
"""Figure 13's state losses and the observation slices they are taken over."""


def _train_transition(
    win: _Windows,
    t_train: torch.Tensor,
    t_val: torch.Tensor,
    cfg: TactileTrainConfig,
    deadline: float,
    progress: Callable[[dict[str, Any]], None] | None,
) -> dict[str, Any]:
    net = win.model.transition
    gen = torch.Generator().manual_seed(cfg.seed * 1_000_003 + 2)
    ev_train = t_train[torch.randperm(len(t_train), generator=gen)[: cfg.eval_windows]]
    ev_val = t_val[torch.randperm(len(t_val), generator=gen)[: cfg.eval_windows]]
    with torch.no_grad():
        no_change = win.losses(t_val, True) | {"image": win.image_loss(ev_val, True)}

    def step_loss(batch: torch.Tensor, acc: dict[str, Any]) -> torch.Tensor:
        on, acts, plans, target = win.batch(batch)
        pred = net(on, acts, plans)
        acc["sse"] = acc.get("sse", 0.0) + win.sse(pred.detach(), target)
        acc["rows"] = acc.get("rows", 0) + target.shape[0] * target.shape[1]
        return F.mse_loss(pred, target)

    def evaluate(acc: dict[str, Any]) -> dict[str, Any]:
        train = win.group_means(acc["sse"], acc["rows"]) | {"image": win.image_loss(ev_train)}
        return {"train": train, "val": win.losses(t_val) | {"image": win.image_loss(ev_val)}}

    def score(rec: dict[str, Any]) -> float:  # the channels the controller's cost reads
        return float(rec["val"]["robot"] + rec["val"]["blocks"])

    stage = _Stage("transition", net, t_train, cfg.transition_epochs, cfg.transition_steps, deadline, score)
    recs, steps, spent, kept = _fit(stage, step_loss, evaluate, cfg, gen, progress)
    hist: dict[str, Any] = {s: {g: [r[s][g] for r in recs] for g in GROUPS} for s in ("train", "val")}
    return hist | {"no_change_val": no_change, "steps": steps, "train_s": spent, "kept_epoch": kept}


def train_tactile_model(
    data_path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    cfg: TactileTrainConfig | None = None,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Train the autoencoder, then the transition model, on the dataset ``data_path`` within
    ``cfg.time_limit_min``; write ``out_dir/model/`` (the bundle), ``losses.json``, ``figure13.png`` and
    ``summary.json``. ``progress`` is called with a record at the end of every epoch. Returns the summary:
    final losses, the "no change" and mean-image baselines, timings [s] and sample counts."""
    cfg = cfg or TactileTrainConfig()
    start, limit, threads = time.monotonic(), cfg.time_limit_min * 60.0, torch.get_num_threads()
    if cfg.threads is not None:
        torch.set_num_threads(cfg.threads)
    try:
        data = load_tactile_data(data_path)
        train_mask, val_mask = split_episodes(data.episode, cfg.val_fraction, np.random.default_rng(cfg.seed))
        mcfg = cfg.model
        t_all = window_index(data.episode, mcfg.window, mcfg.horizon)
        t_train, t_val = (torch.from_numpy(t_all[m[t_all]]) for m in (train_mask, val_mask))
        for split, t in (("training", t_train), ("validation", t_val)):
            if len(t) == 0:
                raise ConfigError(
                    f"{data_path}: no windows of {mcfg.window}+{mcfg.horizon} samples in {split}"
                )
        model = TactileModel.create(mcfg, data.dims, seed=cfg.seed)
        tactile = torch.from_numpy(data.tactile)
        img_of = torch.arange(2 * len(data)).view(-1, 2)
        train_img = img_of[torch.from_numpy(train_mask)].reshape(-1)
        val_img = img_of[torch.from_numpy(val_mask)].reshape(-1)
        ae_hist = _train_autoencoder(
            model, tactile, train_img, val_img, cfg, start + cfg.ae_time_share * limit, progress
        )
        t1, latents = time.monotonic(), torch.from_numpy(model.encode(data.tactile))
        encode_s = time.monotonic() - t1
        obs = torch.cat([torch.from_numpy(data.robot), torch.from_numpy(data.blocks), latents], 1)
        model = model.with_stats(
            ObsStats.fit(obs[torch.from_numpy(train_mask)].numpy(), data.episode[train_mask])
        )
        win = _Windows(model, obs, torch.from_numpy(data.action), tactile)
        deadline = start + (1.0 - RESERVE_SHARE) * limit
        tr_hist = _train_transition(win, t_train, t_val, cfg, deadline, progress)
        out = Path(out_dir)
        model.save(out / "model")
        losses = {"autoencoder": ae_hist, "transition": tr_hist}
        save_json(out / "losses.json", losses)
        plot_figure13(losses, out / "figure13.png")
    finally:
        torch.set_num_threads(threads)
    total = time.monotonic() - start
    ka, kt = ae_hist["kept_epoch"], tr_hist["kept_epoch"]  # the best epochs on validation, kept
    ae_s, tr_s = ae_hist["train_s"], tr_hist["train_s"]
    summary = {
        "samples": len(data),
        "train_samples": int(train_mask.sum()),
        "val_samples": int(val_mask.sum()),
        "episodes": len(np.unique(data.episode)),
        "windows": {"train": len(t_train), "val": len(t_val)},
        "dims": asdict(data.dims),
        "autoencoder": {k: ae_hist[k][ka] if ae_hist[k] else None for k in ("train", "val")}
        | {k: ae_hist[k] for k in ("steps", "mean_image_val", "kept_epoch")}
        | {"epochs": len(ae_hist["val"])},
        "transition": {s: {g: v[kt] if v else None for g, v in tr_hist[s].items()} for s in ("train", "val")}
        | {k: tr_hist[k] for k in ("steps", "no_change_val", "kept_epoch")}
        | {"epochs": len(tr_hist["val"]["robot"])},
        "timings_s": {"autoencoder": ae_s, "encode": encode_s, "transition": tr_s, "total": total},
        "per_1000_s": {
            "autoencoder_samples": 1000 * ae_s / max(ae_hist["steps"] * cfg.batch / 2, 1),
            "encode_samples": 1000 * encode_s / len(data),
            "transition_windows": 1000 * tr_s / max(tr_hist["steps"] * cfg.batch, 1),
        },
        "config": asdict(cfg),
    }
    save_json(Path(out_dir) / "summary.json", summary)
    return summary


__all__ = [
    "DATA_ARRAYS",
    "GROUPS",
    "TactileData",
    "TactileTrainConfig",
    "load_tactile_data",
    "tactile_data",
    "train_tactile_model",
]
