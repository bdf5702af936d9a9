"""`jigless train grasp|place`: deep Q-learning of the grasp and place models on a product (seed 000 §IV.C).

Each episode: one staged situation (a part near its feeder slot, or a grasped part over its centred
target), one heightmap, one ε-greedy action (within the action prior, if used), one executed grasp or
place, equation (1)'s or (2)'s reward, one optimiser step on a replay batch. Checkpoints every
``checkpoint_every`` episodes (network, optimiser, counters); a resumed run continues from the last one
with a fresh replay buffer (heightmaps are too large to checkpoint: 400 of them are 80 MB). Logs go to
``episodes.csv`` and, where the ``tensorboard`` package is installed, to TensorBoard (``tb/``).
"""

from __future__ import annotations

import csv
import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from jigless.cad.plan import AssemblyPlan
from jigless.cad.product import Product
from jigless.envs.grasp import GraspEnv, GraspEnvConfig
from jigless.envs.place import PlaceEnv, PlaceEnvConfig
from jigless.errors import ConfigError
from jigless.learning.heightmap_dqn import Learner, QNetConfig
from jigless.learning.stn import SpatialTransformer, compensate
from jigless.learning.stn import load as load_stn
from jigless.sim.config import CellConfig
from jigless.skills.learned import footprint_region, region_centre
from jigless.skills.place_prior import place_head


@dataclass(frozen=True)
class QTrainRun:
    """kind: "grasp" or "place"; episodes: training episodes; eval_episodes: greedy tests at the end;
    buffer, batch: replay; eps_*: the linear ε schedule; use_prior: explore and act within the action
    prior (eq. 3–4); positive_fraction: share of each replay batch drawn from rewarded transitions;
    updates_per_episode: optimiser steps per episode; failure_penalty: the count-based exploration of
    :class:`Learner` (0: off; None: 0.5 for the place model, whose training scene is fixed, 0 for the
    grasp model, whose parts lie at random offsets); checkpoint_every: episodes between checkpoints; seed;
    env settings of each kind; net: the Q-network (optimistic: untried actions start at Q = 0.5, between
    a failure's 0 and a success's 1, so that a found success is exploited while failures are left).

    The defaults came from runs on stack4-plastic: with one update per episode (batch 4, ε 0.5 → 0.05, no
    optimism) the place model earned 0 rewards in 400 episodes; with optimism the greedy choice sweeps the
    prior, and 8 updates a step push a failed action down fast enough that it is not repeated dozens of
    times (the shaft-into-bottom place, ±0.7 mm wide, was found in < 60 episodes)."""

    kind: str = "grasp"
    episodes: int = 500
    eval_episodes: int = 40
    buffer: int = 400
    batch: int = 8
    eps_start: float = 0.1
    eps_end: float = 0.05
    eps_steps: int = 2000
    use_prior: bool = True
    positive_fraction: float = 0.25
    updates_per_episode: int = 8
    failure_penalty: float | None = None
    checkpoint_every: int = 50
    val_every: int = 0
    """Episodes between validation rounds (0: none; the last network is the model). With rounds, the model
    is the network of the round with the most validation successes, ties to the smaller mean placing
    error, then to the earlier round."""
    val_episodes: int = 20
    """Greedy episodes per validation round, the same draws every round, drawn from a stream that neither
    training ([seed, episode]) nor the end's tests ([seed, 10⁶ + k]) draw from: [seed, 2·10⁶ + k]."""
    seed: int = 0
    grasp_env: GraspEnvConfig = field(default_factory=GraspEnvConfig)
    place_env: PlaceEnvConfig = field(default_factory=PlaceEnvConfig)
    net: QNetConfig = field(default_factory=lambda: QNetConfig(init_q=0.5))


def view_offsets(env: PlaceEnv, stn: SpatialTransformer, repeats: int = 2) -> dict[int, tuple[float, float]]:
    """Per place head, where the STN puts a target that is exactly centred [m] — in the place model's own
    training views (the grasped part held over its target, as the place episodes stage it). The learned
    place subtracts it from every estimate, so that its last view is centred as the model's training views
    were (without it the view kept a bias of −0.6 to −0.9 mm in y on both products)."""
    area = env.cfg.assembly_area
    out: dict[int, tuple[float, float]] = {}
    rng = np.random.default_rng(0)
    for k in range(1, len(env.plan.steps)):
        est = []
        for _ in range(repeats):
            env.np_random = rng
            _obs, info = env.reset(options={"step": k})
            hm = info["heightmap"]
            with torch.no_grad():
                th = stn.theta(torch.from_numpy(hm.data)[None, None]).numpy().astype(np.float64)
            cx, cy, _ = compensate((area[0], area[1], 0.0), th, hm.pixel_m, hm.data.shape[0])
            est.append((cx - env.target_xy[0], cy - env.target_xy[1]))
        m = np.mean(est, axis=0)
        out[place_head(k)] = (float(m[0]), float(m[1]))
    return out


def _view_offsets(env: PlaceEnv) -> dict[str, list[float]]:
    """:func:`view_offsets` with the STN in use, for a weight file's meta; none without STN weights."""
    from jigless.skills.learned import weights_file

    try:
        stn = load_stn(weights_file("stn.pt")).eval()
    except ConfigError:
        return {}
    return {str(k): [v[0], v[1]] for k, v in view_offsets(env, stn).items()}


def prior_name(run: QTrainRun) -> str:
    """The action prior a run explores and acts within: "cad" (:func:`cad_place_prior`), "eq3" or "none"."""
    if not run.use_prior:
        return "none"
    return "cad" if run.kind == "place" and run.place_env.cad_prior else "eq3"


def _failure_penalty(run: QTrainRun) -> float:
    if run.failure_penalty is not None:
        return run.failure_penalty
    return 0.5 if run.kind == "place" else 0.0


def _writer(out_dir: Path) -> Any:
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # tensorboard not installed: the CSV log is the record
        return None
    return SummaryWriter(str(out_dir / "tb"))


def train_q(
    product: Product,
    plan: AssemblyPlan,
    run: QTrainRun,
    out_dir: Path,
    resume: bool = True,
    progress: Callable[[int, float], None] | None = None,
    cfg: CellConfig | None = None,
) -> dict[str, Any]:
    """Train into ``out_dir`` (``<kind>.pt``, ``episodes.csv``, ``metrics.json``, ``learning.png``)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    env, learner, run = env_and_learner(product, plan, run, cfg)
    ckpt = out_dir / "checkpoint.pt"
    log = out_dir / "episodes.csv"
    val_log = out_dir / "validation.csv"
    start = 0
    best: dict[str, Any] | None = None
    if resume and ckpt.exists():
        blob = torch.load(ckpt, map_location="cpu", weights_only=False)
        learner.net.load_state_dict(blob["net"])
        learner.opt.load_state_dict(blob["opt"])
        learner.steps = int(blob["steps"])
        start = int(blob["episode"])
        best = blob.get("best")
    else:
        log.write_text("episode,case,rotation,row,col,reward,loss,epsilon,sim_s\n")
        if run.val_every:
            val_log.write_text("episode,successes,episodes,mean_error_m\n")
    writer = _writer(out_dir)
    t0 = time.perf_counter()
    for ep in range(start, run.episodes):
        rng = np.random.default_rng([run.seed, ep])
        learner.rng = np.random.default_rng([run.seed, ep, 1])
        ts = env.cell.time
        env.np_random = rng
        _obs, info = env.reset()
        hm, head = info["heightmap"], info["head"]
        a = learner.act(hm.data, prior=info["prior"], head=head)
        _obs, r, _done, _trunc, _ = env.step(a)
        r = float(r)
        learner.remember(hm.data, a, r, head)
        loss = float(np.mean([learner.learn() for _ in range(run.updates_per_episode)]))
        with log.open("a") as f:
            f.write(
                f"{ep},{info['case']},{a[0]},{a[1]},{a[2]},{r:.5f},{loss:.6f},{learner.epsilon():.4f},"
                f"{env.cell.time - ts:.3f}\n"
            )
        if writer is not None:
            writer.add_scalar(f"{run.kind}/reward", r, ep)
            writer.add_scalar(f"{run.kind}/loss", loss, ep)
            writer.add_scalar(f"{run.kind}/epsilon", learner.epsilon(), ep)
        if run.val_every and ((ep + 1) % run.val_every == 0 or ep + 1 == run.episodes):
            wins, err = validate(env, learner, run)
            with val_log.open("a") as f:
                f.write(f"{ep + 1},{wins},{run.val_episodes},{err:.7f}\n")
            if best is None or (wins, -err) > (best["successes"], -best["mean_error_m"]):
                state = {k: v.detach().clone() for k, v in learner.net.state_dict().items()}
                best = {"episode": ep + 1, "successes": wins, "mean_error_m": err, "net": state}
            if writer is not None:
                writer.add_scalar(f"{run.kind}/val_success", wins / run.val_episodes, ep)
        if (ep + 1) % run.checkpoint_every == 0 or ep + 1 == run.episodes:
            blob = {"net": learner.net.state_dict(), "opt": learner.opt.state_dict(), "best": best}
            torch.save({**blob, "steps": learner.steps, "episode": ep + 1}, ckpt.with_suffix(".tmp"))
            ckpt.with_suffix(".tmp").replace(ckpt)
        if progress is not None:
            progress(ep + 1, r)
    train_s = time.perf_counter() - t0
    meta: dict[str, Any] = {"prior": prior_name(run), "kind": run.kind, "view": asdict(env.view)}
    if isinstance(env, PlaceEnv) and not run.place_env.random_target:
        meta["view_offsets_m"] = _view_offsets(env)
    selected = None
    if best is not None:  # the validation's choice, not the last network
        learner.net.load_state_dict(best["net"])
        selected = {k: best[k] for k in ("episode", "successes", "mean_error_m")}
        meta["selected"] = {**selected, "val_episodes": run.val_episodes}
    learner.save(out_dir / f"{run.kind}.pt", meta)
    # the skills' decision, on episodes the training never drew
    rewards = [r for r, _info in greedy_episodes(env, learner, run.seed, TEST_STREAM, run.eval_episodes)]
    metrics = {
        "episodes": run.episodes,
        "train_s": train_s,
        "eval_mean_reward": float(np.mean(rewards)) if rewards else None,
        "eval_success_rate": float(np.mean([r > 0 for r in rewards])) if rewards else None,
        "selected": selected,
        "run": asdict(run),
        "product_path": str(product.source) if product.source else None,
    }
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2))
    plot_curve(log, out_dir / "learning.png", f"{run.kind} reward (eq. {1 if run.kind == 'grasp' else 2})")
    if writer is not None:
        writer.close()
    env.close()
    return metrics


TEST_STREAM = 10**6
"""The end's greedy tests draw their episodes from [seed, TEST_STREAM + k]."""
VAL_STREAM = 2 * 10**6
"""Validation episodes draw from [seed, VAL_STREAM + k]."""


def env_and_learner(
    product: Product, plan: AssemblyPlan, run: QTrainRun, cfg: CellConfig | None = None
) -> tuple[GraspEnv | PlaceEnv, Learner, QTrainRun]:
    """The training environment of ``run`` (a fixed cell: no restart between episodes), a fresh learner
    and the run with the network's heads set (the place model: one per placing step)."""
    env: GraspEnv | PlaceEnv
    if run.kind == "grasp":
        env = GraspEnv(product, plan, cfg, run.grasp_env, restart=False)
    elif run.kind == "place":
        env = PlaceEnv(product, plan, cfg, run.place_env, restart=False)
        run = replace(run, net=replace(run.net, heads=len(plan.steps) - 1))  # one head per placing step
    else:
        raise ConfigError(f"unknown model kind {run.kind!r}; valid: grasp, place")
    learner = Learner(
        run.net,
        run.seed,
        run.buffer,
        run.batch,
        run.eps_start,
        run.eps_end,
        run.eps_steps,
        run.use_prior,
        run.positive_fraction,
        _failure_penalty(run),
    )
    return env, learner, run


def skill_decision(
    env: GraspEnv | PlaceEnv, learner: Learner, info: dict[str, Any]
) -> tuple[int, float, float]:
    """The action the learned skill takes on the episode ``info`` describes: :meth:`Learner.decide`; for
    the place model, at the centre (in the map's cells) of the prior's region under the chosen point — the
    mating face the model chose, where :class:`~jigless.skills.learned.LearnedPlace` aims. (A place at the
    model's own point is not what the skill does: validated that way, a run's rounds at 100–400 episodes
    each failed 6 of 20 episodes, tops landed off the shaft; at the face's centre a 600-episode network
    placed every top.)"""
    k, row, col = learner.decide(info["heightmap"].data, prior=info["prior"], head=info["head"])
    if isinstance(env, PlaceEnv) and info["prior"] is not None:
        region = footprint_region(info["prior"], (row, col), snap=True)
        if region is not None:
            return (k, *region_centre(region))
    return k, row, col


def greedy_episodes(
    env: GraspEnv | PlaceEnv, learner: Learner, seed: int, stream: int, n: int
) -> list[tuple[float, dict[str, Any]]]:
    """(reward, step info) of the skill's decisions (:func:`skill_decision`) on episodes [seed, stream + k],
    k < ``n``."""
    out = []
    for k in range(n):
        env.np_random = np.random.default_rng([seed, stream + k])
        _obs, info = env.reset()
        _obs, r, _done, _trunc, step_info = env.step(skill_decision(env, learner, info))
        out.append((float(r), step_info))
    return out


def validate(env: GraspEnv | PlaceEnv, learner: Learner, run: QTrainRun) -> tuple[int, float]:
    """(successes, mean horizontal error [m] of the placed or grasped part, where the env reports one)
    of the skill's decisions (:func:`skill_decision`) on the run's validation episodes."""
    done = greedy_episodes(env, learner, run.seed, VAL_STREAM, run.val_episodes)
    errors = [float(info["error_xy_m"]) for _r, info in done if "error_xy_m" in info]
    return sum(r > 0 for r, _info in done), float(np.mean(errors)) if errors else 0.0


def episode_rewards(log: Path) -> np.ndarray:
    """The reward column of an ``episodes.csv``."""
    with log.open() as f:
        return np.array([float(x["reward"]) for x in csv.DictReader(f)])


def moving_mean(values: np.ndarray, window: int) -> tuple[np.ndarray, np.ndarray]:
    """(index of each window's last value, mean over the window); the window shrinks to short series."""
    if len(values) == 0:
        return np.zeros(0), np.zeros(0)
    k = max(1, min(window, len(values)))
    return np.arange(k - 1, len(values)), np.convolve(values, np.ones(k) / k, mode="valid")


def read_curve(log: Path, window: int = 25) -> tuple[np.ndarray, np.ndarray]:
    """(episode, moving mean of the reward) from an ``episodes.csv``."""
    return moving_mean(episode_rewards(log), window)


def plot_curve(log: Path, path: Path, label: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x, y = read_curve(log)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(x, y)
    ax.set_xlabel("episode")
    ax.set_ylabel(f"{label}, moving mean of 25")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
