"""``jigless/BlockPlaceResidual-v0``: a zero correction is the servo, the correction moves only the servo's
goal and within its bounds, the
environment keeps Gymnasium's contract; and the shipped TD3 placer respects the oracle wall from outside
(the tracker blind, it fails; seeing, it places)."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import jigless.envs  # noqa: F401 (registers the ids)
from jigless.envs.block_place import POS_SCALE, BlockPlaceConfig, BlockPlaceEnv, task_structures
from jigless.envs.block_residual import (
    ACTION_DIM,
    OBS_DIM,
    SHIFT_M,
    TURN_DEG,
    BlockPlaceResidualEnv,
    corrected,
)
from jigless.envs.block_servo import SLICE_GOAL_POS, SLICE_GOAL_ROT, Servo, rot_log
from jigless.envs.block_servo import rot_from_6d as _rot
from jigless.sim.tracker import TrackerConfig

DEV_SEED = 11
"""Structures for these tests (a development seed: never a bench's)."""


@pytest.fixture(scope="module")
def structures() -> list:  # type: ignore[type-arg]
    return task_structures(12, DEV_SEED)


def test_the_correction_moves_and_turns_only_the_servos_goal_within_its_bounds(
    structures: list,  # type: ignore[type-arg]
) -> None:
    env = BlockPlaceEnv(structures, BlockPlaceConfig())
    obs, _ = env.reset(seed=0, options={"structure": 0})
    assert np.array_equal(corrected(obs, np.zeros(ACTION_DIM)), obs)
    for c in (np.ones(ACTION_DIM), -np.ones(ACTION_DIM), 5 * np.ones(ACTION_DIM)):
        moved = corrected(obs, c)
        goal = moved[SLICE_GOAL_POS] / POS_SCALE - obs[SLICE_GOAL_POS] / POS_SCALE
        assert np.allclose(goal, SHIFT_M * np.clip(c[:3], -1, 1), atol=1e-7)
        r0, r1 = _rot(obs[SLICE_GOAL_ROT]), _rot(moved[SLICE_GOAL_ROT])
        angle = np.degrees(np.linalg.norm(rot_log(r1 @ r0.T)))
        assert angle == pytest.approx(np.sqrt(3) * TURN_DEG, rel=1e-4)
        rest = np.ones(len(obs), dtype=bool)
        rest[SLICE_GOAL_POS] = rest[SLICE_GOAL_ROT] = False
        assert np.array_equal(moved[rest], obs[rest])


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
            aug, r2, t2, _, i2 = res.step(np.zeros(ACTION_DIM, dtype=np.float32))
            assert r1 == r2 and t1 == t2 and np.array_equal(aug[: len(obs)], obs)
            if t1:
                break
        assert i1["final"] == i2["final"]


def test_the_residual_environment_passes_check_env(structures: list) -> None:  # type: ignore[type-arg]
    env = gymnasium.make("jigless/BlockPlaceResidual-v0", structures=structures)
    check_env(env.unwrapped, skip_render_check=True)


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
