"""``jigless/BlockPlaceResidual-v0``: the block placer with a learned correction to the servo's target.

Residual reinforcement learning (Johannink et al., "Residual reinforcement learning for robot control",
ICRA 2019; Silver et al. 2018) on the observation-only servo (:class:`jigless.envs.block_servo.Servo`):
the policy's action r ∈ [−1, 1]⁶ moves the goal the servo aims at, by up to :data:`SHIFT_M` along each
axis (r[0:3]) and turns it by up to :data:`TURN_DEG` about each (r[3:6], a rotation vector); the servo,
fed the observation with that goal, commands the arm and the gripper. A zero policy is the servo; TD3
learns where it should aim. The correction acts on the target, not on the servo's joint commands: a
correction added to the commands (the first version) is a constant disturbance to the servo's proportional
loop, leaves a steady-state error of a few millimetres, and the servo's descent gate (2 mm) then never
opened — a 420 000-step run's validation fell from 90 % to 23 % within 8 mm by 60 000 steps, hovering
above the goal. The policy observes the block placer's observation and the servo's phase
(:data:`OBS_DIM`): it never sees more than the servo does, so the oracle wall holds (with the tracker
blind both fail).

Everything else — episodes, cost, reward, ``info["final"]`` — is ``jigless/BlockPlace-v0``'s.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_place import OBS_DIM as PLACE_OBS_DIM
from jigless.envs.block_place import POS_SCALE, BlockPlaceConfig, BlockPlaceEnv
from jigless.envs.block_servo import SLICE_GOAL_POS, SLICE_GOAL_ROT, Servo, rot_from_6d
from jigless.sim.structures import Structure

SHIFT_M = 0.005
"""The largest shift of the servo's goal along each world axis [m]."""
TURN_DEG = 2.0
"""The largest turn of the servo's goal about each world axis [°]."""
ACTION_DIM = 6
"""The correction: shift (3) and turn (3), each in [−1, 1]."""
OBS_DIM = PLACE_OBS_DIM + 2
"""The block placer's observation and the servo's phase (descending, released: 0 or 1)."""


def zero_correction(_obs: NDArray[np.floating]) -> NDArray[np.float32]:
    """The zero policy (the servo alone): the residual runs' demonstrator, whose noisy episodes show the
    critics what corrections around the servo do before TD3 moves the actor."""
    return np.zeros(ACTION_DIM, dtype=np.float32)


class ZeroResidual:
    """The residual environment's zero policy: the observation-only servo alone (the baseline)."""

    def predict(self, observation: Any, *, deterministic: bool = True) -> tuple[Any, None]:
        return np.stack([zero_correction(o) for o in observation]), None


def _rotvec(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rotation matrix of the rotation vector ``v`` [rad] (Rodrigues)."""
    th = float(np.linalg.norm(v))
    if th < 1e-12:
        return np.eye(3)
    k = v / th
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(th) * kx + (1.0 - math.cos(th)) * kx @ kx


def corrected(obs: NDArray[np.floating], correction: NDArray[np.floating]) -> NDArray[np.float32]:
    """The observation the servo is fed: its goal shifted by ``SHIFT_M · c[0:3]`` and turned by
    ``TURN_DEG · c[3:6]`` (world axes; the correction clipped to [−1, 1])."""
    c = np.clip(np.asarray(correction, dtype=np.float64), -1.0, 1.0)
    o = np.array(obs, dtype=np.float64)
    o[SLICE_GOAL_POS] += SHIFT_M * c[:3] * POS_SCALE
    turned = _rotvec(np.radians(TURN_DEG) * c[3:6]) @ rot_from_6d(o[SLICE_GOAL_ROT])
    o[SLICE_GOAL_ROT] = turned[:, :2].T.ravel()
    return o.astype(np.float32)


def _augment(obs: NDArray[np.floating], servo: Servo) -> NDArray[np.float32]:
    phase = [float(servo.descending), float(servo.released)]
    return np.concatenate([np.asarray(obs, dtype=np.float32), phase]).astype(np.float32)


class ResidualController:
    """A placer for ``jigless/BlockPlace-v0`` from a residual policy: observation → executed action, the
    same computation as :class:`BlockPlaceResidualEnv`'s step; one instance per episode.

    Args:
        policy: augmented observation (:data:`OBS_DIM`,) → correction (:data:`ACTION_DIM`,) (e.g. an SB3
            model's predict).
        area_centre, robot: the servo's (the environment's ``BlockPlaceConfig``).
    """

    def __init__(
        self,
        policy: Callable[[NDArray[np.float32]], NDArray[np.floating]],
        area_centre: Sequence[float] = BlockPlaceConfig().area_centre,
        robot: str = "ur5e",
    ) -> None:
        self.policy = policy
        self.servo = Servo(area_centre, robot)

    def __call__(self, obs: NDArray[np.floating]) -> NDArray[np.float32]:
        correction = self.policy(_augment(obs, self.servo))
        return self.servo(corrected(obs, correction))


class BlockPlaceResidualEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """``jigless/BlockPlace-v0`` whose action corrects the servo's goal (see the module).

    Args:
        structures, config: ``BlockPlaceEnv``'s.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (Gymnasium's class attribute)

    def __init__(
        self, structures: Sequence[Structure] | None = None, config: BlockPlaceConfig | None = None
    ) -> None:
        self.inner = BlockPlaceEnv(structures, config)
        self.structures = self.inner.structures
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(ACTION_DIM,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        self.reward_range = self.inner.reward_range
        self._servo = Servo(self.inner.cfg.area_centre, self.inner.cfg.cell.robot)
        self._obs = np.zeros(PLACE_OBS_DIM, dtype=np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        self._obs, info = self.inner.reset(seed=seed, options=options)
        self._servo = Servo(self.inner.cfg.area_centre, self.inner.cfg.cell.robot)
        return _augment(self._obs, self._servo), info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        command = self._servo(corrected(self._obs, action))
        self._obs, reward, terminated, truncated, info = self.inner.step(command)
        return _augment(self._obs, self._servo), reward, terminated, truncated, info


__all__ = [
    "ACTION_DIM",
    "OBS_DIM",
    "SHIFT_M",
    "TURN_DEG",
    "BlockPlaceResidualEnv",
    "ResidualController",
    "corrected",
    "zero_correction",
]
