"""One evaluation episode of seed 002's TD3 block placer as ``jigless bench seed002`` runs it, re-run alone.

The bench evaluates in ``n_envs`` worker processes: every control step the policy decides for a batch of
``n_envs`` observations. A network's output for one row does not depend on the other rows, but a batch of
one takes another kernel path than a batch of two (the actions differ in the last bit, 1e-7), so the replay
decides on its observation repeated ``n_envs`` times: the bench's kernel path, the bench's actions. Episode
``i`` of a set is reset, as in :class:`~jigless.training.td3_eval.Scheduled`, with seed
:func:`~jigless.runs.campaign.trial_seed` ``(seed, i)`` on structure ``i``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from jigless.runs.block_episode import film_episode
from jigless.runs.campaign import trial_seed

if TYPE_CHECKING:
    from jigless.sim.recording import Recorder

SETS = ("test", "held_out", "servo_held_out")
"""The bench's episode sets (the servo's is the held-out set without the policy)."""


def td3_config(policy: Path, set_name: str, episodes: int, seed: int, n_envs: int) -> dict[str, Any]:
    """What a replay of one of the bench's episodes needs besides the structure's index."""
    return {
        "policy": str(policy.resolve()),
        "set": set_name,
        "episodes": episodes,
        "seed": seed,
        "n_envs": n_envs,
    }


def episode_structures(env_info: dict[str, Any], set_name: str, episodes: int, seed: int) -> list[Any]:
    """The structures of the bench's set ``set_name`` (``env_info``: the policy record's ``env``)."""
    from jigless.envs.block_place import BlockPlaceConfig, task_structures, train_test_structures
    from jigless.learning.jsonio import dataclass_from_dict

    cfg = dataclass_from_dict(BlockPlaceConfig, env_info.get("config", {}))
    train, test = train_test_structures(cfg, int(env_info["n_train"]), int(env_info["n_test"]))
    if set_name == "test":
        return test[:episodes]
    return task_structures(episodes, seed, cfg, exclude=train)


def replay_td3_episode(config: dict[str, Any], structure: int, rec: Recorder) -> dict[str, Any]:
    """Re-run episode ``structure`` of ``config`` (see :func:`td3_config`), filmed through ``rec``'s sink
    (its last frame left in ``rec.last_frame``); the episode's final record."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import TD3

    import jigless.envs  # noqa: F401  (registers the jigless/... ids)
    from jigless.envs.block_place import BlockPlaceConfig
    from jigless.envs.block_residual import BlockPlaceResidualEnv, ZeroResidual
    from jigless.learning.jsonio import dataclass_from_dict

    policy = Path(config["policy"])
    env_info = json.loads(policy.with_suffix(".json").read_text())["config"]["env"]
    cfg = dataclass_from_dict(BlockPlaceConfig, env_info.get("config", {}))
    name, n = str(config["set"]), int(config["n_envs"])
    structures = episode_structures(env_info, name, int(config["episodes"]), int(config["seed"]))
    servo = name.startswith("servo")
    # the servo alone is the residual environment with a zero correction (the bench's servo rows)
    env = (
        BlockPlaceResidualEnv(structures, cfg)
        if servo
        else gym.make(str(env_info["id"]), structures=structures, config=cfg)
    )
    model: Any = ZeroResidual() if servo else TD3.load(policy, device="cpu")

    def act(obs: Any) -> Any:
        batch = np.repeat(np.asarray(obs)[None, :], n, axis=0)  # (the bench's batch: its kernel path)
        return model.predict(batch, deterministic=True)[0][0]

    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # (as the bench)
    try:
        sink = rec.sink or (lambda _f: None)
        ep = film_episode(
            env,
            act,
            trial_seed(int(config["seed"]), structure),
            structure,
            sink,
            cfg.cell.control_hz,
            rec.title,
        )
    finally:
        torch.set_num_threads(threads)
        env.close()
    rec.last_frame, rec.frames = ep.last, ep.frames
    return {k: float(v) for k, v in ep.final.items()}
