"""One tactile joining of seed 002 §3.6 (``jigless/BlockJoin-v0``): a pure function of (the controller, the
tactile model, the bench seed that drew the held-out structures, the trial).

``jigless bench seed002-tactile`` runs them through :func:`joining_set`, :func:`joiner` and
:func:`join_trial`, and names each controller's configuration (:func:`joining_config`) in its run
directory, so that :func:`replay_joining` re-runs and films any one of them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from jigless.runs.block_episode import film_episode
from jigless.runs.campaign import trial_seed

if TYPE_CHECKING:
    from jigless.envs.block_join import BlockJoinConfig, BlockJoinEnv
    from jigless.learning.tactile_model import TactileModel
    from jigless.sim.recording import Recorder

PLANNERS = ("cem_contact", "cem_paper", "cem_contact_untouched")
"""The controllers that plan over the learned tactile model."""


@dataclass
class JoiningSet:
    """The joinings of a bench run: the task, its held-out structures, the environment and the model."""

    cfg: BlockJoinConfig
    structures: list[Any]
    env: BlockJoinEnv
    model: TactileModel | None


def joining_set(model_dir: Path, n_train: int, trials: int, seed: int, need_model: bool) -> JoiningSet:
    """``trials`` held-out structures drawn from ``seed`` (none of the ``n_train`` the model's data came
    from), their environment, and the model of ``model_dir`` where ``need_model``."""
    from jigless.envs.block_join import BlockJoinConfig, BlockJoinEnv, join_structures
    from jigless.learning.tactile_model import TactileModel
    from jigless.sim.structures import TRAIN_SEED

    cfg = BlockJoinConfig()
    train = join_structures(n_train, TRAIN_SEED, cfg)
    structures = join_structures(trials, seed, cfg, exclude=train)
    model = TactileModel.load(model_dir / "model") if need_model else None
    return JoiningSet(cfg, structures, BlockJoinEnv(structures, cfg), model)


def joiner(name: str, js: JoiningSet, i: int, seed: int, contact_weight: float) -> Callable[[Any], Any]:
    """Controller ``name`` for trial ``i`` (its planner's randomness drawn from ``seed``)."""
    from jigless.envs.join_controllers import CEMJoinConfig, CEMJoiner, ScriptedJoiner

    if name == "scripted":
        return ScriptedJoiner(js.cfg)
    if js.model is None:
        raise ValueError(f"controller {name} needs the tactile model")
    w = 0.0 if name == "cem_paper" else contact_weight
    return CEMJoiner(
        js.model,
        js.structures[i],
        js.env.block,
        js.cfg,
        CEMJoinConfig(contact_weight=w),
        np.random.default_rng(seed),
    )


def untouched_images(cfg: BlockJoinConfig) -> Any:
    """Both fingers' reference images: what ``cem_contact_untouched`` sees instead of the real ones."""
    from jigless.sim.tactile_render import DigitRenderer

    assert cfg.cell.tactile is not None
    reference = DigitRenderer(cfg.cell.tactile).reference()
    return np.stack([reference, reference])


def join_trial(
    env: Any, ctl: Any, obs: dict[str, Any], untouched: Any | None
) -> tuple[dict[str, Any], list[tuple[float, Any]]]:
    """One joining from the reset observation ``obs``: its evaluation with the controller's decision times,
    and the tactile frames it saw (time [s], images); with ``untouched`` the controller sees those images."""
    decide: list[float] = []
    frames: list[tuple[float, Any]] = []
    info: dict[str, Any] = {}
    done = False
    while not done:
        t0 = time.perf_counter()
        a = ctl(obs if untouched is None else {**obs, "tactile": untouched})
        decide.append(time.perf_counter() - t0)
        if len(frames) < 400:
            frames.append(((len(decide) - 1) / env.cfg.cell.control_hz, obs["tactile"]))
        obs, _r, term, trunc, info = env.step(a)
        done = term or trunc
    fin = dict(info["final"])
    fin["decision_ms_mean"] = 1e3 * float(np.mean(decide))
    fin["decision_ms_max"] = 1e3 * float(np.max(decide))
    return fin, frames


def td3_joiner(structures: list[Any], policy: Path) -> tuple[Any, Any, float]:
    """The shipped TD3 block placer on joining ``structures`` at their clearance, in its own task
    (``BlockPlaceResidualEnv``): (environment, policy, control rate [Hz])."""
    from dataclasses import replace

    from stable_baselines3 import TD3

    from jigless.envs.block_place import BlockPlaceConfig
    from jigless.envs.block_residual import BlockPlaceResidualEnv
    from jigless.learning.jsonio import dataclass_from_dict, load_json

    rec = load_json(policy.with_suffix(".json"), "a TD3 policy's record")
    base = dataclass_from_dict(BlockPlaceConfig, rec["config"]["env"].get("config", {}))
    env = BlockPlaceResidualEnv(structures, replace(base, clearance_m=structures[0].clearance_m))
    return env, TD3.load(policy, device="cpu"), base.cell.control_hz


def td3_row(
    final: dict[str, Any], tol: BlockJoinConfig, control_hz: float, decide_s: list[float]
) -> dict[str, Any]:
    """A TD3 episode's record as a joining: its final record judged by the joining tolerances (jammed:
    resting more than the seating tolerance above its seat), its time and decision times."""
    height, lateral = float(final["height_error_m"]), float(final["lateral_error_m"])
    joined = tol.joined(height, lateral, final["orientation_error_deg"], final["first_block_displacement_m"])
    return {
        **{k: float(v) for k, v in final.items()},
        "joined": bool(joined),
        "jammed": bool(not joined and height > tol.seat_tol_m),
        "time_s": float(final["steps"]) / control_hz,
        "decision_ms_mean": 1e3 * float(np.mean(decide_s)) if decide_s else 0.0,
        "decision_ms_max": 1e3 * float(np.max(decide_s)) if decide_s else 0.0,
    }


def joining_config(
    controller: str,
    model_dir: Path,
    n_train: int,
    trials: int,
    seed: int,
    contact_weight: float,
    policy: Path | None = None,
) -> dict[str, Any]:
    """What a replay of one of the bench's joinings needs besides the trial number (``policy``: the TD3
    placer's file, for its rows)."""
    return {
        **({"policy": str(policy.resolve())} if policy is not None else {}),
        "controller": controller,
        "model": str(model_dir.resolve()),
        "n_train": n_train,
        "trials": trials,
        "seed": seed,
        "contact_weight": contact_weight,
    }


def replay_joining(config: dict[str, Any], trial: int, rec: Recorder) -> dict[str, Any]:
    """Re-run joining ``trial`` of ``config`` (see :func:`joining_config`), filmed through ``rec``'s sink
    (its last frame left in ``rec.last_frame``); the record's fields that the evaluation gives."""
    import torch

    name = str(config["controller"])
    js = joining_set(
        Path(config["model"]),
        int(config["n_train"]),
        int(config["trials"]),
        int(config["seed"]),
        name in PLANNERS,
    )
    seed = trial_seed(int(config["seed"]), trial)
    env, hz = js.env, js.cfg.cell.control_hz
    decide: Callable[[Any], Any]
    if name == "td3":  # the placer in its own task on the same structures (the bench's td3 rows)
        env, policy, hz = td3_joiner(js.structures, Path(config["policy"]))

        def decide(obs: Any) -> Any:
            return policy.predict(obs, deterministic=True)[0]

    else:
        ctl = joiner(name, js, trial, seed, float(config["contact_weight"]))
        untouched = untouched_images(js.cfg) if name.endswith("untouched") else None
        decide = ctl if untouched is None else (lambda obs: ctl({**obs, "tactile": untouched}))
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # (as the bench: the planner's decisions are the same on one thread)
    try:
        ep = film_episode(env, decide, seed, trial, rec.sink or (lambda _f: None), hz, rec.title)
    finally:
        torch.set_num_threads(threads)
        env.close()
        js.env.close()
    rec.last_frame, rec.frames = ep.last, ep.frames
    return td3_row(ep.final, js.cfg, hz, []) if name == "td3" else ep.final
