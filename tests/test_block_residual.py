"""``jigless/BlockPlaceResidual-v0``: a zero correction is the servo, the correction is bounded, the
environment keeps Gymnasium's contract; and the shipped TD3 placer respects the oracle wall from outside
(the tracker blind, it fails; seeing, it places)."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import jigless.envs  # noqa: F401 (registers the ids)
from jigless.envs.block_place import ACTION_HIGH, ACTION_LOW, BlockPlaceConfig, BlockPlaceEnv, task_structures
from jigless.envs.block_residual import OBS_DIM, BlockPlaceResidualEnv, combine
from jigless.envs.block_servo import Servo
from jigless.errors import ConfigError
from jigless.sim.tracker import TrackerConfig

DEV_SEED = 11
"""Structures for these tests (a development seed: never a bench's)."""


@pytest.fixture(scope="module")
def structures() -> list:  # type: ignore[type-arg]
    return task_structures(12, DEV_SEED)


def test_the_correction_is_bounded_and_stays_in_the_action_space() -> None:
    base = np.array([0.9, -0.95, 0.0, 0.2, -0.1, 0.5, 1.0], dtype=np.float32)
    for r in (np.ones(7), -np.ones(7), 5 * np.ones(7), np.zeros(7)):
        a = combine(base, r, 0.3)
        assert np.all(a >= ACTION_LOW) and np.all(a <= ACTION_HIGH)
        span = ACTION_HIGH - ACTION_LOW
        assert np.all(np.abs(a - base) <= 0.3 * span + 1e-6)
    assert np.array_equal(combine(base, np.zeros(7), 0.3), base)


def test_a_zero_correction_is_the_servo(structures: list) -> None:  # type: ignore[type-arg]
    plain = BlockPlaceEnv(structures, BlockPlaceConfig())
    res = BlockPlaceResidualEnv(structures, BlockPlaceConfig())
    for i in (0, 3):
        servo = Servo()
        obs, _ = plain.reset(seed=i, options={"structure": i})
        aug, _ = res.reset(seed=i, options={"structure": i})
        assert aug.shape == (OBS_DIM,) and np.array_equal(aug[: len(obs)], obs)
        while True:
            obs, r1, t1, _, i1 = plain.step(servo(obs))
            aug, r2, t2, _, i2 = res.step(np.zeros(7, dtype=np.float32))
            assert r1 == r2 and t1 == t2 and np.array_equal(aug[: len(obs)], obs)
            if t1:
                break
        assert i1["final"] == i2["final"]


def test_the_residual_environment_passes_check_env_and_refuses_a_bad_scale(
    structures: list,  # type: ignore[type-arg]
) -> None:
    env = gymnasium.make("jigless/BlockPlaceResidual-v0", structures=structures)
    check_env(env.unwrapped, skip_render_check=True)
    with pytest.raises(ConfigError, match="scale"):
        BlockPlaceResidualEnv(structures, scale=0.0)


def _placer_errors(structures: list, blind: bool) -> list[float]:  # type: ignore[type-arg]
    from jigless.service.placers import make_placer

    setup = make_placer("td3")
    cfg = BlockPlaceConfig(**{**setup.config.__dict__, "tracker": TrackerConfig(blind=blind)})
    env = BlockPlaceEnv(structures, cfg)
    errs = []
    for i in range(6):
        policy = setup.policy()
        obs, _ = env.reset(seed=i, options={"structure": i})
        while True:
            obs, _, term, trunc, info = env.step(policy(obs))
            if term or trunc:
                break
        errs.append(info["final"]["position_error_m"])
    return errs


def test_oracle_wall_the_shipped_td3_placer_places_seeing_and_fails_blind(
    structures: list,  # type: ignore[type-arg]
) -> None:
    from jigless.service.placers import unavailable

    why = unavailable("td3")
    if why is not None and "stable-baselines3" in why:
        pytest.skip(why)
    assert why is None, why  # the policy is shipped (skills/weights.py MAKERS)
    seeing = _placer_errors(structures, blind=False)
    blind = _placer_errors(structures, blind=True)
    assert np.median(seeing) < 0.008, seeing
    assert min(blind) > 0.02, blind
