"""Building a TD3 run's pieces: its training environments (the learner's reward scale) and its SB3 model
(the actor's start and its action penalty, :mod:`jigless.training.td3_init`)."""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import TD3
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import VecEnv

from jigless.training.td3_eval import EnvMaker, EnvSource, make_env, vec_env
from jigless.training.td3_init import bias_last_action, penalise_actions

if TYPE_CHECKING:
    from jigless.training.td3_train import TD3Config


def train_env(make: EnvMaker, kwargs: Mapping[str, Any], scale: float = 1.0) -> Any:
    env = Monitor(make_env(make, kwargs))  # (the Monitor logs the env's own return)
    return env if scale == 1.0 else gym.wrappers.TransformReward(env, lambda r: scale * float(r))


def train_envs(cfg: TD3Config, source: EnvSource) -> VecEnv:
    fn = functools.partial(train_env, source.make, dict(source.train_kwargs), cfg.reward_scale)
    return vec_env([fn] * cfg.n_envs, cfg.start_method)


def new_model(cfg: TD3Config, env: VecEnv, tb: Path) -> TD3:
    model = sb3_model(cfg, env, tb)
    if cfg.grip_closed_init is not None or cfg.init_still:
        bias_last_action(model, cfg.grip_closed_init, cfg.init_still)
    penalise_actions(model, cfg.action_penalty)
    return model


def sb3_model(cfg: TD3Config, env: VecEnv, tb: Path) -> TD3:
    n_act = int(np.prod(env.action_space.shape or (1,)))
    noise = NormalActionNoise(np.zeros(n_act), cfg.action_noise_sigma * np.ones(n_act))
    policy = "MultiInputPolicy" if env.observation_space.__class__.__name__ == "Dict" else "MlpPolicy"
    return TD3(
        policy,
        env,
        learning_rate=cfg.schedule(),
        buffer_size=cfg.buffer_size,
        learning_starts=cfg.learning_starts,
        batch_size=cfg.batch_size,
        tau=cfg.tau,
        gamma=cfg.gamma,
        train_freq=cfg.train_freq,
        gradient_steps=cfg.gradient_steps,
        action_noise=noise,
        policy_delay=cfg.policy_delay,
        target_policy_noise=cfg.target_policy_noise,
        target_noise_clip=cfg.target_noise_clip,
        policy_kwargs={"net_arch": list(cfg.net_arch)},
        tensorboard_log=str(tb),
        verbose=0,
        seed=cfg.seed,
        device=cfg.device,
    )


__all__ = ["new_model", "sb3_model", "train_env", "train_envs"]
