"""The learned model of seed 002 §3.6 (Figure 12): a tactile autoencoder and a transition model.

Each of the two DIGIT-like tactile images (left and right finger, RGB) passes through the same convolutional
autoencoder (ReLU activations, a 16-dimensional latent by default); the encoder's latents, the gripper state
and the tracked block poses make up one observation

    o = [robot (Dr), blocks (Db), latent_left (L), latent_right (L)]      D = Dr + Db + 2·L.

The transition model reads a window of W = 7 past observations o_{t-W+1..t} (each normalised by the
per-channel mean and standard deviation of the training data), the W − 1 actions that followed
o_{t-W+1..t-1}, and the H = 3 planned actions a_t..a_{t+H-1}; it returns the H future observations
o_{t+1..t+H}. The action that followed o_t is the plan's first action, so a caller's action window of W
rows (the action that followed each observation) has its last row replaced by the plan.

What the network predicts: for every channel — robot, blocks and latents alike — the change since the
present, (o_{t+k} − o_t) / σ_Δ, with σ_Δ the per-channel standard deviation of one-step changes in the
training data. Its last layer starts at zero, so an untrained model predicts "no change". :meth:`TactileModel.
predict` turns that back into raw-unit observations o_t + σ_Δ·Δ.

One forward pass serves a batch of candidate plans: the first layer's product with the shared past window is
computed once and broadcast over the plans, which keeps one call for 256 plans near a millisecond on one
CPU thread.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn
from torch.nn import functional as F

from jigless.errors import ConfigError
from jigless.learning.jsonio import load_json, save_json

WEIGHTS_FILE = "tactile_model.pt"
"""The bundle's torch state dicts (read with ``weights_only=True``)."""
META_FILE = "tactile_model.json"
"""The bundle's metadata: configuration, dimensions, channel names, format version."""
FORMAT_VERSION = 1
"""Version of the bundle layout written by :meth:`TactileModel.save`."""
STD_FLOOR = 1e-6
"""Smallest standard deviation a normalisation uses (constant channels) [raw units]."""
ENCODE_BATCH = 1024
"""Images per encoder pass in :meth:`TactileModel.encode` (bounds its memory on a whole dataset)."""
KERNEL, STRIDE, PAD = 4, 2, 1
"""Every encoder convolution halves the image (kernel 4, stride 2, padding 1)."""


@dataclass(frozen=True)
class TactileModelConfig:
    """Network sizes.

    Attributes:
        latent: dimension of one image's latent code (the paper's 16).
        channels: widths of the encoder's convolution stages (the decoder mirrors them); each halves the
            image, so the image sides must be at least 2**len(channels) px.
        window: W, past observations the transition model reads (the paper's 7).
        horizon: H, future observations it predicts (the paper's 3).
        hidden: widths of the transition MLP's hidden layers.
    """

    latent: int = 16
    channels: tuple[int, ...] = (16, 32, 32)
    window: int = 7
    horizon: int = 3
    hidden: tuple[int, ...] = (256, 256)

    def __post_init__(self) -> None:
        if self.latent < 1:
            raise ConfigError(f"latent must be ≥ 1, got {self.latent}")
        if not self.channels or min(self.channels) < 1:
            raise ConfigError(f"channels must be positive widths, got {self.channels}")
        if self.window < 1:
            raise ConfigError(f"window must be ≥ 1, got {self.window}")
        if self.horizon < 1:
            raise ConfigError(f"horizon must be ≥ 1, got {self.horizon}")
        if not self.hidden or min(self.hidden) < 1:
            raise ConfigError(f"hidden must be positive widths, got {self.hidden}")


@dataclass(frozen=True)
class TactileDims:
    """The sizes a dataset fixes: image height × width [px], robot (Dr), block (Db) and action (A)
    channels, and the names of the robot and block channels."""

    image_hw: tuple[int, int]
    robot: int
    blocks: int
    action: int
    robot_names: tuple[str, ...] = ()
    block_names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if min(self.image_hw) < 1 or self.robot < 0 or self.blocks < 0 or self.action < 1:
            raise ConfigError(f"impossible dimensions {self}")
        if self.robot_names and len(self.robot_names) != self.robot:
            raise ConfigError(f"{len(self.robot_names)} robot channel names for {self.robot} channels")
        if self.block_names and len(self.block_names) != self.blocks:
            raise ConfigError(f"{len(self.block_names)} block channel names for {self.blocks} channels")


def observation_slices(dims: TactileDims, latent: int) -> dict[str, slice]:
    """Where the parts of an observation lie: ``robot``, ``blocks``, ``latent_left``, ``latent_right`` and
    ``latents`` (both)."""
    r, b = dims.robot, dims.robot + dims.blocks
    return {
        "robot": slice(0, r),
        "blocks": slice(r, b),
        "latent_left": slice(b, b + latent),
        "latent_right": slice(b + latent, b + 2 * latent),
        "latents": slice(b, b + 2 * latent),
    }


@dataclass(frozen=True)
class ObsStats:
    """Per-channel normalisation of observations (D,): mean and std of o, and std of one-step changes."""

    mean: NDArray[np.float32] = field(repr=False)
    std: NDArray[np.float32] = field(repr=False)
    delta_std: NDArray[np.float32] = field(repr=False)

    @classmethod
    def fit(cls, obs: NDArray[np.floating[Any]], episode: NDArray[np.integer[Any]]) -> ObsStats:
        """Stats of raw observations ``obs`` (N, D) whose samples belong to episodes ``episode`` (N,):
        one-step changes are taken within episodes only."""
        obs = np.asarray(obs, dtype=np.float64)
        same = episode[1:] == episode[:-1]
        if obs.shape[0] < 2 or not same.any():
            raise ConfigError("observation statistics need an episode with at least two samples")
        d = (obs[1:] - obs[:-1])[same]
        std = np.maximum(obs.std(0), STD_FLOOR)
        dstd = np.maximum(np.sqrt(np.mean(d**2, 0)), np.maximum(1e-3 * std, STD_FLOOR))
        return cls(obs.mean(0).astype(np.float32), std.astype(np.float32), dstd.astype(np.float32))


def window_index(episode: NDArray[np.integer[Any]], window: int, horizon: int) -> NDArray[np.int64]:
    """The present indices t whose window t−W+1..t and future t+1..t+H lie in t's episode, in order."""
    ep = np.asarray(episode)
    n = len(ep)
    t = np.arange(window - 1, n - horizon, dtype=np.int64)
    return t[(ep[t - window + 1] == ep[t]) & (ep[t + horizon] == ep[t])]


def split_episodes(
    episode: NDArray[np.integer[Any]], val_fraction: float, rng: np.random.Generator
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]]:
    """Masks (N,) of the training and validation samples: round(val_fraction · episodes) episodes (at least
    one, never all) drawn by ``rng`` are held out."""
    ids = np.unique(episode)
    if len(ids) < 2:
        raise ConfigError(f"a training/validation split needs at least 2 episodes, got {len(ids)}")
    k = min(max(1, round(val_fraction * len(ids))), len(ids) - 1)
    val = np.isin(episode, rng.choice(ids, k, replace=False))
    return ~val, val


def _to_float_images(images: torch.Tensor) -> torch.Tensor:
    """uint8 (B, H, W, 3) → float (B, 3, H, W) in [0, 1]."""
    return images.permute(0, 3, 1, 2).float().div_(255.0)


class TactileAutoencoder(nn.Module):
    """Convolutional encoder and decoder of one tactile image (B, 3, H, W) in [0, 1], ReLU activations; the
    decoder's last layer is linear (its output is clamped to [0, 1] only where images are made of it)."""

    def __init__(self, image_hw: tuple[int, int], cfg: TactileModelConfig) -> None:
        super().__init__()
        h, w = image_hw
        k = len(cfg.channels)
        if h < 2**k or w < 2**k:
            raise ConfigError(f"images of {h}×{w} px are too small for {k} stride-2 stages")
        self.image_hw = (h, w)
        enc: list[nn.Module] = []
        c_in = 3
        for c in cfg.channels:
            enc += [nn.Conv2d(c_in, c, KERNEL, STRIDE, PAD), nn.ReLU()]
            c_in = c
            h, w = h // 2, w // 2
        self.feat_shape = (c_in, h, w)
        self.encoder = nn.Sequential(*enc, nn.Flatten(), nn.Linear(c_in * h * w, cfg.latent))
        self.expand = nn.Sequential(nn.Linear(cfg.latent, c_in * h * w), nn.ReLU())
        dec: list[nn.Module] = []
        widths = [*reversed(cfg.channels[:-1]), 3]
        for c in widths:
            dec += [nn.ConvTranspose2d(c_in, c, KERNEL, STRIDE, PAD), nn.ReLU()]
            c_in = c
        dec.pop()  # a linear output layer: a sigmoid saturates and can stall training
        self.decoder = nn.Sequential(*dec)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Latents (B, L) of images ``x`` (B, 3, H, W) in [0, 1]."""
        return self.encoder(x)

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """Images (B, 3, H, W), intensities nominally in [0, 1] (unclamped), of latents ``z`` (B, L)."""
        y = self.decoder(self.expand(z).view(-1, *self.feat_shape))
        if tuple(y.shape[-2:]) != self.image_hw:
            y = F.interpolate(y, size=self.image_hw, mode="bilinear", align_corners=False)
        return y

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        z = self.encode(x)
        return self.decode(z), z


class TransitionModel(nn.Module):
    """MLP from a normalised observation window, the actions within it and H planned actions to the H
    scaled changes (o_{t+k} − o_t) / σ_Δ, k = 1..H (see the module docstring)."""

    def __init__(self, obs_dim: int, act_dim: int, cfg: TactileModelConfig) -> None:
        super().__init__()
        self.obs_dim, self.act_dim = obs_dim, act_dim
        self.window, self.horizon = cfg.window, cfg.horizon
        ctx = cfg.window * obs_dim + (cfg.window - 1) * act_dim
        self.ctx_in = nn.Linear(ctx, cfg.hidden[0])
        self.plan_in = nn.Linear(cfg.horizon * act_dim, cfg.hidden[0], bias=False)
        layers: list[nn.Module] = []
        for a, b in zip(cfg.hidden[:-1], cfg.hidden[1:], strict=True):
            layers += [nn.Linear(a, b), nn.ReLU()]
        out = nn.Linear(cfg.hidden[-1], cfg.horizon * obs_dim)
        nn.init.zeros_(out.weight)
        nn.init.zeros_(out.bias)
        self.body = nn.Sequential(*layers, out)

    def forward(self, obs: torch.Tensor, acts: torch.Tensor, plans: torch.Tensor) -> torch.Tensor:
        """Scaled changes (N, H, D) for normalised observations ``obs`` (B, W, D), the actions that
        followed the first W − 1 of them ``acts`` (B, W − 1, A) and plans (N, H, A); B is N or 1 (one past
        window shared by all plans)."""
        ctx = torch.cat([obs.flatten(1), acts.flatten(1)], 1)
        h = F.relu(self.ctx_in(ctx) + self.plan_in(plans.flatten(1)))
        return self.body(h).view(-1, self.horizon, self.obs_dim)


def _tuple(v: Any) -> Any:
    return tuple(v) if isinstance(v, list) else v


class TactileModel:
    """The bundle: autoencoder, transition model, normalisation and dimensions; numpy in and out at run
    time (no gradients), save/load to a directory."""

    def __init__(
        self,
        cfg: TactileModelConfig,
        dims: TactileDims,
        autoencoder: TactileAutoencoder,
        transition: TransitionModel,
        stats: ObsStats,
    ) -> None:
        d = dims.robot + dims.blocks + 2 * cfg.latent
        if stats.mean.shape != (d,) or stats.std.shape != (d,) or stats.delta_std.shape != (d,):
            raise ConfigError(f"normalisation stats must have {d} channels, got {stats.mean.shape}")
        self.cfg, self.dims, self.stats = cfg, dims, stats
        self.autoencoder, self.transition = autoencoder.eval(), transition.eval()
        self.slices = observation_slices(dims, cfg.latent)
        self._mean = torch.from_numpy(np.asarray(stats.mean, np.float32))
        self._std = torch.from_numpy(np.asarray(stats.std, np.float32))
        self._dstd = torch.from_numpy(np.asarray(stats.delta_std, np.float32))

    @classmethod
    def create(
        cls,
        cfg: TactileModelConfig,
        dims: TactileDims,
        stats: ObsStats | None = None,
        seed: int = 0,
        autoencoder: TactileAutoencoder | None = None,
    ) -> TactileModel:
        """Fresh networks initialised from ``seed`` (the global torch generator is left untouched); unit
        stats when none are given (they are set after the latents are known, :meth:`with_stats`)."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(seed)
            ae = autoencoder if autoencoder is not None else TactileAutoencoder(dims.image_hw, cfg)
            tr = TransitionModel(dims.robot + dims.blocks + 2 * cfg.latent, dims.action, cfg)
        d = tr.obs_dim
        one, zero = np.ones(d, np.float32), np.zeros(d, np.float32)
        return cls(cfg, dims, ae, tr, stats or ObsStats(zero, one, one))

    def with_stats(self, stats: ObsStats) -> TactileModel:
        """The same networks under new normalisation stats."""
        return TactileModel(self.cfg, self.dims, self.autoencoder, self.transition, stats)

    @property
    def obs_dim(self) -> int:
        """D, channels of one observation."""
        return self.transition.obs_dim

    # -- run time (numpy) ------------------------------------------------------------------------------

    def encode(self, images: NDArray[np.uint8]) -> NDArray[np.float32]:
        """Latents (…, 2·L) [left, right] of uint8 finger images (2, H, W, 3) or (B, 2, H, W, 3)."""
        x = np.asarray(images)
        h, w = self.dims.image_hw
        if x.dtype != np.uint8 or x.shape[-4:] != (2, h, w, 3):
            raise ConfigError(f"expected uint8 images (…, 2, {h}, {w}, 3), got {x.dtype} {x.shape}")
        flat = torch.from_numpy(np.ascontiguousarray(x.reshape(-1, h, w, 3)))
        with torch.inference_mode():
            z = [
                self.autoencoder.encode(_to_float_images(flat[i : i + ENCODE_BATCH]))
                for i in range(0, len(flat), ENCODE_BATCH)
            ]
            out = torch.cat(z) if z else torch.zeros(0, self.cfg.latent)
        return out.reshape(*x.shape[:-4], 2 * self.cfg.latent).numpy().astype(np.float32)

    def decode(self, latents: NDArray[np.floating[Any]]) -> NDArray[np.uint8]:
        """uint8 finger images (…, 2, H, W, 3) of latents (…, 2·L)."""
        z = np.asarray(latents, np.float32)
        lead, (h, w) = z.shape[:-1], self.dims.image_hw
        with torch.inference_mode():
            y = self.autoencoder.decode(torch.from_numpy(z.reshape(-1, self.cfg.latent)))
            y = (y.clamp(0.0, 1.0).permute(0, 2, 3, 1) * 255.0).round().clamp(0, 255).to(torch.uint8)
        return y.numpy().reshape(*lead, 2, h, w, 3)

    def observation(
        self,
        robot: NDArray[np.floating[Any]],
        blocks: NDArray[np.floating[Any]],
        latents: NDArray[np.floating[Any]],
    ) -> NDArray[np.float32]:
        """The raw observation (…, D): the concatenation [robot, blocks, latents], unnormalised."""
        r, b, z = (np.asarray(a, np.float32) for a in (robot, blocks, latents))
        want = (self.dims.robot, self.dims.blocks, 2 * self.cfg.latent)
        got = (r.shape[-1], b.shape[-1], z.shape[-1])
        if got != want:
            raise ConfigError(f"robot, blocks, latents have {got} channels, expected {want}")
        return np.concatenate([r, b, z], -1)

    def predict(
        self,
        obs_window: NDArray[np.floating[Any]],
        act_window: NDArray[np.floating[Any]],
        plans: NDArray[np.floating[Any]],
    ) -> NDArray[np.float32]:
        """Raw-unit future observations (N, H, D) o_{t+1..t+H} of N candidate plans.

        Args:
            obs_window: raw observations o_{t-W+1..t} (W, D), oldest first.
            act_window: the actions that followed each of them (W, A) — the last row, a_t, is not yet
                known at decision time and is ignored (the plans supply it) — or just the first W − 1 rows.
            plans: candidate action sequences a_t..a_{t+H-1} (N, H, A) in [-1, 1].
        """
        w, hz, d, a = self.cfg.window, self.cfg.horizon, self.obs_dim, self.dims.action
        o = np.asarray(obs_window, np.float32)
        u = np.asarray(act_window, np.float32)
        p = np.asarray(plans, np.float32)
        if o.shape != (w, d):
            raise ConfigError(f"obs_window must be ({w}, {d}), got {o.shape}")
        if u.shape not in ((w, a), (w - 1, a)):
            raise ConfigError(f"act_window must be ({w}, {a}) or ({w - 1}, {a}), got {u.shape}")
        if p.ndim != 3 or p.shape[1:] != (hz, a):
            raise ConfigError(f"plans must be (N, {hz}, {a}), got {p.shape}")
        with torch.inference_mode():
            ot = torch.from_numpy(o)
            on = ((ot - self._mean) / self._std)[None]
            ut = torch.from_numpy(np.ascontiguousarray(u[: w - 1]))[None]
            delta = self.transition(on, ut, torch.from_numpy(p))
            out = ot[-1] + delta * self._dstd
        return out.numpy()

    # -- torch-level helpers for training -------------------------------------------------------------

    def normalise(self, obs: torch.Tensor) -> torch.Tensor:
        """(o − mean) / std, per channel."""
        return (obs - self._mean) / self._std

    def scaled_deltas(self, future: torch.Tensor, present: torch.Tensor) -> torch.Tensor:
        """The transition model's targets (o_{t+k} − o_t) / σ_Δ for raw ``future`` (…, H, D) and
        ``present`` (…, D)."""
        return (future - present.unsqueeze(-2)) / self._dstd

    def unscale(self, deltas: torch.Tensor, present: torch.Tensor) -> torch.Tensor:
        """Raw future observations o_t + σ_Δ·Δ."""
        return present.unsqueeze(-2) + deltas * self._dstd

    # -- files ----------------------------------------------------------------------------------------

    def save(self, directory: str | os.PathLike[str]) -> Path:
        """Write the bundle to ``directory`` (created): :data:`WEIGHTS_FILE` and :data:`META_FILE`, each
        atomically. Returns the directory."""
        out = Path(directory)
        out.mkdir(parents=True, exist_ok=True)
        blob = {
            "autoencoder": self.autoencoder.state_dict(),
            "transition": self.transition.state_dict(),
            "obs_mean": self._mean.clone(),
            "obs_std": self._std.clone(),
            "delta_std": self._dstd.clone(),
        }
        tmp = out / (WEIGHTS_FILE + ".tmp")
        torch.save(blob, tmp)
        os.replace(tmp, out / WEIGHTS_FILE)
        dims = asdict(self.dims)
        save_json(
            out / META_FILE,
            {
                "format": FORMAT_VERSION,
                "config": asdict(self.cfg),
                "dims": dims,
                "slices": self._slice_meta(),
            },
        )
        return out

    def _slice_meta(self) -> dict[str, list[int]]:
        return {k: [int(s.start), int(s.stop)] for k, s in self.slices.items()}

    @classmethod
    def load(cls, directory: str | os.PathLike[str]) -> TactileModel:
        """The bundle :meth:`save` wrote to ``directory``; ConfigError when it is missing or inconsistent."""
        d = Path(directory)
        meta = load_json(d / META_FILE, "a tactile-model bundle")
        if meta.get("format") != FORMAT_VERSION:
            raise ConfigError(f"{d / META_FILE}: bundle format {meta.get('format')!r}, need {FORMAT_VERSION}")
        try:
            kw: dict[str, Any] = {k: _tuple(v) for k, v in meta["config"].items()}
            cfg = TactileModelConfig(**kw)
            dims = TactileDims(**{k: _tuple(v) for k, v in meta["dims"].items()})
        except (KeyError, TypeError) as exc:
            raise ConfigError(f"{d / META_FILE}: bad bundle metadata: {exc}") from None
        try:
            blob = torch.load(d / WEIGHTS_FILE, map_location="cpu", weights_only=True)
        except (OSError, RuntimeError) as exc:
            raise ConfigError(f"{d / WEIGHTS_FILE}: cannot read the weights: {exc}") from None
        stats = ObsStats(blob["obs_mean"].numpy(), blob["obs_std"].numpy(), blob["delta_std"].numpy())
        model = cls.create(cfg, dims, stats)
        try:
            model.autoencoder.load_state_dict(blob["autoencoder"])
            model.transition.load_state_dict(blob["transition"])
        except (KeyError, RuntimeError) as exc:
            raise ConfigError(f"{d / WEIGHTS_FILE}: weights do not fit the metadata: {exc}") from None
        return model


__all__ = [
    "META_FILE",
    "WEIGHTS_FILE",
    "ObsStats",
    "TactileAutoencoder",
    "TactileDims",
    "TactileModel",
    "TactileModelConfig",
    "TransitionModel",
    "observation_slices",
    "split_episodes",
    "window_index",
]
