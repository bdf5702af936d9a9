"""``jigless/BlockPlaceResidual-v0``: the block placer with a learned correction to the servo's commands.

Residual reinforcement learning (Johannink et al., "Residual reinforcement learning for robot control",
ICRA 2019; Silver et al. 2018): the policy's action r ∈ [−1, 1]⁷ is added, times :data:`RESIDUAL_SCALE`,
to the action of the observation-only servo (:class:`jigless.envs.block_servo.Servo`), and the sum,
clipped to ``jigless/BlockPlace-v0``'s bounds, is what the arm and gripper execute. A zero policy is the
servo; TD3 learns what the servo gets wrong. The policy observes the block placer's observation and the
servo's action (:data:`OBS_DIM`): it never sees more than the servo does, so the oracle wall holds (with the
tracker blind both fail).

Everything else — episodes, cost, reward, ``info["final"]`` — is ``jigless/BlockPlace-v0``'s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_place import ACTION_HIGH, ACTION_LOW, BlockPlaceConfig, BlockPlaceEnv
from jigless.envs.block_place import OBS_DIM as PLACE_OBS_DIM
from jigless.envs.block_servo import Servo
from jigless.errors import ConfigError
from jigless.sim.structures import Structure

RESIDUAL_SCALE = 0.1
"""The correction's bound, a fraction of each action's range (joint velocities: of the maximum speed)."""
OBS_DIM = PLACE_OBS_DIM + 7
"""The block placer's observation and the servo's action."""


def zero_correction(_obs: NDArray[np.floating]) -> NDArray[np.float32]:
    """The zero policy (the servo alone): the residual runs' demonstrator, whose noisy episodes show the
    critics what corrections around the servo do before TD3 moves the actor."""
    return np.zeros(7, dtype=np.float32)


def combine(base: NDArray[np.floating], residual: NDArray[np.floating], scale: float) -> NDArray[np.float32]:
    """The executed action: ``base + scale · residual`` (the residual clipped to [−1, 1]) within the block
    placer's action bounds."""
    r = np.clip(np.asarray(residual, dtype=np.float64), -1.0, 1.0)
    a = np.asarray(base, dtype=np.float64) + scale * r * (ACTION_HIGH - ACTION_LOW)
    return np.clip(a, ACTION_LOW, ACTION_HIGH).astype(np.float32)


class ResidualController:
    """A placer for ``jigless/BlockPlace-v0`` from a residual policy: observation → executed action.

    Args:
        policy: augmented observation (:data:`OBS_DIM`,) → residual (7,) (e.g. an SB3 model's predict).
        area_centre, robot: the servo's (the environment's ``BlockPlaceConfig``).
        scale: :data:`RESIDUAL_SCALE` unless the policy was trained with another.
    """

    def __init__(
        self,
        policy: Callable[[NDArray[np.float32]], NDArray[np.floating]],
        area_centre: Sequence[float] = BlockPlaceConfig().area_centre,
        robot: str = "ur5e",
        scale: float = RESIDUAL_SCALE,
    ) -> None:
        self.policy = policy
        self.servo = Servo(area_centre, robot)
        self.scale = scale

    def __call__(self, obs: NDArray[np.floating]) -> NDArray[np.float32]:
        base = self.servo(obs)
        aug = np.concatenate([np.asarray(obs, dtype=np.float32), base]).astype(np.float32)
        return combine(base, self.policy(aug), self.scale)


class BlockPlaceResidualEnv(gym.Env[NDArray[np.float32], NDArray[np.float32]]):
    """``jigless/BlockPlace-v0`` whose action is a correction to the servo's (see the module).

    Args:
        structures, config: ``BlockPlaceEnv``'s.
        scale: the correction's bound (:data:`RESIDUAL_SCALE`).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 (Gymnasium's class attribute)

    def __init__(
        self,
        structures: Sequence[Structure] | None = None,
        config: BlockPlaceConfig | None = None,
        scale: float = RESIDUAL_SCALE,
    ) -> None:
        if not 0.0 < scale <= 1.0:
            raise ConfigError(f"the residual's scale must lie in (0, 1], got {scale}")
        self.inner = BlockPlaceEnv(structures, config)
        self.scale = scale
        self.structures = self.inner.structures
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(7,), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_DIM,), dtype=np.float32)
        self.reward_range = self.inner.reward_range
        self._servo = Servo(self.inner.cfg.area_centre, self.inner.cfg.cell.robot)
        self._base = np.zeros(7, dtype=np.float32)

    def _aug(self, obs: NDArray[np.float32]) -> NDArray[np.float32]:
        self._base = self._servo(obs)
        return np.concatenate([obs, self._base]).astype(np.float32)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[NDArray[np.float32], dict[str, Any]]:
        super().reset(seed=seed)
        obs, info = self.inner.reset(seed=seed, options=options)
        self._servo = Servo(self.inner.cfg.area_centre, self.inner.cfg.cell.robot)
        return self._aug(obs), info

    def step(
        self, action: NDArray[np.float32]
    ) -> tuple[NDArray[np.float32], SupportsFloat, bool, bool, dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.inner.step(combine(self._base, action, self.scale))
        return self._aug(obs), reward, terminated, truncated, info


__all__ = [
    "OBS_DIM",
    "RESIDUAL_SCALE",
    "BlockPlaceResidualEnv",
    "ResidualController",
    "combine",
    "zero_correction",
]
