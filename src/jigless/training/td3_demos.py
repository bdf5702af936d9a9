"""Demonstrations for a TD3 run: a hand-written controller's episodes in the replay buffer, the actor cloned
from its successful ones, and the critics fitted to them before TD3 starts.

The paper's TD3 learns from scratch and needs 4–12 M steps; at this machine's ~200 steps/s that is out of
reach, and from scratch our runs learnt to drop or overturn the block (``docs/architecture.md``, seed 002).
A demonstrator (:attr:`jigless.training.td3_eval.EnvSource.demonstrator`; for the block placer the
observation-only servo of :mod:`jigless.envs.block_servo`, which sees only what the policy sees) gives TD3
a start, as in DDPG from demonstrations (Večerík et al. 2017; Nair et al. 2018):

1. :func:`collect` runs ``episodes`` demonstrator episodes on the training environments, with Gaussian
   noise σ on the executed joint commands (so the buffer also holds the states a small error leads to, and
   how the demonstrator recovers from them), and adds every transition, as executed, to the replay buffer
   (the learner's reward scale included: they pass through the training environments).
2. :func:`clone` fits the actor to the demonstrator's noiseless actions on the episodes that ended within
   :data:`SUCCESS_M` of the goal (behaviour cloning, mean squared error on SB3's scaled actions), and
   copies it to the target actor.
3. :func:`warm_critics` runs SB3's own TD3 updates with the actor frozen: the critics learn the cloned
   policy's values before the actor follows their gradient (an untrained critic would otherwise undo the
   cloning in the first updates).

Then TD3 learns as usual; the demonstrations stay in the buffer. The environment steps the demonstrations
took are counted (``demo_steps`` of the run's record) apart from TD3's ``train_steps``.
"""

from __future__ import annotations

import time
import typing
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from stable_baselines3 import TD3
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.vec_env import VecEnv

from jigless.errors import ConfigError

SUCCESS_M = 0.008
"""An episode is cloned when its block ends within this of its goal [m] (``info["final"]``)."""

Controller = Callable[[NDArray[np.floating]], NDArray[np.floating]]
"""One episode's demonstrator: observation → action (the env's action space, unscaled)."""
Demonstrator = Callable[[], Controller]
"""Makes a fresh controller for each episode (a controller may keep state within its episode)."""


@dataclass
class Demos:
    """What :func:`collect` gathered: the cloned episodes' (observation, noiseless action) pairs and the
    counts."""

    obs: NDArray[np.float32]
    actions: NDArray[np.float32]
    episodes: int
    successes: int
    steps: int


def collect(
    model: TD3,
    envs: VecEnv,
    demonstrator: Demonstrator,
    episodes: int,
    noise_sigma: float,
    rng: np.random.Generator,
    tick: Callable[[int], None] | None = None,
) -> Demos:
    """Run ``episodes`` demonstrator episodes on ``envs`` (the run's training envs, freshly reset), adding
    each transition to ``model``'s replay buffer; noise N(0, ``noise_sigma``) is added to the executed
    actions (but for a last component ranging over [0, 1], the block placer's gripper, executed as
    commanded). ``tick(done)`` after each episode."""
    if episodes < 1:
        raise ConfigError(f"demonstrations need at least one episode, got {episodes}")
    n = envs.num_envs
    low, high = envs.action_space.low, envs.action_space.high  # type: ignore[attr-defined]
    noisy = len(low) - 1 if (low[-1], high[-1]) == (0.0, 1.0) else len(low)
    ctrls = [demonstrator() for _ in range(n)]
    pending: list[list[tuple[NDArray[np.float32], NDArray[np.float32]]]] = [[] for _ in range(n)]
    kept_obs: list[NDArray[np.float32]] = []
    kept_act: list[NDArray[np.float32]] = []
    buffer = model.replay_buffer
    if buffer is None:
        raise ConfigError("the model has no replay buffer")
    obs = typing.cast(NDArray[np.float32], envs.reset())
    started, done_eps, successes, steps = n, 0, 0, 0
    active = [True] * n
    while done_eps < episodes:
        clean = np.stack([np.asarray(ctrls[k](obs[k]), dtype=np.float32) for k in range(n)])
        act = clean.copy()
        act[:, :noisy] += rng.normal(0.0, noise_sigma, size=act[:, :noisy].shape).astype(np.float32)
        act = np.clip(act, low, high)
        stepped, rewards, dones, infos = envs.step(act)
        new_obs = typing.cast(NDArray[np.float32], stepped)
        next_obs = new_obs.copy()
        for k in range(n):
            if dones[k] and "terminal_observation" in infos[k]:
                next_obs[k] = infos[k]["terminal_observation"]
        # (an env past its share of episodes still steps: its transitions are real ones, kept too)
        buffer.add(obs, next_obs, model.policy.scale_action(act), rewards, dones, infos)
        steps += n
        for k in range(n):
            pending[k].append((obs[k].copy(), clean[k]))
            if not dones[k]:
                continue
            if active[k]:
                done_eps += 1
                final = infos[k].get("final", {})
                if float(final.get("position_error_m", np.inf)) < SUCCESS_M:
                    successes += 1
                    kept_obs.extend(o for o, _ in pending[k])
                    kept_act.extend(a for _, a in pending[k])
                if tick is not None:
                    tick(done_eps)
            active[k] = started < episodes
            started += int(active[k])
            pending[k] = []
            ctrls[k] = demonstrator()
        obs = new_obs
    dim_o = int(np.prod(envs.observation_space.shape or (1,)))
    dim_a = int(np.prod(envs.action_space.shape or (1,)))
    return Demos(
        np.asarray(kept_obs, dtype=np.float32).reshape(-1, dim_o),
        np.asarray(kept_act, dtype=np.float32).reshape(-1, dim_a),
        episodes,
        successes,
        steps,
    )


def clone(
    model: TD3, demos: Demos, steps: int, rng: np.random.Generator, lr: float = 1e-3, batch: int = 256
) -> float:
    """Behaviour cloning: ``steps`` Adam updates (learning rate ``lr``) of ``model``'s actor on random
    batches of ``demos``' pairs; the target actor is set to the result. Returns the last batch's mean
    squared error (scaled actions)."""
    if len(demos.obs) == 0:
        raise ConfigError(
            f"no demonstration ended within {SUCCESS_M * 1e3:g} mm of its goal "
            f"({demos.successes}/{demos.episodes}): nothing to clone"
        )
    actor = model.actor
    device = model.device
    obs = torch.as_tensor(demos.obs, device=device)
    target = torch.as_tensor(model.policy.scale_action(demos.actions), device=device, dtype=torch.float32)
    opt = torch.optim.Adam(actor.parameters(), lr=lr)
    loss = torch.zeros(())
    actor.set_training_mode(True)
    for _ in range(steps):
        idx = torch.as_tensor(rng.integers(0, len(obs), size=min(batch, len(obs))), device=device)
        loss = torch.nn.functional.mse_loss(actor(obs[idx]), target[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
    actor.set_training_mode(False)
    model.actor_target.load_state_dict(actor.state_dict())
    return float(loss.detach())


def warm_critics(model: TD3, steps: int, batch_size: int) -> None:
    """``steps`` of SB3's TD3 updates with the actor's parameters frozen: the twin critics (and their
    targets) learn the current actor's values from the replay buffer; the actor and its target stay as
    they are."""
    if steps < 1:
        return
    params = list(model.actor.parameters())
    flags = [p.requires_grad for p in params]
    had_logger = hasattr(model, "_logger")
    if not had_logger:  # (SB3 sets its logger up in learn(); train() records into one)
        model._logger = Logger(folder=None, output_formats=[])
    try:
        for p in params:
            p.requires_grad_(False)
        model.train(gradient_steps=steps, batch_size=batch_size)
    finally:
        for p, f in zip(params, flags, strict=True):
            p.requires_grad_(f)
        if not had_logger:
            del model._logger


def seed_run(
    model: TD3,
    envs: VecEnv,
    demonstrator: Demonstrator,
    *,
    episodes: int,
    noise_sigma: float,
    bc_steps: int,
    critic_warmup: int,
    batch_size: int,
    seed: int,
    tick: Callable[[int], None] | None = None,
) -> dict[str, Any]:
    """Steps 1–3 of the module on a fresh ``model``; returns the record: ``demo_episodes``,
    ``demo_successes``, ``demo_steps``, ``bc_pairs``, ``bc_mse`` (None without cloning), ``wall_s`` [s]."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    demos = collect(model, envs, demonstrator, episodes, noise_sigma, rng, tick)
    mse = clone(model, demos, bc_steps, rng) if bc_steps > 0 else None
    warm_critics(model, critic_warmup, batch_size)
    return {
        "demo_episodes": demos.episodes,
        "demo_successes": demos.successes,
        "demo_steps": demos.steps,
        "bc_pairs": len(demos.obs),
        "bc_mse": mse,
        "wall_s": time.perf_counter() - t0,
    }


__all__ = ["SUCCESS_M", "Demonstrator", "Demos", "clone", "collect", "seed_run", "warm_critics"]
