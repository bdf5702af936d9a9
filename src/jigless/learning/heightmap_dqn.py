"""A fully convolutional deep-Q network over depth heightmaps, in the VPG family (seed 000 §III.C–D).

The heightmap (1×H×W, metres above the table) is rotated to R orientations (16 by default, as VPG), each
rotated copy goes through one small fully convolutional trunk, and each output map is upsampled bilinearly
to H×W and rotated back: a pixel-wise Q-map per rotation. An action is a pixel (x, y) and a rotation φ;
the grasp or place height z comes from CAD (the paper's 6-D → 3-D reduction).

The backbone is chosen for two CPU cores, not a DenseNet-121: the rotated maps are average-pooled 2×, then
three stride-2 convolutions (16–32 channels), one 3×3 convolution dilated by 4 and a 1×1 head (≈ 23 k
parameters; overall stride 16, receptive field ≈ 160 px of the 224 px map, so that the centre of the 50 mm
bottom part, 140 px across at 0.36 mm a pixel, sees both its edges; with dilation 2, ≈ 100 px, it did not —
though the wider field alone did not make the grasp model learn that part: 0 of 73 training grasps on it
succeeded either way). 16 rotations of a 224×224 map are one batch of 16 small images.

Learning (the choices, since the paper leaves them open): every grasp or place attempt ends its episode
(the next state does not depend on the action), so the Q-target is the reward itself (γ = 0, no target
network needed); experience replay with prioritised-by-recency sampling is replaced by uniform sampling
from a bounded buffer; ε-greedy exploration decays linearly; the loss is the Huber loss at the chosen pixel
and rotation only, as in VPG.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from numpy.typing import NDArray
from scipy.ndimage import binary_fill_holes
from torch import nn


def grasp_reward(distance_m: float, alpha: float = 200.0, eps_th: float = 0.5) -> float:
    """Equation (1): 1 / (1 + α·d) of the gripper's distance d [m] from the part's centre, or 0 when that
    falls to ε_th or below. α [1/m] and ε_th [-] are named parameters (the paper gives no values; with
    α = 200 a 5 mm miss still earns 0.5)."""
    r = 1.0 / (1.0 + alpha * distance_m)
    return r if r > eps_th else 0.0


def place_reward(dx: float, dy: float, dz: float | None, eps_th: float = 0.001) -> float:
    """Equation (2): 1 when part A lies within ε_th [m] of part B in x and y — and, for joints that end at a
    CAD height, within ε_th of that height in z (``dz``; None where the joint type has no height test) —
    else 0."""
    ok = abs(dx) < eps_th and abs(dy) < eps_th and (dz is None or abs(dz) < eps_th)
    return 1.0 if ok else 0.0


def action_prior(
    heightmap: NDArray[np.floating[Any]], threshold_m: float = 0.002, fill_holes: bool = True
) -> NDArray[np.bool_]:
    """Equation (3): 1 where a part is (height above ``threshold_m`` [m]), else 0. With ``fill_holes``
    the part's whole footprint counts, enclosed holes included: a ring or a bored part shows the table
    through its middle, yet its centre is where it is grasped or placed on — only background connected to
    the map's border is empty."""
    mask = np.asarray(heightmap) > threshold_m
    if fill_holes:
        mask = binary_fill_holes(mask)
    return np.asarray(mask, dtype=bool)


def rotation_grid(angle: float, size: tuple[int, int], batch: int = 1) -> torch.Tensor:
    """The sampling grid that rotates an image by ``angle`` [rad] about its centre (counter-clockwise as
    seen with rows running along +y)."""
    c, s = math.cos(angle), math.sin(angle)
    theta = torch.tensor([[c, -s, 0.0], [s, c, 0.0]], dtype=torch.float32).expand(batch, 2, 3)
    return F.affine_grid(theta, [batch, 1, size[0], size[1]], align_corners=False)


@dataclass(frozen=True)
class QNetConfig:
    """rotations: R; channels: trunk widths; downsample: the rotated heightmaps are average-pooled by this
    before the trunk (the Q-maps are upsampled back to full size); lr: Adam learning rate."""

    rotations: int = 16
    channels: tuple[int, int, int] = (16, 32, 32)
    downsample: int = 2
    lr: float = 1e-3


class HeightmapQNet(nn.Module):
    """Pixel-wise Q-maps over R rotations of a heightmap."""

    def __init__(self, cfg: QNetConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg or QNetConfig()
        c1, c2, c3 = self.cfg.channels
        self.trunk = nn.Sequential(
            nn.Conv2d(1, c1, 5, stride=2, padding=2),
            nn.ReLU(),
            nn.Conv2d(c1, c2, 3, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(c2, c3, 3, stride=2, padding=1),
            nn.ReLU(),
            nn.Conv2d(c3, c3, 3, padding=4, dilation=4),
            nn.ReLU(),
            nn.Conv2d(c3, 1, 1),
        )
        self._grids: dict[tuple[int, int, int], tuple[torch.Tensor, torch.Tensor]] = {}

    def angles(self) -> list[float]:
        r = self.cfg.rotations
        return [2 * math.pi * k / r for k in range(r)]

    def _rot_grids(self, h: int, w: int) -> tuple[torch.Tensor, torch.Tensor]:
        key = (h, w, self.cfg.rotations)
        if key not in self._grids:
            fwd = torch.cat([rotation_grid(a, (h, w)) for a in self.angles()])
            back = torch.cat([rotation_grid(-a, (h, w)) for a in self.angles()])
            self._grids[key] = (fwd, back)
        return self._grids[key]

    def forward(self, heightmap: torch.Tensor) -> torch.Tensor:
        """(H, W) or (1, H, W) heightmap [m] → (R, H, W) Q-maps; map k is for the tool turned by 2πk/R."""
        x = heightmap.reshape(1, 1, *heightmap.shape[-2:]).float()
        h, w = x.shape[-2:]
        fwd, back = self._rot_grids(h, w)
        rotated = F.grid_sample(x.expand(len(fwd), 1, h, w), fwd, align_corners=False)
        if self.cfg.downsample > 1:
            rotated = F.avg_pool2d(rotated, self.cfg.downsample)
        q = self.trunk(rotated * 50.0)  # heights of centimetres → order-one inputs
        q = F.interpolate(q, size=(h, w), mode="bilinear", align_corners=False)
        q = F.grid_sample(q, back, align_corners=False)
        return q[:, 0]


def best_action(
    q: torch.Tensor | NDArray[np.floating[Any]], prior: NDArray[np.bool_] | None = None
) -> tuple[int, int, int]:
    """Equation (4): (rotation, row, column) of the largest Q·AP; without a prior, of the largest Q."""
    qa = q.detach().cpu().numpy() if isinstance(q, torch.Tensor) else np.asarray(q)
    if prior is not None:
        if not prior.any():
            raise ValueError("the action prior excludes every pixel (an empty heightmap)")
        qa = np.where(prior[None], qa, -np.inf)
    k, i, j = np.unravel_index(int(np.argmax(qa)), qa.shape)
    return int(k), int(i), int(j)


@dataclass
class Transition:
    heightmap: NDArray[np.float32]
    action: tuple[int, int, int]
    reward: float


class Learner:
    """ε-greedy deep Q-learning with a bounded replay buffer, seeded; one-step targets (the reward).
    ``positive_fraction`` of each replay batch (besides the newest transition) is drawn from the rewarded
    transitions, for sparse rewards."""

    def __init__(
        self,
        cfg: QNetConfig | None = None,
        seed: int = 0,
        buffer: int = 2000,
        batch: int = 4,
        eps_start: float = 0.5,
        eps_end: float = 0.05,
        eps_steps: int = 300,
        use_prior: bool = True,
        positive_fraction: float = 0.0,
    ) -> None:
        torch.manual_seed(seed)
        self.net = HeightmapQNet(cfg)
        self.opt = torch.optim.Adam(self.net.parameters(), lr=self.net.cfg.lr)
        self.rng = np.random.default_rng(seed)
        self.buffer: list[Transition] = []
        self.capacity, self.batch = buffer, batch
        self.eps_start, self.eps_end, self.eps_steps = eps_start, eps_end, eps_steps
        self.use_prior = use_prior
        self.positive_fraction = positive_fraction
        self.steps = 0

    def epsilon(self) -> float:
        f = min(1.0, self.steps / max(1, self.eps_steps))
        return self.eps_start + f * (self.eps_end - self.eps_start)

    def act(
        self,
        heightmap: NDArray[np.floating[Any]],
        greedy: bool = False,
        prior: NDArray[np.bool_] | None = None,
    ) -> tuple[int, int, int]:
        """An action (rotation, row, column): random (within the prior, if used) with probability ε. The
        prior is equation (3)'s unless one is given (e.g. a CAD-informed one)."""
        if prior is None and self.use_prior:
            prior = action_prior(heightmap)
        elif not self.use_prior:
            prior = None
        h, w = heightmap.shape
        r = self.net.cfg.rotations
        if not greedy and self.rng.uniform() < self.epsilon():
            if prior is not None and prior.any():
                cells = np.flatnonzero(prior)
                flat = int(self.rng.choice(cells))
                return int(self.rng.integers(r)), flat // w, flat % w
            return int(self.rng.integers(r)), int(self.rng.integers(h)), int(self.rng.integers(w))
        with torch.no_grad():
            q = self.net(torch.from_numpy(np.ascontiguousarray(heightmap, dtype=np.float32)))
        return best_action(q, prior)

    def remember(self, heightmap: NDArray[np.floating[Any]], action: tuple[int, int, int], r: float) -> None:
        self.buffer.append(Transition(np.asarray(heightmap, dtype=np.float32), action, float(r)))
        if len(self.buffer) > self.capacity:
            self.buffer.pop(0)

    def learn(self) -> float:
        """One optimiser step on a batch from the buffer (the newest transition always included); returns
        the loss."""
        if not self.buffer:
            return 0.0
        idx = [len(self.buffer) - 1]
        if len(self.buffer) > 1:
            idx += self.rng.integers(len(self.buffer) - 1, size=self.batch - 1).tolist()
        rewarded = [i for i, t in enumerate(self.buffer) if t.reward > 0]
        n_pos = round(self.positive_fraction * (len(idx) - 1))
        if rewarded and n_pos:  # sparse rewards: rewarded transitions are replayed more often
            idx[1 : 1 + n_pos] = self.rng.choice(rewarded, size=n_pos).tolist()
        loss = torch.zeros(())
        for i in idx:
            t = self.buffer[i]
            q = self.net(torch.from_numpy(t.heightmap))
            k, r, c = t.action
            loss = loss + F.smooth_l1_loss(q[k, r, c], torch.tensor(t.reward))
        loss = loss / len(idx)
        self.opt.zero_grad()
        loss.backward()
        self.opt.step()
        self.steps += 1
        return float(loss.detach())

    def save(self, path: Path) -> None:
        torch.save({"cfg": asdict(self.net.cfg), "state": self.net.state_dict(), "steps": self.steps}, path)

    @staticmethod
    def load_net(path: Path) -> HeightmapQNet:
        blob = torch.load(path, map_location="cpu", weights_only=False)
        cfg = blob["cfg"]
        net = HeightmapQNet(
            QNetConfig(cfg["rotations"], tuple(cfg["channels"]), cfg["downsample"], cfg["lr"])
        )
        net.load_state_dict(blob["state"])
        return net
