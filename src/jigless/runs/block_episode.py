"""Filming one episode of a block environment (seed 002: ``jigless/BlockPlace*``, ``jigless/BlockJoin-v0``):
a free camera on the first block, one frame per control step with the step and time written on it, the
fingers' tactile images inset where the observation has them. The episode is the environment's own (the
same reset seed and structure, the same actions), so a film is the episode it says it is."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from jigless.errors import ConfigError
from jigless.sim.recording import Frame, SceneFilm

TACTILE_SCALE = 3
"""The tactile images are drawn this many times their size (48 × 32 px each)."""


@dataclass
class Episode:
    """A filmed episode: its ``info["final"]`` record, the frames written and the last frame."""

    final: dict[str, Any]
    frames: int
    last: Frame


def block_cell(env: Any) -> Any:
    """The BlockCell of a block environment (a residual one wraps the placing one as ``inner``)."""
    e = env.unwrapped
    while not hasattr(e, "cell") and hasattr(e, "inner"):
        e = e.inner
    if not hasattr(e, "cell"):
        raise ConfigError(f"{type(env.unwrapped).__name__}: not a block environment with a cell to film")
    return e.cell


def tactile_inset(obs: Any) -> Frame | None:
    """Both fingers' tactile images side by side, enlarged; None for an observation without them."""
    if not isinstance(obs, dict) or "tactile" not in obs:
        return None
    imgs = np.asarray(obs["tactile"], dtype=np.uint8)
    row = np.concatenate([imgs[0], np.full((imgs.shape[1], 4, 3), 255, np.uint8), imgs[1]], axis=1)
    return np.ascontiguousarray(
        cv2.resize(row, None, fx=TACTILE_SCALE, fy=TACTILE_SCALE, interpolation=cv2.INTER_NEAREST)
    )


def film_episode(
    env: Any,
    act: Callable[[Any], Any],
    seed: int,
    structure: int,
    sink: Callable[[Frame], None],
    control_hz: float,
    title: str = "",
    hold: int = 15,
) -> Episode:
    """Reset ``env`` with ``seed`` on ``structure``, run ``act(obs)`` to the episode's end and film every
    control step into ``sink`` (the final state held ``hold`` frames)."""
    obs, _ = env.reset(seed=seed, options={"structure": structure})
    cell = block_cell(env)
    pos, _quat = cell.block_poses()  # (for the camera only: the film looks at the first block)
    film = SceneFilm(cell.model, cell.data, sink, pos[0] + np.array([0.0, 0.0, 0.05]), title=title)
    final: dict[str, Any] = {}
    try:
        k, done = 0, False
        while not done:
            film.frame(f"step {k} | t = {k / control_hz:4.1f} s", tactile_inset(obs), "tactile: left, right")
            obs, _r, term, trunc, info = env.step(act(obs))
            done = bool(term or trunc)
            final = dict(info.get("final", {}))
            k += 1
        last = film.frame(f"final state | t = {k / control_hz:4.1f} s", tactile_inset(obs), emit=False)
        for _ in range(hold):
            sink(last)
    finally:
        film.close()
    return Episode(final, film.frames + hold, last)
