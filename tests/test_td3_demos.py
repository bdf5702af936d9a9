"""Demonstrations for TD3 (:mod:`jigless.training.td3_demos`): the demonstrator's transitions reach the
replay buffer, the cloned actor does what the demonstrator does, the critics' warm-up leaves the actor
alone, and a run records its demonstrations; on the point-mass stand-in of ``test_td3_train``."""

from __future__ import annotations

import functools
import json

import numpy as np
import pytest
import torch

from jigless.errors import ConfigError
from jigless.training import td3_demos as d
from jigless.training import td3_setup
from jigless.training import td3_train as t
from jigless.training.td3_eval import eval_envs, evaluate, summarize, vec_env
from test_td3_train import SMALL, STEP_M, FakePlaceEnv, fake_source, goals


def homing(obs: np.ndarray) -> np.ndarray:
    """The stand-in's demonstrator: full speed towards the goal, stop on it, gripper closed."""
    act = np.zeros(7, dtype=np.float32)
    act[:3] = np.clip(np.asarray(obs)[3:6] / STEP_M, -1.0, 1.0)
    act[6] = 1.0
    return act


def demo_source() -> object:
    from dataclasses import replace

    return replace(fake_source(), demonstrator=lambda: homing)


def _model(tmp_path, **over):
    cfg = t.TD3Config(**{**SMALL, **over})
    envs = vec_env([functools.partial(FakePlaceEnv, goals(200, 1))] * 2, subprocess=False)
    return cfg, envs, td3_setup.new_model(cfg, envs, tmp_path)


def test_the_demonstrations_fill_the_replay_buffer_and_count_their_successes(tmp_path):
    _cfg, envs, model = _model(tmp_path)
    demos = d.collect(model, envs, lambda: homing, 12, 0.0, np.random.default_rng(0))
    assert demos.episodes == 12 and demos.successes == 12  # noiseless homing always arrives
    buf = model.replay_buffer
    assert demos.steps == buf.pos * envs.num_envs and demos.steps >= 12 * 10
    assert len(demos.obs) == len(demos.actions) == 12 * 10  # the counted episodes' pairs, 10 steps each
    # the stored actions are SB3's scaled ones of what was executed
    stored = buf.actions[: buf.pos].reshape(-1, 7)
    assert np.all(np.abs(stored) <= 1.0 + 1e-6)
    assert np.allclose(stored[:, 6], 1.0)  # gripper 1 → scaled +1
    assert buf.dones[: buf.pos].sum() >= 12


def test_noise_on_the_executed_commands_spoils_some_demonstrations_and_only_successes_are_cloned(tmp_path):
    _cfg, envs, model = _model(tmp_path)
    demos = d.collect(model, envs, lambda: homing, 20, 0.8, np.random.default_rng(1))
    assert demos.successes < 20
    assert len(demos.obs) == 10 * demos.successes


def test_cloning_makes_the_actor_home_like_the_demonstrator(tmp_path):
    _cfg, envs, model = _model(tmp_path)
    ev = eval_envs(FakePlaceEnv, {"structures": goals(16, 2)}, 1)
    before = summarize(evaluate(model, ev, 16, 0))["position_error_mm_mean"]
    demos = d.collect(model, envs, lambda: homing, 40, 0.2, np.random.default_rng(2))
    mse = d.clone(model, demos, 1500, np.random.default_rng(3))
    after = summarize(evaluate(model, ev, 16, 0))["position_error_mm_mean"]
    assert mse < 0.02
    assert after < 0.3 * before  # (untrained: ~170 mm)
    for p, q in zip(model.actor.parameters(), model.actor_target.parameters(), strict=True):
        assert torch.equal(p, q)


def test_the_critic_warm_up_trains_the_critics_and_leaves_the_actor_alone(tmp_path):
    _cfg, envs, model = _model(tmp_path)
    d.collect(model, envs, lambda: homing, 10, 0.1, np.random.default_rng(4))
    actor = [p.detach().clone() for p in model.actor.parameters()]
    critic = [p.detach().clone() for p in model.critic.parameters()]
    d.warm_critics(model, 50, 32)
    assert all(torch.equal(a, p) for a, p in zip(actor, model.actor.parameters(), strict=True))
    assert all(p.requires_grad for p in model.actor.parameters())
    assert not all(torch.equal(c, p) for c, p in zip(critic, model.critic.parameters(), strict=True))
    assert model._n_updates == 50


def test_a_run_with_demonstrations_records_them_and_starts_from_the_cloned_policy(tmp_path):
    cfg = t.TD3Config(total_steps=400, **{**SMALL, "demo_episodes": 30, "bc_steps": 800, "critic_warmup": 50})
    meta = t.train_td3(cfg, demo_source(), tmp_path / "run")  # type: ignore[arg-type]
    rec = json.loads((tmp_path / "run" / "demos.json").read_text())
    assert rec["demo_episodes"] == 30 and 0 < rec["demo_successes"] <= 30  # (σ 0.1 spoils some)
    assert meta["demo_steps"] == rec["demo_steps"] >= 300
    assert meta["train_steps"] == 400
    # the first evaluation (step 0) is the cloned policy's (an untrained actor: ~170 mm)
    assert meta["curves"][0]["step"] == 0 and meta["curves"][0]["position_error_mm_mean"] < 60.0


def test_demonstrations_without_a_demonstrator_are_one_clear_error(tmp_path):
    cfg = t.TD3Config(total_steps=100, **{**SMALL, "demo_episodes": 5})
    with pytest.raises(ConfigError, match="no demonstrator"):
        t.train_td3(cfg, fake_source(), tmp_path / "run")
    with pytest.raises(ConfigError, match="≥ 0"):
        t.TD3Config(demo_episodes=-1)


def test_the_action_penalty_lowers_the_actors_objective_away_from_zero_only(tmp_path):
    from jigless.training.td3_init import penalise_actions

    _cfg, _envs, model = _model(tmp_path)
    obs = torch.as_tensor(np.random.default_rng(5).normal(size=(16, 7)), dtype=torch.float32)
    zero, half = torch.zeros(16, 7), torch.full((16, 7), 0.5)
    plain0, plain1 = model.critic.q1_forward(obs, zero), model.critic.q1_forward(obs, half)
    penalise_actions(model, 2.0)
    assert torch.allclose(model.critic.q1_forward(obs, zero), plain0)
    pen = model.critic.q1_forward(obs, half)
    assert torch.allclose(plain1 - pen, 2.0 * plain1.abs().mean() * 0.25 * torch.ones_like(pen), atol=1e-6)
    # the critics' TD targets use critic(...), which the penalty leaves alone
    assert torch.allclose(model.critic(obs, half)[0], plain1)
