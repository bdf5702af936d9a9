"""The settings a ``jigless train td3`` run starts from (``--preset``): the shipped residual placer's and the
paper's direct one; a run's ``--config`` file and options override them."""

from __future__ import annotations

import json
from typing import Any

from jigless.errors import ConfigError

PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "residual": {
        "td3": {
            "demo_episodes": 300,
            "demo_noise": 0.5,
            "bc_steps": 0,
            "critic_warmup": 20_000,
            "learning_starts": 0,
            "grip_closed_init": None,
            "init_still": True,
            "action_penalty": 1.0,
        },
        "env": {"id": "jigless/BlockPlaceResidual-v0", "config": {"weights": {"release": 1.0}}},
    },
    "direct": {
        "td3": {"demo_episodes": 0, "learning_starts": 2_000},
        "env": {"id": "jigless/BlockPlace-v0"},
    },
}
"""``jigless train td3 --preset``: ``residual`` (the default and the shipped policy's: TD3 learns a bounded
correction to the observation-only servo, ``jigless/BlockPlaceResidual-v0``; the critics first fitted on
300 noisy servo episodes, the actor's corrections penalised, α_rel 1 — the correction cannot throw the
block, and at 5 the cost preferred hovering above the goal to the servo's placements) or ``direct`` (the
paper's: TD3 from scratch commands the arm, ``jigless/BlockPlace-v0``, α_rel 5 against throwing). A run's
``--config`` file and options override the preset."""


def preset(name: str) -> dict[str, dict[str, Any]]:
    """A copy of :data:`PRESETS` ``[name]`` ({"td3": ..., "env": ...})."""
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; valid: {', '.join(PRESETS)}")
    return json.loads(json.dumps(PRESETS[name]))


__all__ = ["PRESETS", "preset"]
