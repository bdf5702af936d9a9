"""jigless/BlockPlace-v0 (seed 002 §3.4): the Gymnasium contract, seeding, the spawn distributions, and the
oracle wall tested from outside — a servo that reads only the observation places the block when the
tracker sees and fails when it is blind."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import jigless.envs  # noqa: F401 (registers the ids)
from jigless.envs.block_place import BlockPlaceConfig, BlockPlaceEnv, task_structures
from jigless.envs.block_servo import Servo
from jigless.envs.block_servo import rot_from_6d as _rot
from jigless.errors import ConfigError
from jigless.pose import Pose, quat_angle, quat_to_mat, quats_to_mats
from jigless.sim.tracker import TrackerConfig

DEV_SEED = 11
"""Structures for these tests (a development seed: never a bench's)."""


@pytest.fixture(scope="module")
def structures() -> list:  # type: ignore[type-arg]
    return task_structures(40, DEV_SEED)


def test_check_env_and_registry(structures: list) -> None:  # type: ignore[type-arg]
    env = BlockPlaceEnv(structures[:5])
    check_env(env, skip_render_check=True)
    made = gymnasium.make("jigless/BlockPlace-v0", structures=structures[:3])
    obs, _ = made.reset(seed=0)
    assert made.observation_space.contains(obs)
    made.close()


def test_same_seed_same_episode(structures: list) -> None:  # type: ignore[type-arg]
    env = BlockPlaceEnv(structures[:10])
    actions = np.random.default_rng(5).uniform(-0.3, 0.3, (30, 7)).astype(np.float32)
    actions[:, 6] = 1.0
    runs = []
    for _ in range(2):
        obs, info = env.reset(seed=123)
        seq = [obs]
        for a in actions:
            obs, r, term, trunc, _ = env.step(a)
            seq.append(np.append(obs, r))
            if term or trunc:
                break
        runs.append((info["structure"], np.concatenate(seq)))
    assert runs[0][0] == runs[1][0]
    assert np.array_equal(runs[0][1], runs[1][1])


def test_spawn_distribution(structures: list) -> None:  # type: ignore[type-arg]
    cfg = BlockPlaceConfig()
    env = BlockPlaceEnv(structures, cfg)
    offsets, angles, grasp = [], [], []
    for s in range(40):
        env.reset(seed=1000 + s)
        pos, quat = env.cell.block_poses()
        first, goal2 = env._goals
        offsets.append(pos[1] - [*cfg.area_centre, cfg.spawn_height_m])
        angles.append(math.degrees(quat_angle(quat[1], goal2.quat)))
        tcp, _ = env.cell.tcp()
        grasp.append(Pose.from_arrays(pos[1], quat[1]).inverse().apply(tcp))
        assert np.linalg.norm(pos[0] - first.p) < 5e-4  # the first block lies where the structure puts it
    off = np.array(offsets)
    assert np.all(np.abs(off) < 0.5 * cfg.spawn_cube_m + 0.004)  # the 2 cm cube (+ the grasp's settling)
    assert np.ptp(off, axis=0).min() > 0.01  # spread over the cube
    assert max(angles) < math.sqrt(3) * cfg.spawn_euler_deg + 1.0 and np.mean(angles) > 1.0
    assert np.ptp(np.array(grasp), axis=0).max() > 0.01  # the grasp moves along the ridges


def _servo_finals(structures: list, blind: bool, episodes: range) -> list[dict]:  # type: ignore[type-arg]
    """The servo's ``info["final"]`` on structure i, seed i, for each i of ``episodes``."""
    env = BlockPlaceEnv(structures, BlockPlaceConfig(tracker=TrackerConfig(blind=blind)))
    finals = []
    for i in episodes:
        servo = Servo()
        obs, _ = env.reset(seed=i, options={"structure": i})
        for _ in range(env.cfg.steps):
            obs, _, term, trunc, info = env.step(servo(obs))
            if term or trunc:
                break
        finals.append(info["final"])
    return finals


def test_oracle_wall_a_servo_on_the_observation_places_seeing_and_fails_blind(
    structures: list,  # type: ignore[type-arg]
) -> None:
    seeing = [f["position_error_m"] for f in _servo_finals(structures, False, range(6))]
    blind = [f["position_error_m"] for f in _servo_finals(structures, True, range(6))]
    assert np.median(seeing) < 0.008, seeing
    assert min(blind) > 0.02, blind


def test_the_servo_leaves_the_first_block_where_it_lies(structures: list) -> None:  # type: ignore[type-arg]
    moved = [f["first_block_displacement_m"] for f in _servo_finals(structures, False, range(6, 12))]
    assert np.median(moved) < 0.002, moved


def test_rotation_helpers_are_consistent() -> None:
    q = np.array([0.9, 0.1, -0.3, 0.2])
    q /= np.linalg.norm(q)
    r = quat_to_mat(q)
    assert np.allclose(_rot(r[:, :2].T.ravel()), r)
    qs = np.random.default_rng(3).normal(size=(5, 4))
    assert np.allclose(quats_to_mats(qs), [quat_to_mat(x) for x in qs])


def test_structures_the_gripper_cannot_hold_are_refused() -> None:
    from jigless.sim.structures import draw_structures

    drawn = draw_structures(60, DEV_SEED, block="sl", clearance_m=0.008)
    with pytest.raises(ConfigError, match="cannot hold"):
        BlockPlaceEnv(drawn)
    ok = task_structures(30, DEV_SEED)
    assert len(ok) == 30 and len({s.placement for s in ok}) > 5


def test_the_grasp_leaves_the_fingers_clear_of_the_first_block_at_the_goal() -> None:
    """At the goal, every drawn grasp's pads end above the top of each first-block cell beside or under
    them; rows whose pads would reach down beside one are raised or dropped, never kept as they were."""
    from jigless.envs.block_grasp import (
        JAW_MARGIN_M,
        UP_JITTER_M,
        draw_grasp,
        first_block_cells,
        grasp_rows,
    )
    from jigless.samples.blocks import block, placements
    from jigless.sim.grippers.robotiq_2f85 import PAD_HALF

    blk = block("sl").with_clearance(0.008)
    half = 0.5 * (blk.unit_m - blk.clearance_m)
    rng = np.random.default_rng(DEV_SEED)
    raised = dropped = 0
    for p in placements(blk, blk):
        rot = np.asarray(p.rotation, dtype=float)
        cells = first_block_cells(blk, blk, p)
        free, clear = grasp_rows(blk, rot, 0.085), grasp_rows(blk, rot, 0.085, cells)
        dropped += len(free) - len(clear)
        raised += sum(r.up_min_m > UP_JITTER_M[0] for r in clear)
        if not clear:
            continue
        for _ in range(10):
            grasp, _width = draw_grasp(blk, rot, 0.085, rng, cells)
            tcp = rot @ grasp.p  # the TCP in the goal-aligned frame
            jaw = int(np.argmax(np.abs(rot @ grasp.rotation[:, 0])))  # the tool's x: the closing axis
            cross = 1 - jaw
            side = np.abs(cells[:, cross] - tcp[cross]) < half + PAD_HALF[1]  # across the pads' width
            # ... and reaching out past a gripped face, into the pads' span along the jaw axis
            beside = side & (np.abs(cells[:, jaw] - tcp[jaw]) + half > 0.5 * _width + 1e-9)
            beside &= np.abs(cells[:, jaw] - tcp[jaw]) - half < 0.5 * _width + 2 * PAD_HALF[0]
            if beside.any():
                assert tcp[2] - PAD_HALF[2] >= cells[beside, 2].max() + half + JAW_MARGIN_M - 1e-9
    assert raised > 0 and dropped > 0
