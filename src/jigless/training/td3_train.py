"""`jigless train td3`: Stable-Baselines3's TD3 on the block-placing task (seed 002 §3.3–3.4.2).

TD3 is SB3's (twin critics, target-policy smoothing, delayed actor updates), trained on vectorised
environments (``n_envs`` worker processes, one per core by default) with the paper's learning-rate schedule
(:func:`paper_lr`: 10^−4.5, divided by √10 at 40, 60, 80, 90 and 95 % of the run). Every ``eval_every``
steps the deterministic policy runs one episode on each of the first ``eval_episodes`` validation
structures (:mod:`jigless.training.td3_eval`; none a training or a test structure: the test set is the
bench's): the Figure 9 figures go to ``metrics.jsonl`` (one line per evaluation)
and to TensorBoard (``tb/``, SB3's logger, ``eval/*``); ``fig9.png`` is redrawn at each checkpoint.

The run directory holds ``config.json``, ``metrics.jsonl``, ``checkpoints/step-N/`` (the model, its replay
buffer and ``state.json``; each written into a temporary directory and renamed into place, so a kill never
leaves a torn checkpoint; only the newest is kept), and at the end ``td3_blockplace.zip`` (the SB3 model) and
``td3_blockplace.json`` (steps, wall time, the evaluation curves, the configuration): the two files
:func:`export_policy` ships as ``src/jigless/weights/td3_blockplace.*``.

A resumed run (``resume=True``) loads the newest checkpoint, drops any evaluation recorded after it, and
continues to the same total step count: SB3's ``reset_num_timesteps=False`` makes its progress (and so the
learning rate) count on the whole budget, not on the steps left. The interrupted episodes are cut short (the
environments are reset); the random streams restart from a seed derived from the run's seed and the step.
"""

from __future__ import annotations

import collections
import json
import os
import shutil
import time
import typing
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

from jigless.errors import ConfigError
from jigless.training.td3_checkpoints import (
    POLICY_NAME,
    append_jsonl,
    check_same_run,
    checkpoints,
    clean_partial,
    export_policy,  # noqa: F401  (the CLI's export step, re-exported)
    keep_metrics_up_to,
    read_metrics,
    write_checkpoint,
    write_json,
)
from jigless.training.td3_demos import seed_run
from jigless.training.td3_eval import (
    EnvSource,
    close_quietly,
    dataclass_from_dict,
    episode_seed,
    eval_envs,
    evaluate,
    summarize,
)
from jigless.training.td3_init import penalise_actions
from jigless.training.td3_schedule import LR0, LR_FACTOR, LR_MILESTONES, StepDecay, paper_lr  # noqa: F401
from jigless.training.td3_setup import new_model, train_envs


@dataclass(frozen=True)
class TD3Config:
    """A TD3 run. The paper gives only the learning-rate schedule; the rest are TD3's usual settings.

    Attributes:
        total_steps: environment steps of the whole run (all envs together).
        n_envs: training environments, one worker process each (default: one per core of 2).
        seed: seeds SB3 (networks, exploration noise, warm-up actions) and the training envs (env k
            starts from ``seed + k``).
        lr0, lr_milestones, lr_factor: :class:`StepDecay`.
        net_arch: hidden layers of the actor and of each critic.
        batch_size: transitions per gradient step. buffer_size: replay capacity [transitions].
        gamma: discount per 50 ms control step (0.98: a horizon of ~50 steps, the 60-step episode).
        tau: Polyak coefficient of the target networks.
        policy_delay: critic updates per actor (and target) update.
        target_policy_noise, target_noise_clip: target-policy smoothing noise σ and clip (scaled actions).
        action_noise_sigma: σ of the Gaussian exploration noise on the scaled actions ([-1, 1]).
        learning_starts: steps of uniform random actions before the first update.
        train_freq: vector-env steps between updates (each is ``n_envs`` env steps).
        gradient_steps: updates after each of them: ``gradient_steps / n_envs`` updates per env step
            (1 with 2 envs: one update per 2 env steps).
        eval_every: env steps between evaluations. eval_episodes: validation structures per evaluation (one
            episode each, deterministic actions). eval_seed: seed base of the evaluation episodes.
        eval_at_start: evaluate the untrained policy too (the curves' first point).
        checkpoint_every: env steps between checkpoints.
        grip_closed_init: the untrained actor's gripper command (its last action) starts here (0.98: closed;
            None: SB3's 0.5, which opens the 2F-85 on the held block: on our first run every early episode
            was a drop for 150 000 steps, σ 0.1 noise never explored a carry, and TD3 learnt to throw).
        init_still: the untrained actor's output layer is zeroed (joint velocities 0: holding still is its
            first policy; SB3's random joint outputs drift the held block 0.5 m in 3 s, worse than a drop).
        reward_scale: the learner sees the env's reward times this (the logged returns stay the env's). 20:
            at 1 the twin critics' values of holding and of dropping the block differed by less than their
            error and five runs learnt to drop it; at 20 the episodes stayed 60 steps long and the cost fell.
        demo_episodes: demonstrator episodes in the replay buffer before TD3 starts
            (:mod:`jigless.training.td3_demos`; 0: the paper's protocol, TD3 from scratch).
        demo_noise: σ of the noise on the demonstrations' executed joint commands (scaled actions).
        bc_steps: behaviour-cloning updates of the actor on the successful demonstrations (0: none).
        critic_warmup: TD3 updates with the actor frozen after the cloning (the critics learn its values).
        action_penalty: β of :func:`jigless.training.td3_init.penalise_actions` (0: the plain TD3 actor
            loss): for a residual policy, corrections cost β·|Q̄|·mean(a²).
        select_best: the policy written at the end is the evaluated one (after step 0) with the smallest
            mean position error on the validation structures (``best.zip`` during the run); else the last.
        torch_threads: threads of the learner process (1: the cores go to the env workers).
        device: torch device of the networks. start_method: multiprocessing start method of the workers
            (None: SB3's default, forkserver).
    """

    total_steps: int = 1_000_000
    n_envs: int = 2
    seed: int = 0
    lr0: float = LR0
    lr_milestones: tuple[float, ...] = LR_MILESTONES
    lr_factor: float = LR_FACTOR
    net_arch: tuple[int, ...] = (256, 256)
    batch_size: int = 256
    buffer_size: int = 1_000_000
    gamma: float = 0.98
    tau: float = 0.005
    policy_delay: int = 2
    target_policy_noise: float = 0.2
    target_noise_clip: float = 0.5
    action_noise_sigma: float = 0.1
    learning_starts: int = 10_000
    train_freq: int = 1
    gradient_steps: int = 1
    eval_every: int = 100_000
    eval_episodes: int = 200
    eval_seed: int = 1
    eval_at_start: bool = True
    checkpoint_every: int = 100_000
    grip_closed_init: float | None = 0.98
    init_still: bool = True
    reward_scale: float = 20.0
    demo_episodes: int = 1_000
    demo_noise: float = 0.1
    bc_steps: int = 20_000
    critic_warmup: int = 10_000
    action_penalty: float = 0.0
    select_best: bool = True
    torch_threads: int = 1
    device: str = "cpu"
    start_method: str | None = None

    def __post_init__(self) -> None:
        for name in ("total_steps", "n_envs", "batch_size", "buffer_size", "eval_every", "eval_episodes"):
            if getattr(self, name) < 1:
                raise ConfigError(f"TD3Config.{name} must be at least 1, got {getattr(self, name)}")
        if self.checkpoint_every < 1 or self.train_freq < 1 or self.gradient_steps < 0:
            raise ConfigError("TD3Config: checkpoint_every and train_freq ≥ 1, gradient_steps ≥ 0")
        if min(self.demo_episodes, self.bc_steps, self.critic_warmup) < 0 or self.demo_noise < 0:
            raise ConfigError("TD3Config: demo_episodes, demo_noise, bc_steps and critic_warmup ≥ 0")
        if self.grip_closed_init is not None and not 0.0 < self.grip_closed_init < 1.0:
            raise ConfigError(f"TD3Config.grip_closed_init must lie in (0, 1), got {self.grip_closed_init}")

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> TD3Config:
        """The config a ``config.json`` records (lists back to tuples; unknown keys are an error)."""
        return dataclass_from_dict(cls, d)

    def schedule(self) -> StepDecay:
        return StepDecay(self.lr0, self.lr_milestones, self.lr_factor)


def _config_record(cfg: TD3Config, source: EnvSource) -> dict[str, Any]:
    return {"td3": asdict(cfg), "env": dict(source.info)}


TrainProgress = Callable[[int, dict[str, Any]], None]
"""Called with (env steps done, fields): ``lr``, ``train_cost`` (mean final cost of the last 100 training
episodes, or None), ``eval_cost`` (the last evaluation's mean cost, or None), ``steps_per_s``, ``phase``
("train" or "eval")."""


class _Loop(BaseCallback):
    """Evaluations and checkpoints at their step marks, the training-episode costs, the progress."""

    def __init__(self, run: _Run) -> None:
        super().__init__(verbose=0)
        self.run = run
        self.costs: collections.deque[float] = collections.deque(maxlen=100)

    @property
    def td3(self) -> TD3:
        return typing.cast(TD3, self.model)

    def _on_training_start(self) -> None:
        self.run.t_session = time.perf_counter()
        self.run.steps_at_start = self.num_timesteps
        if self.num_timesteps == 0 and self.run.cfg.eval_at_start and not self.run.evals:
            self.run.evaluate(self.td3, 0)

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"], strict=True):
            if done and "final" in info:
                self.costs.append(float(info["final"]["cost"]))
        self.run.report(self.td3, self.num_timesteps, "train", self.costs)
        return True

    def _on_rollout_end(self) -> None:  # transitions stored, this round's update not yet made
        n = self.num_timesteps
        if n >= self.run.cfg.total_steps:  # the last round: its update comes, then the final model's
            return
        if n >= self.run.next_eval:
            self.run.report(self.td3, n, "eval", self.costs)
            self.run.evaluate(self.td3, n)
        if n >= self.run.next_ckpt:
            self.run.checkpoint(self.td3, n)


@dataclass
class _Run:
    cfg: TD3Config
    out: Path
    evaluator: VecEnv
    n_eval: int
    progress: TrainProgress | None
    wall_before: float = 0.0
    eval_wall: float = 0.0
    t_session: float = 0.0
    steps_at_start: int = 0
    next_eval: int = 0
    next_ckpt: int = 0
    evals: list[dict[str, Any]] = field(default_factory=list)
    best: dict[str, Any] | None = None

    def wall(self) -> float:
        return self.wall_before + (time.perf_counter() - self.t_session)

    def marks(self, step: int) -> None:
        self.next_eval = (step // self.cfg.eval_every + 1) * self.cfg.eval_every
        self.next_ckpt = (step // self.cfg.checkpoint_every + 1) * self.cfg.checkpoint_every

    def evaluate(self, model: TD3, step: int) -> dict[str, Any]:
        t0 = time.perf_counter()
        finals = evaluate(model, self.evaluator, self.n_eval, self.cfg.eval_seed)
        eval_s = time.perf_counter() - t0
        self.eval_wall += eval_s
        row: dict[str, Any] = {
            "step": step,
            "wall_s": self.wall(),
            "eval_s": eval_s,
            "lr": _lr(model),
            **summarize(finals),
        }
        append_jsonl(self.out / "metrics.jsonl", row)
        if self.cfg.select_best and step > 0 and _better(row, self.best):
            tmp = self.out / f"{BEST_NAME}.tmp.zip"
            model.save(tmp)
            os.replace(tmp, self.out / f"{BEST_NAME}.zip")
            write_json(self.out / f"{BEST_NAME}.json", row)
            self.best = row
        for k, v in row.items():
            if k not in ("step", "wall_s"):
                model.logger.record(f"eval/{k}", v)
        model.logger.dump(step=step)
        self.evals.append(row)
        self.next_eval = (step // self.cfg.eval_every + 1) * self.cfg.eval_every
        return row

    def checkpoint(self, model: TD3, step: int) -> None:
        state = {"step": step, "wall_s": self.wall(), "eval_wall_s": self.eval_wall}
        write_checkpoint(model, self.out, state)
        self.next_ckpt = (step // self.cfg.checkpoint_every + 1) * self.cfg.checkpoint_every
        self.plot()

    def plot(self) -> None:
        """Figure 9 so far (drawn with the checkpoints, not at every evaluation: matplotlib costs ~1 s)."""
        if self.evals:
            from jigless.training.td3_plots import plot_fig9

            plot_fig9(self.evals, self.out / "fig9.png")

    def report(self, model: TD3, step: int, phase: str, costs: collections.deque[float]) -> None:
        if self.progress is None:
            return
        dt = time.perf_counter() - self.t_session
        self.progress(
            step,
            {
                "lr": _lr(model),
                "train_cost": float(np.mean(costs)) if costs else None,
                "eval_cost": self.evals[-1]["cost_mean"] if self.evals else None,
                "steps_per_s": (step - self.steps_at_start) / dt if dt > 0 else 0.0,
                "phase": phase,
            },
        )


BEST_NAME = "best"
"""The run directory's best model so far (``best.zip``) and its evaluation (``best.json``)."""


def _better(row: Mapping[str, Any], best: Mapping[str, Any] | None) -> bool:
    """``row`` beats ``best``: a smaller mean position error on the validation structures, then a smaller
    mean cost."""
    if best is None:
        return True
    key = ("position_error_mm_mean", "cost_mean")
    return tuple(row[k] for k in key) < tuple(best[k] for k in key)


def _lr(model: TD3) -> float:
    return float(model.actor.optimizer.param_groups[0]["lr"])


def train_td3(
    cfg: TD3Config,
    source: EnvSource,
    out: Path,
    *,
    resume: bool = False,
    progress: TrainProgress | None = None,
) -> dict[str, Any]:
    """Train (or, with ``resume``, continue) a TD3 run in ``out``; returns the policy's record (what
    ``td3_blockplace.json`` holds: ``train_steps`` (TD3's), ``demo_steps`` and ``demos`` (the
    demonstrations' record), ``train_wall_s`` [s] (demonstrations included), ``eval_wall_s`` [s], ``final``
    (the last evaluation), ``selected`` (the evaluation of the policy written, :attr:`TD3Config.select_best`),
    ``curves`` (every evaluation, Figure 9), ``config``). A fresh run refuses a
    directory that holds checkpoints; a resumed one refuses other settings than the run's own.
    The learner process uses ``cfg.torch_threads`` torch threads while it runs."""
    out.mkdir(parents=True, exist_ok=True)
    record = _config_record(cfg, source)
    found = checkpoints(out)
    if found and not resume:
        raise ConfigError(f"{out} holds a TD3 run; pass --resume to continue it, or choose another --out")
    if resume and (out / "config.json").exists():
        check_same_run(out, record)
    clean_partial(out)
    write_json(out / "config.json", record)
    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.torch_threads)
    try:
        train_env = train_envs(cfg, source)
        try:
            evaluator = eval_envs(source.make, source.eval_kwargs, cfg.n_envs, cfg.start_method)
            try:
                return _train(
                    cfg, source, out, found if resume else [], train_env, evaluator, progress, record
                )
            finally:
                close_quietly(evaluator)
        finally:
            close_quietly(train_env)
    finally:
        torch.set_num_threads(threads)


def _train(
    cfg: TD3Config,
    source: EnvSource,
    out: Path,
    found: list[tuple[int, Path]],
    train_env: VecEnv,
    evaluator: VecEnv,
    progress: TrainProgress | None,
    record: dict[str, Any],
) -> dict[str, Any]:
    run = _Run(cfg, out, evaluator, min(cfg.eval_episodes, source.n_eval), progress)
    metrics_path = out / "metrics.jsonl"
    if found:
        step, ckpt = found[-1]
        state = json.loads((ckpt / "state.json").read_text())
        sched = cfg.schedule()
        model = TD3.load(
            ckpt / "model.zip",
            env=train_env,
            device=cfg.device,
            custom_objects={"learning_rate": sched, "lr_schedule": sched},
        )
        model.load_replay_buffer(ckpt / "replay_buffer.pkl")
        penalise_actions(model, cfg.action_penalty)
        model.tensorboard_log = str(out / "tb")  # (the run directory may have moved)
        model._last_obs = None  # the envs are fresh: learn() must reset them
        model.set_random_seed(episode_seed(cfg.seed, step))
        run.wall_before, run.eval_wall = float(state["wall_s"]), float(state["eval_wall_s"])
        keep_metrics_up_to(metrics_path, step)
        run.evals = read_metrics(metrics_path)
        best = out / f"{BEST_NAME}.json"
        if best.exists():
            row = json.loads(best.read_text())
            run.best = row if int(row["step"]) <= step else None  # (newer than the checkpoint: dropped)
    else:
        metrics_path.unlink(missing_ok=True)
        for suffix in (".zip", ".json"):
            (out / f"{BEST_NAME}{suffix}").unlink(missing_ok=True)
        model = new_model(cfg, train_env, out / "tb")
        step = 0
        (out / DEMOS_FILE).unlink(missing_ok=True)
        if cfg.demo_episodes > 0:
            write_json(out / DEMOS_FILE, _demonstrate(cfg, source, model, train_env, progress))
    run.marks(step)
    loop = _Loop(run)
    left = cfg.total_steps - model.num_timesteps
    if left > 0:
        model.learn(
            total_timesteps=left,
            callback=loop,
            log_interval=100,  # (episodes between SB3's own TensorBoard dumps)
            reset_num_timesteps=not found,
            tb_log_name="td3",
        )
    else:
        run.t_session = time.perf_counter()
    n = int(model.num_timesteps)
    if not run.evals or run.evals[-1]["step"] != n:
        run.evaluate(model, n)
    if not checkpoints(out) or checkpoints(out)[-1][0] != n:
        run.checkpoint(model, n)
    else:
        run.plot()
    demos = json.loads((out / DEMOS_FILE).read_text()) if (out / DEMOS_FILE).exists() else {}
    meta = {
        "train_steps": n,
        "demo_steps": int(demos.get("demo_steps", 0)),
        "demos": demos,
        "train_wall_s": run.wall() + float(demos.get("wall_s", 0.0)),
        "eval_wall_s": run.eval_wall,
        "final": run.evals[-1],
        "curves": run.evals,
        "config": record,
        "versions": _versions(),
    }
    meta["selected"] = run.best if cfg.select_best and run.best is not None else run.evals[-1]
    tmp = out / f"{POLICY_NAME}.tmp.zip"
    if cfg.select_best and run.best is not None:
        shutil.copyfile(out / f"{BEST_NAME}.zip", tmp)
    else:
        model.save(tmp)
    os.replace(tmp, out / f"{POLICY_NAME}.zip")
    write_json(out / f"{POLICY_NAME}.json", meta)
    return meta


DEMOS_FILE = "demos.json"
"""The run directory's record of its demonstrations (:func:`jigless.training.td3_demos.seed_run`)."""


def _demonstrate(
    cfg: TD3Config, source: EnvSource, model: TD3, envs: VecEnv, progress: TrainProgress | None
) -> dict[str, Any]:
    if source.demonstrator is None:
        raise ConfigError("demo_episodes > 0, but these environments have no demonstrator; set it to 0")
    phase = {"lr": _lr(model), "train_cost": None, "eval_cost": None, "steps_per_s": 0.0}
    return seed_run(
        model,
        envs,
        source.demonstrator,
        episodes=cfg.demo_episodes,
        noise_sigma=cfg.demo_noise,
        bc_steps=cfg.bc_steps,
        critic_warmup=cfg.critic_warmup,
        batch_size=cfg.batch_size,
        seed=episode_seed(cfg.seed, 10**6),
        tick=None
        if progress is None
        else lambda k: progress(0, {**phase, "phase": f"demonstrations {k}/{cfg.demo_episodes}"}),
    )


def _versions() -> dict[str, str]:
    import stable_baselines3

    return {"stable_baselines3": stable_baselines3.__version__, "torch": torch.__version__}
