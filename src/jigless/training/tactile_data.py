"""The tactile joining data of seed 002 §3.6: demonstrations, then their replays with perturbations.

The paper guided the real robot with ~10 demonstrated trajectories and replayed them with added
perturbations until it had 30 000 steps at 15 Hz. Here (``jigless/BlockJoin-v0``, training structures
only):

1. **Demonstrations**: the scripted joiner (:class:`jigless.envs.join_controllers.ScriptedJoiner`) on
   ``demos`` training structures, each from its own seeded start.
2. **Replays with perturbations**: each replay takes one demonstration's structure and start seed,
   perturbs the start (a new sideways offset and yaw drawn around it) and the executed commands
   (Ornstein–Uhlenbeck noise of a per-episode scale in [0, ``noise``], plus, in a ``shortcut`` fraction of
   the replays, a descent that does not wait for the alignment, at a speed drawn in [0.4, 1] of the full
   speed: the contacts, knocked blocks and jams the model must learn to foresee) until the data holds
   ``steps`` samples.

Each sample is one control step: the two tactile images, the ``robot`` and ``blocks`` observations (the
tracker's readings, never the simulator's poses) and the command that followed. The file is the format of
:mod:`jigless.training.tactile_train`: ``tactile`` (N, 2, H, W, 3) uint8, ``robot`` (N, 5), ``blocks``
(N, 9), ``action`` (N, 4) float32, ``episode`` (N,) int64, ``channels`` (a JSON list of the robot then
block channel names); plus ``demo`` (N,) bool (whether the episode is a demonstration) and a JSON of what
was collected (``data.json``). Written atomically.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from jigless.envs.block_join import (
    BLOCK_CHANNELS,
    ROBOT_CHANNELS,
    BlockJoinConfig,
    BlockJoinEnv,
    join_structures,
)
from jigless.envs.join_controllers import ScriptedJoiner
from jigless.errors import ConfigError
from jigless.sim.structures import TRAIN_SEED


@dataclass(frozen=True)
class TactileDataConfig:
    """What to collect.

    Attributes:
        steps: samples in all [-] (the paper's 30 000).
        demos: demonstrations [-] (the paper's ~10).
        noise: the largest per-episode scale of the commands' perturbation [-] (fractions of a full
            command).
        shortcut: fraction of the replays that descend without waiting for the alignment [-].
        n_structures: training structures the demonstrations are drawn from [-].
        seed: the draws' seed.
        env: the joining task.
    """

    steps: int = 30_000
    demos: int = 10
    noise: float = 0.6
    shortcut: float = 0.3
    n_structures: int = 200
    seed: int = 0
    env: BlockJoinConfig = field(default_factory=BlockJoinConfig)

    def __post_init__(self) -> None:
        if self.steps < 1 or self.demos < 1 or self.n_structures < 1:
            raise ConfigError("steps, demos and n_structures must be >= 1")
        if not 0.0 <= self.shortcut <= 1.0 or self.noise < 0:
            raise ConfigError("shortcut must lie in [0, 1] and noise be >= 0")


class _Perturbed:
    """The scripted joiner with Ornstein–Uhlenbeck noise on its commands (and, as a shortcut, a descent
    from the first step)."""

    def __init__(self, base: ScriptedJoiner, scale: float, shortcut: bool, rng: np.random.Generator) -> None:
        self.base, self.scale, self.rng = base, scale, rng
        self.noise = np.zeros(4)
        if shortcut:  # descend at once, at a drawn speed
            base.descending = True
            base.cfg = replace(base.cfg, descent=float(rng.uniform(0.4, 1.0)))

    def __call__(self, obs: dict[str, NDArray[np.float32]]) -> NDArray[np.float32]:
        a = self.base(obs)
        self.noise += 0.3 * (-self.noise) + self.scale * 0.5 * self.rng.normal(size=4)
        a[:4] = np.clip(a[:4] + self.noise, -1.0, 1.0)
        return a


def collect(
    out: Path, cfg: TactileDataConfig | None = None, progress: Callable[[int], None] | None = None
) -> dict[str, Any]:
    """Collect the data into ``out/data.npz`` (and ``out/data.json``); returns the record.
    ``progress`` is called with the samples collected after each episode."""
    c = cfg or TactileDataConfig()
    structures = join_structures(c.n_structures, TRAIN_SEED, c.env)
    env = BlockJoinEnv(structures, c.env)
    rng = np.random.default_rng(c.seed)
    demos = [(int(rng.integers(len(structures))), int(rng.integers(2**31))) for _ in range(c.demos)]
    cols: dict[str, list[Any]] = {k: [] for k in ("tactile", "robot", "blocks", "action", "episode", "demo")}
    t0, n, episode, joined, jammed = time.perf_counter(), 0, 0, 0, 0
    while n < c.steps:
        is_demo = episode < len(demos)
        structure, seed = demos[episode % len(demos)]
        if not is_demo:
            seed = int(rng.integers(2**31))  # a perturbed start around the demonstration's structure
        obs, _ = env.reset(seed=seed, options={"structure": structure})
        ctl: Callable[[dict[str, NDArray[np.float32]]], NDArray[np.float32]] = ScriptedJoiner(c.env)
        if not is_demo:
            assert isinstance(ctl, ScriptedJoiner)
            ctl = _Perturbed(ctl, float(rng.uniform(0.0, c.noise)), bool(rng.random() < c.shortcut), rng)
        done = False
        while not done:
            a = ctl(obs)
            if a[4] <= 0.5:
                for k in ("tactile", "robot", "blocks"):
                    cols[k].append(obs[k])
                cols["action"].append(a[:4].astype(np.float32))
                cols["episode"].append(episode)
                cols["demo"].append(is_demo)
                n += 1
            obs, _r, term, trunc, info = env.step(a)
            done = term or trunc
        joined += int(info["final"]["joined"])
        jammed += int(info["final"]["jammed"])
        episode += 1
        if progress is not None:
            progress(n)
    out.mkdir(parents=True, exist_ok=True)
    tmp = out / "data.tmp.npz"
    np.savez_compressed(
        tmp,
        tactile=np.stack(cols["tactile"]).astype(np.uint8),
        robot=np.stack(cols["robot"]).astype(np.float32),
        blocks=np.stack(cols["blocks"]).astype(np.float32),
        action=np.stack(cols["action"]).astype(np.float32),
        episode=np.asarray(cols["episode"], dtype=np.int64),
        demo=np.asarray(cols["demo"], dtype=bool),
        channels=np.array(json.dumps([*ROBOT_CHANNELS, *BLOCK_CHANNELS])),
    )
    os.replace(tmp, out / "data.npz")
    record = {
        "samples": n,
        "episodes": episode,
        "demonstrations": len(demos),
        "joined": joined,
        "jammed": jammed,
        "wall_s": time.perf_counter() - t0,
        "structures": sorted({s for s, _ in demos}),
        "config": {k: v for k, v in asdict(c).items() if k != "env"},
    }
    tmp_json = out / "data.tmp.json"
    tmp_json.write_text(json.dumps(record, indent=1))
    os.replace(tmp_json, out / "data.json")
    return record


__all__ = ["TactileDataConfig", "collect"]
