"""The TD3 actor's start and regularisation (seed 002's block placer): hold the block closed and still; pull a
residual policy's corrections towards zero."""

from __future__ import annotations

import numpy as np
import torch
from stable_baselines3 import TD3


def bias_last_action(model: TD3, value: float | None, still: bool = False) -> None:
    """Make the actor's (and its target's) last action start near ``value`` (in the action space's units;
    None: leave it) for every observation: the bias of the output layer, through tanh and SB3's [-1, 1] →
    [low, high]; ``still``: the output layer zeroed too, so every other action starts at its range's
    centre."""
    space = model.action_space
    low, high = float(space.low[-1]), float(space.high[-1])  # type: ignore[attr-defined]
    v = 0.5 * (low + high) if value is None else value
    scaled = float(np.clip(2.0 * (v - low) / (high - low) - 1.0, -0.999, 0.999))
    out = [m for m in model.actor.mu if isinstance(m, torch.nn.Linear)][-1]
    with torch.no_grad():
        if still:
            out.weight.zero_()
            out.bias.zero_()
        if value is not None:
            out.bias[-1] = float(np.arctanh(scaled))
    model.actor_target.load_state_dict(model.actor.state_dict())


def penalise_actions(model: TD3, beta: float) -> None:
    """The actor's objective becomes Q₁(s, a) − β·|Q̄₁|·mean(a²) (scaled actions; |Q̄₁| the batch's mean
    |Q₁|, not differentiated, so β is scale-free as in TD3+BC, Fujimoto & Gu 2021): an L2 pull of the
    actions towards 0, which for a residual policy is "the servo unless the critics say otherwise".

    SB3's TD3 uses ``critic.q1_forward`` only in the actor's loss, so the penalty is a wrapper of that
    method on this model's critic; the critics' own TD targets are untouched. It lives on the instance:
    apply it again after loading a model. ``beta`` 0 leaves the model as it is."""
    if beta <= 0.0:
        return
    critic = model.critic
    plain = type(critic).q1_forward.__get__(critic)

    def q1_penalised(obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        q = plain(obs, actions)
        return q - beta * q.detach().abs().mean() * actions.pow(2).mean(dim=1, keepdim=True)

    critic.q1_forward = q1_penalised  # type: ignore[method-assign]
