"""Controllers of ``jigless/BlockJoin-v0`` (:mod:`jigless.envs.block_join`), reading only the observation.

* :class:`ScriptedJoiner` — the scripted baseline and the demonstrator of the data: it averages the tracked
  errors over the last readings, aligns the held block over its goal at the start height, descends once
  aligned (still correcting), releases when the block reads seated.
* :class:`CEMJoiner` — model-predictive control by the cross-entropy method over the learned transition
  model (:mod:`jigless.learning.tactile_model`, :mod:`jigless.learning.cem`), as the paper's §3.6. Its cost
  is the paper's — the predicted pose error of the held block over the horizon — plus, with
  ``contact_weight`` > 0, what the paper lacked and blamed its jams on: a penalty on *predicted contact*
  with the first block, the overlap of the held block's boxes (CAD knowledge of the blocks) at the predicted
  pose with the first block's boxes where they stand beside each other (:func:`wall_overlap`).

Both release on the same rule (:func:`seated`): the tracked height error, averaged over the last
:data:`SEAT_READINGS` readings, below :data:`SEAT_M`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_join import BLOCK_CHANNELS, BlockJoinConfig, box_sets
from jigless.learning.cem import CEMConfig, CEMPlanner
from jigless.learning.tactile_model import TactileModel
from jigless.pose import Pose
from jigless.samples.blocks import Block
from jigless.sim.structures import Structure

B_POS = slice(0, 3)
B_YAW = 5
"""Where the held block's position error and yaw error lie in the ``blocks`` observation."""
SEAT_M = 0.0004
"""Release when the averaged tracked height error is below this [m]..."""
SEAT_READINGS = 4
"""... over this many readings."""
assert BLOCK_CHANNELS[B_POS][0] == "b_dx" and BLOCK_CHANNELS[B_YAW] == "b_rz"


def seated(history: deque[NDArray[np.float32]]) -> bool:
    """The release rule: the last :data:`SEAT_READINGS` ``blocks`` readings average a height error below
    :data:`SEAT_M`."""
    if len(history) < SEAT_READINGS:
        return False
    return float(np.mean([h[2] for h in list(history)[-SEAT_READINGS:]])) < SEAT_M


@dataclass(frozen=True)
class ScriptedConfig:
    """The scripted joiner's gains and thresholds.

    Attributes:
        gain: proportional gain on the averaged tracked error [1/s].
        yaw_gain: on the yaw error [1/s].
        average: readings averaged [-].
        align_m: descend once the averaged sideways error is below this [m] ...
        align_deg: ... and the yaw error below this [°].
        descent: the descent's speed as a fraction of the cell's full speed [-].
    """

    gain: float = 3.0
    yaw_gain: float = 3.0
    average: int = 6
    align_m: float = 0.0003
    align_deg: float = 0.4
    descent: float = 0.4


class ScriptedJoiner:
    """The scripted baseline (see the module); one instance per episode."""

    def __init__(self, config: BlockJoinConfig, cfg: ScriptedConfig | None = None) -> None:
        self.env_cfg, self.cfg = config, cfg or ScriptedConfig()
        self.history: deque[NDArray[np.float32]] = deque(maxlen=max(self.cfg.average, SEAT_READINGS))
        self.descending = False

    def __call__(self, obs: dict[str, NDArray[np.float32]]) -> NDArray[np.float32]:
        """The action (5,) for one observation."""
        c, e = self.cfg, self.env_cfg
        self.history.append(np.asarray(obs["blocks"], dtype=np.float32))
        if seated(self.history):
            return np.array([0, 0, 0, 0, 1], dtype=np.float32)
        mean = np.mean(list(self.history)[-c.average :], axis=0)
        err = -mean[B_POS]
        aligned = np.hypot(err[0], err[1]) < c.align_m and abs(mean[B_YAW]) < np.radians(c.align_deg)
        self.descending = self.descending or bool(aligned)
        a = np.zeros(5, dtype=np.float32)
        a[:2] = np.clip(c.gain * err[:2] / e.speed_m_s, -1.0, 1.0)
        a[2] = -c.descent if self.descending else 0.0
        a[3] = np.clip(c.yaw_gain * mean[B_YAW] / e.yaw_rate_rad_s, -1.0, 1.0)
        return a


def wall_overlap(
    geometry: tuple[NDArray[np.float64], ...],
    d: NDArray[np.float64],
    yaw: NDArray[np.float64],
    z_margin_m: float,
    margin_m: float = 0.0,
) -> NDArray[np.float64]:
    """The predicted contact of the held block with the first one, for displacements of the held block from
    its goal ``d`` (N, 3) [m] and yaw errors ``yaw`` (N,) [rad], both in block 1's frame: summed over every
    pair of boxes standing beside each other (their vertical overlap above ``z_margin_m``, so that resting
    on a seat costs nothing), the smaller horizontal penetration [m] (N,), block 2's boxes widened by
    ``margin_m`` [m] on every side (a safety margin for the prediction's error)."""
    c1, h1, c2, h2 = geometry
    centre2 = c2.mean(axis=0)
    rel = c2[:, :2] - centre2[:2]  # (m, 2) box centres about block 2's centre
    cos, sin = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    x = centre2[0] + cos * rel[None, :, 0] - sin * rel[None, :, 1] + d[:, None, 0]  # (N, m)
    y = centre2[1] + sin * rel[None, :, 0] + cos * rel[None, :, 1] + d[:, None, 1]
    z = c2[None, :, 2] + d[:, None, 2]
    ox = h1[None, :, None, 0] + h2[None, None, :, 0] + margin_m - np.abs(c1[None, :, None, 0] - x[:, None, :])
    oy = h1[None, :, None, 1] + h2[None, None, :, 1] + margin_m - np.abs(c1[None, :, None, 1] - y[:, None, :])
    oz = h1[None, :, None, 2] + h2[None, None, :, 2] - np.abs(c1[None, :, None, 2] - z[:, None, :])
    hit = (ox > 0) & (oy > 0) & (oz > z_margin_m)
    return np.where(hit, np.minimum(ox, oy), 0.0).sum(axis=(1, 2))


@dataclass(frozen=True)
class CEMJoinConfig:
    """The CEM joiner's cost.

    Attributes:
        cem: the planner's settings.
        contact_weight: weight of the predicted-contact penalty [1/m] (0: the paper's cost).
        pos_scale_m, yaw_scale_rad: the pose error is measured in these units [m, rad].
        z_margin_m: vertical overlap a seat may have without counting as contact [m].
        wall_margin_m: block 2's boxes are widened by this for the penalty [m]: the model's predictions
            of the block's position err by ~0.5 mm (its validation error, the tracker's noise).
    """

    cem: CEMConfig = field(default_factory=CEMConfig)
    contact_weight: float = 0.0
    pos_scale_m: float = 0.001
    yaw_scale_rad: float = 0.01
    z_margin_m: float = 0.0008
    wall_margin_m: float = 0.0005


class CEMJoiner:
    """MPC by the cross-entropy method over a learned :class:`~jigless.learning.tactile_model.TactileModel`;
    one instance per episode.

    Args:
        model: the learned model (its window and horizon are the planner's).
        structure: the structure being built (the design: block 1's pose and the boxes).
        block: the block model (its CAD boxes).
        config: the joining task's configuration (area centre).
        cfg: the cost.
        rng: the planner's random draws.
    """

    def __init__(
        self,
        model: TactileModel,
        structure: Structure,
        block: Block,
        config: BlockJoinConfig,
        cfg: CEMJoinConfig,
        rng: np.random.Generator,
    ) -> None:
        self.model, self.cfg = model, cfg
        self.planner = CEMPlanner(cfg.cem, model.dims.action, rng)
        self.geometry = box_sets(block, structure)
        first: Pose = structure.first_pose(config.area_centre)
        self.rot_a = first.rotation  # the design's block 1 frame, world
        self.obs: deque[NDArray[np.float32]] = deque(maxlen=model.cfg.window)
        # the actions that followed the window's observations but the last (whose action is being chosen)
        self.acts: deque[NDArray[np.float32]] = deque(maxlen=model.cfg.window - 1)
        self.history: deque[NDArray[np.float32]] = deque(maxlen=SEAT_READINGS)
        self.plan: NDArray[np.float64] | None = None
        self._blk = model.slices["blocks"]

    def __call__(self, obs: dict[str, NDArray[np.float32]]) -> NDArray[np.float32]:
        """The action (5,) for one observation (one MPC decision)."""
        self.history.append(np.asarray(obs["blocks"], dtype=np.float32))
        if seated(self.history):
            return np.array([0, 0, 0, 0, 1], dtype=np.float32)
        o = self.model.observation(
            obs["robot"], obs["blocks"], self.model.encode(np.asarray(obs["tactile"], dtype=np.uint8))
        )
        if not self.obs:
            for _ in range(self.model.cfg.window):
                self.obs.append(o)
            for _ in range(self.model.cfg.window - 1):
                self.acts.append(np.zeros(self.model.dims.action, dtype=np.float32))
        else:
            self.obs.append(o)
        ow, aw = np.stack(self.obs), np.stack(self.acts)
        self.plan = self.planner.plan(lambda plans: self.cost(ow, aw, plans), self.plan)
        act = np.asarray(self.plan[0], dtype=np.float32)
        self.acts.append(act)
        return np.append(act, 0.0).astype(np.float32)

    def cost(
        self, ow: NDArray[np.float32], aw: NDArray[np.float32], plans: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The cost (N,) of candidate plans (N, H, A) from the window ``ow`` (W, D), ``aw`` (W, A)."""
        c = self.cfg
        pred = self.model.predict(ow, aw, plans)[..., self._blk]  # (N, H, Db)
        d = pred[..., B_POS].astype(float)
        yaw = pred[..., B_YAW].astype(float)
        err = np.sum((d / c.pos_scale_m) ** 2, axis=-1) + (yaw / c.yaw_scale_rad) ** 2
        cost = err.mean(axis=1)
        if c.contact_weight > 0:
            n, h = d.shape[:2]
            local = d.reshape(-1, 3) @ self.rot_a  # world → block 1's frame
            # the observation's rotation error turns the block to its goal; the block's own yaw: its negative
            pen = wall_overlap(self.geometry, local, -yaw.reshape(-1), c.z_margin_m, c.wall_margin_m).reshape(
                n, h
            )
            cost = cost + c.contact_weight * pen.sum(axis=1) / c.pos_scale_m
        return cost


__all__ = [
    "CEMJoinConfig",
    "CEMJoiner",
    "ScriptedConfig",
    "ScriptedJoiner",
    "seated",
    "wall_overlap",
]
