"""The environments of a TD3 run (:class:`EnvSource`; the block placer's: :func:`block_place_source`) and
evaluating a policy on a fixed set of structures: one episode each, deterministic actions, vectorised.

Episode ``i`` (structure ``i`` of the evaluation set) is reset with
``options={"structure": i}`` and seed :func:`episode_seed` ``(base, i)``, so an evaluation is reproducible
whatever the number of worker processes: which worker runs an episode changes nothing of its result. The
workers (a :class:`~stable_baselines3.common.vec_env.SubprocVecEnv`) run structures ``k, k + n, k + 2n, …``;
a worker whose share is done idles without simulating until the others finish.

:func:`summarize` turns the episodes' ``info["final"]`` records into the figures of seed 002's Figure 9
(:data:`FIG9_KEYS`: mean cost and block-centre position error with their 5 and 95 % percentiles) and the
accuracy figures of the bench.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol, TypeVar

import gymnasium as gym
import numpy as np
from numpy.typing import NDArray
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecEnv

from jigless.errors import ConfigError
from jigless.learning.jsonio import dataclass_from_dict

T = TypeVar("T")

EnvMaker = str | Callable[..., gym.Env]
"""Where environments come from: a Gymnasium id (registered when :mod:`jigless.envs` is imported) or a
picklable callable taking the keyword arguments."""

FINAL_KEYS = ("cost", "position_error_m", "orientation_error_deg", "first_block_displacement_m", "pose_cost")
"""What an episode's ``info["final"]`` holds (the block-placing environment's contract)."""

FIG9_KEYS = (
    "cost_mean",
    "cost_p5",
    "cost_p95",
    "position_error_mm_mean",
    "position_error_mm_p5",
    "position_error_mm_p95",
)
"""Seed 002 Figure 9: mean episode cost (left) and block-centre position error [mm] (right) with the
5–95 % percentile band, over the evaluation structures."""

SEED_STRIDE = 1_000_003
"""Episode i under seed base s is reset with seed s·SEED_STRIDE + i (the campaigns' rule,
:func:`jigless.runs.campaign.trial_seed`, not imported: its module loads the whole simulator)."""

SUCCESS_MM = (8.0, 2.0)
"""Position-error thresholds of the success rates [mm]: the paper's 8 mm and a 2 mm fit."""


class Predictor(Protocol):
    """What an evaluation needs of a policy (an SB3 model or its policy)."""

    def predict(self, observation: Any, *, deterministic: bool = ...) -> tuple[Any, Any]: ...


def episode_seed(base: int, index: int) -> int:
    """The reset seed of evaluation episode ``index`` (structure ``index``) under seed ``base``."""
    return base * SEED_STRIDE + index


def make_env(make: EnvMaker, kwargs: Mapping[str, Any]) -> gym.Env:
    """One environment: ``gymnasium.make(make, **kwargs)`` for an id, else ``make(**kwargs)``."""
    if isinstance(make, str):
        import jigless.envs  # noqa: F401  (registers the jigless/... ids in this process)

        return gym.make(make, **kwargs)
    return make(**kwargs)


class Scheduled(gym.Wrapper):
    """Runs a given list of evaluation episodes, one per reset (the vector env's automatic resets
    included), then idles: an idle reset returns the last observation and an idle step ends at once without
    stepping the simulation. ``info["structure"]`` names the episode a step belongs to (-1: idle)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self._queue: list[int] = []
        self._base = 0
        self._current = -1
        self._last_obs: Any = None

    def schedule(self, indices: Sequence[int], base: int) -> None:
        """Episodes to run next: structures ``indices``, seeds from ``base``."""
        self._queue = list(indices)
        self._base = base
        self._current = -1

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        if not self._queue:
            self._current = -1
            if self._last_obs is None:  # (never run: a plain reset gives a valid observation)
                self._last_obs, _ = self.env.reset(seed=0, options={"structure": 0})
            return self._last_obs, {"structure": -1}
        self._current = self._queue.pop(0)
        obs, info = self.env.reset(
            seed=episode_seed(self._base, self._current), options={"structure": self._current}
        )
        self._last_obs = obs
        return obs, {**info, "structure": self._current}

    def step(self, action: Any) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        if self._current < 0:
            return self._last_obs, 0.0, True, False, {"structure": -1}
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._last_obs = obs
        return obs, reward, terminated, truncated, {**info, "structure": self._current}


@dataclass(frozen=True)
class EnvSource:
    """Where a run's environments come from.

    Attributes:
        make: a Gymnasium id or a picklable callable (:data:`EnvMaker`).
        train_kwargs: keyword arguments of the training envs (the training structures).
        eval_kwargs: those of the evaluation envs (the unseen test structures, indices 0..n_eval-1).
        n_eval: number of evaluation structures.
        demonstrator: makes one episode's demonstrator (observation → action), or None
            (:mod:`jigless.training.td3_demos`).
        info: JSON description, recorded in ``config.json`` and the policy's record (the bench rebuilds
            the environments from it).
    """

    make: EnvMaker
    train_kwargs: Mapping[str, Any] = field(default_factory=dict)
    eval_kwargs: Mapping[str, Any] = field(default_factory=dict)
    n_eval: int = 1
    demonstrator: Callable[[], Callable[[Any], Any]] | None = None
    info: Mapping[str, Any] = field(default_factory=dict)


BLOCK_PLACE_ID = "jigless/BlockPlace-v0"
RESIDUAL_ID = "jigless/BlockPlaceResidual-v0"
"""The block placer's two environments: the policy commands the arm (the paper's), or corrects the servo."""
BLOCK_PLACE_IDS = (BLOCK_PLACE_ID, RESIDUAL_ID)


DEFAULT_SETS = {"n_train": 10_000, "n_test": 1_000, "n_val": 200}
"""The block placer's structure counts: the paper's 10 000 training and 1 000 test structures, and ours,
200 validation structures for the evaluations during training."""


def block_place_source(
    n_train: int = 10_000,
    n_test: int = 1_000,
    config: Mapping[str, Any] | None = None,
    n_val: int = 200,
    env_id: str = BLOCK_PLACE_ID,
) -> EnvSource:
    """The paper's task: ``jigless/BlockPlace-v0`` on ``n_train`` training structures, evaluated during
    training on ``n_val`` validation structures (:func:`jigless.envs.block_place.validation_structures`,
    none a training or a test one), the ``n_test`` test structures kept for the bench
    (:func:`jigless.envs.block_place.train_test_structures`: the config's block and clearance, structures
    the gripper can start from); every env made with the ``BlockPlaceConfig`` that ``config`` (its
    ``asdict`` form, partial or empty) describes; ``env_id`` one of :data:`BLOCK_PLACE_IDS`. The
    demonstrator of :data:`BLOCK_PLACE_ID` is the observation-only servo; that of :data:`RESIDUAL_ID` the
    zero correction (the servo alone, :func:`jigless.envs.block_residual.zero_correction`)."""
    if env_id not in BLOCK_PLACE_IDS:
        raise ConfigError(
            f"unknown block-placing environment {env_id!r}; valid: {', '.join(BLOCK_PLACE_IDS)}"
        )
    from jigless.envs.block_place import BlockPlaceConfig, train_test_structures, validation_structures
    from jigless.envs.block_residual import zero_correction
    from jigless.envs.block_servo import Servo

    cfg = dataclass_from_dict(BlockPlaceConfig, config or {})
    train, test = train_test_structures(cfg, n_train=n_train, n_test=n_test)
    val = validation_structures(cfg, n_val, exclude=[*train, *test])
    servo = functools.partial(Servo, cfg.area_centre, cfg.cell.robot)
    zero: Callable[[], Callable[[Any], Any]] = lambda: zero_correction  # noqa: E731
    return EnvSource(
        make=env_id,
        train_kwargs={"structures": train, "config": cfg},
        eval_kwargs={"structures": val, "config": cfg},
        n_eval=len(val),
        demonstrator=servo if env_id == BLOCK_PLACE_ID else zero,
        info={
            "id": env_id,
            "n_train": n_train,
            "n_test": n_test,
            "n_val": n_val,
            "config": asdict(cfg),
        },
    )


def source_from_info(info: Mapping[str, Any]) -> EnvSource:
    """The environments a run's ``env`` record (``config.json``, the policy's record) describes."""
    if info.get("id") not in BLOCK_PLACE_IDS:
        raise ConfigError(
            f"no way to rebuild the environments of {dict(info)}: only {', '.join(BLOCK_PLACE_IDS)} runs"
        )
    n_val = int(info.get("n_val", DEFAULT_SETS["n_val"]))
    return block_place_source(
        int(info["n_train"]), int(info["n_test"]), info.get("config"), n_val, str(info["id"])
    )


def _scheduled_env(make: EnvMaker, kwargs: Mapping[str, Any]) -> gym.Env:
    return Scheduled(make_env(make, kwargs))


def vec_env(
    fns: Sequence[Callable[[], gym.Env]], start_method: str | None = None, subprocess: bool = True
) -> VecEnv:
    """``fns`` as a vector env: worker processes (SB3's default start method unless ``start_method``) or,
    for one env or ``subprocess=False``, in this process."""
    if subprocess and len(fns) > 1:
        return SubprocVecEnv(list(fns), start_method=start_method)
    return DummyVecEnv(list(fns))


def close_quietly(envs: VecEnv) -> None:
    """Close ``envs``; workers that already exited (Ctrl-C reaches them too) are reaped, not an error."""
    try:
        envs.close()
    except (OSError, EOFError):
        for p in getattr(envs, "processes", []):
            if p.is_alive():
                p.terminate()
            p.join(timeout=5)


def eval_envs(
    make: EnvMaker, kwargs: Mapping[str, Any], n_envs: int, start_method: str | None = None
) -> VecEnv:
    """``n_envs`` evaluation workers, each a :class:`Scheduled` environment made with ``kwargs``."""
    return vec_env([functools.partial(_scheduled_env, make, dict(kwargs))] * n_envs, start_method)


def evaluate(
    policy: Predictor,
    envs: VecEnv,
    n: int,
    base_seed: int,
    tick: Callable[[int], None] | None = None,
) -> list[dict[str, float]]:
    """Run evaluation episodes 0..n-1 on ``envs`` (made by :func:`eval_envs`) with deterministic actions;
    returns each episode's ``info["final"]`` in structure order. ``tick(done)`` after each episode."""
    if n < 1:
        raise ConfigError(f"an evaluation needs at least one episode, got {n}")
    k = envs.num_envs
    for w in range(k):
        envs.env_method("schedule", list(range(w, n, k)), base_seed, indices=[w])
    obs = envs.reset()
    finals: dict[int, dict[str, float]] = {}
    while len(finals) < n:
        actions, _ = policy.predict(obs, deterministic=True)
        obs, _rewards, dones, infos = envs.step(actions)
        for done, info in zip(dones, infos, strict=True):
            i = int(info.get("structure", -1))
            if not done or i < 0:
                continue
            if "final" not in info:
                raise ConfigError(f"episode {i} ended without info['final'] (the environment's contract)")
            finals[i] = {key: float(info["final"][key]) for key in FINAL_KEYS}
            if tick is not None:
                tick(len(finals))
    return [finals[i] for i in range(n)]


def _stats(prefix: str, x: NDArray[np.float64]) -> dict[str, float]:
    p5, p95 = np.percentile(x, [5.0, 95.0])
    return {f"{prefix}_mean": float(np.mean(x)), f"{prefix}_p5": float(p5), f"{prefix}_p95": float(p95)}


def summarize(finals: Sequence[Mapping[str, float]]) -> dict[str, float]:
    """The figures of an evaluation: :data:`FIG9_KEYS`, orientation error [°] and first-block displacement
    [mm] (mean, p5, p95), the success rates at :data:`SUCCESS_MM` (``success_rate_8mm``, ...) and
    ``episodes``."""
    if not finals:
        raise ConfigError("no evaluation episodes to summarise")

    def col(key: str) -> NDArray[np.float64]:
        return np.array([f[key] for f in finals], dtype=np.float64)

    pos_mm = 1e3 * col("position_error_m")
    out: dict[str, float] = {
        **_stats("cost", col("cost")),
        **_stats("position_error_mm", pos_mm),
        **_stats("orientation_error_deg", col("orientation_error_deg")),
        **_stats("first_block_displacement_mm", 1e3 * col("first_block_displacement_m")),
        "pose_cost_mean": float(np.mean(col("pose_cost"))),
    }
    for mm in SUCCESS_MM:
        out[f"success_rate_{mm:g}mm"] = float(np.mean(pos_mm < mm))
    out["episodes"] = len(finals)
    return out
