"""The block placers a build can use (:data:`PLACERS`): each gives one fresh policy per episode of
``jigless/BlockPlace-v0``, a function from the observation to the action.

* ``"servo"`` — :class:`jigless.envs.block_servo.Servo`, the observation-only servo (always available);
* ``"td3"`` — the shipped Stable-Baselines3 TD3 policy, ``<weights>/td3_blockplace.zip`` (``jigless train
  td3``, then exported), deterministic actions, in the environment configuration it was trained with (its
  record ``td3_blockplace.json``: ``config.env.config``); a policy trained on
  ``jigless/BlockPlaceResidual-v0`` (the record's ``config.env.id``) runs as its correction to the servo
  (:class:`jigless.envs.block_residual.ResidualController`); available only when that file is shipped and
  stable-baselines3 is installed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_place import BlockPlaceConfig
from jigless.errors import ConfigError

Policy = Callable[[NDArray[np.float32]], NDArray[np.float32]]
"""One episode's controller: observation → action."""
PolicyFactory = Callable[[], Policy]
"""Makes a fresh policy for each episode."""

WEIGHTS_DIR = Path(__file__).resolve().parent.parent / "weights"
"""The shipped weights (``src/jigless/weights``)."""
TD3_NAME = "td3_blockplace"
"""Base name of the shipped TD3 policy (``.zip``) and its record (``.json``)."""
PLACERS = ("servo", "td3")
"""The placers' names."""


def unavailable(name: str, weights_dir: Path = WEIGHTS_DIR) -> str | None:
    """Why placer ``name`` cannot be used here (one line), or None when it can."""
    if name not in PLACERS:
        return f"unknown placer {name!r}; valid: {', '.join(PLACERS)}"
    if name == "td3":
        path = weights_dir / f"{TD3_NAME}.zip"
        if not path.is_file():
            return (
                f"placer 'td3' needs the shipped policy {path.name}, which this service does not have "
                "(train it with 'jigless train td3' and export it); use placer 'servo'"
            )
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            return "placer 'td3' needs stable-baselines3 (pip install 'jigless[learn]'); use placer 'servo'"
    return None


@dataclass(frozen=True)
class PlacerSetup:
    """A placer ready to run: a fresh policy per episode, and the environment configuration it runs in."""

    policy: PolicyFactory
    config: BlockPlaceConfig


def make_placer(name: str, weights_dir: Path = WEIGHTS_DIR) -> PlacerSetup:
    """Placer ``name``: the servo in the default ``BlockPlaceConfig``, or the TD3 policy in the
    configuration its record says it was trained with (the default when the record has none).

    Raises:
        ConfigError: the placer is unknown or unavailable (:func:`unavailable` says why), or its record
            holds a configuration this jigless cannot build.
    """
    why = unavailable(name, weights_dir)
    if why is not None:
        raise ConfigError(why)
    if name == "servo":
        from jigless.envs.block_servo import Servo

        cfg = BlockPlaceConfig()
        return PlacerSetup(lambda: Servo(cfg.area_centre, cfg.cell.robot), cfg)
    import torch
    from stable_baselines3 import TD3

    torch.set_num_threads(1)
    model = TD3.load(weights_dir / f"{TD3_NAME}.zip", device="cpu")

    def policy(obs: NDArray[np.float32]) -> NDArray[np.float32]:
        action, _ = model.predict(obs, deterministic=True)
        return np.asarray(action, dtype=np.float32)

    cfg = trained_config(weights_dir)
    if _trained_env_id(weights_dir) == "jigless/BlockPlaceResidual-v0":
        from jigless.envs.block_residual import ResidualController

        return PlacerSetup(lambda: ResidualController(policy, cfg.area_centre, cfg.cell.robot), cfg)
    return PlacerSetup(lambda: policy, cfg)


def _trained_env_id(weights_dir: Path) -> str | None:
    try:
        return str(json.loads((weights_dir / f"{TD3_NAME}.json").read_text())["config"]["env"]["id"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def trained_config(weights_dir: Path = WEIGHTS_DIR) -> BlockPlaceConfig:
    """The ``BlockPlaceConfig`` the shipped TD3 policy was trained with (``config.env.config`` of its
    record); the default when there is no record or it holds none.

    Raises:
        ConfigError: the record's configuration is not a valid ``BlockPlaceConfig``.
    """
    from jigless.training.td3_eval import dataclass_from_dict

    path = weights_dir / f"{TD3_NAME}.json"
    try:
        env = json.loads(path.read_text())["config"]["env"]["config"]
    except (OSError, ValueError, KeyError, TypeError):
        return BlockPlaceConfig()
    try:
        return dataclass_from_dict(BlockPlaceConfig, env)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{path.name}: its environment configuration is not valid here ({e})") from None


def success_rate(weights_dir: Path = WEIGHTS_DIR) -> tuple[float | None, str]:
    """The TD3 placer's success rate at 8 mm on the validation structures of its training, from the shipped
    record ``<weights>/td3_blockplace.json`` (``selected.success_rate_8mm``: the evaluation of the policy
    shipped; ``final`` in records older than the selection), and a note on where it comes from (or why
    there is none)."""
    path = weights_dir / f"{TD3_NAME}.json"
    if not path.is_file():
        return None, f"no shipped TD3 evaluation record ({path.name}): the TD3 placer is not shipped yet"
    try:
        record: Any = json.loads(path.read_text())
        final = record.get("selected") or record["final"]
        rate = float(final["success_rate_8mm"])
        episodes = int(final.get("episodes", 0))
        steps = int(record.get("train_steps", 0))
    except (OSError, ValueError, KeyError, TypeError) as e:
        return None, f"the TD3 evaluation record {path.name} is unreadable ({type(e).__name__}: {e})"
    if not (math.isfinite(rate) and 0.0 <= rate <= 1.0):
        return None, f"the TD3 evaluation record {path.name} holds an invalid success rate {rate}"
    return rate, (
        f"TD3 placer ({steps} training steps): {rate:.3f} of {episodes} validation episodes within 8 mm "
        "(td3_blockplace.json)"
    )


__all__ = [
    "PLACERS",
    "TD3_NAME",
    "WEIGHTS_DIR",
    "PlacerSetup",
    "Policy",
    "PolicyFactory",
    "make_placer",
    "success_rate",
    "trained_config",
    "unavailable",
]
