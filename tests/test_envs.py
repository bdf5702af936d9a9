"""The learning environments: every registered Gymnasium id passes the checker and seeds; the grasp and
place environments (seed 000 §IV.C) earn equations (1) and (2)."""

import math

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from jigless.envs import ENVS
from jigless.envs.grasp import GraspEnv, GraspEnvConfig
from jigless.envs.place import PlaceEnv, PlaceEnvConfig
from jigless.learning.heightmap_dqn import jaw_yaw
from jigless.sim.config import CellConfig


@pytest.mark.parametrize("env_id", sorted(ENVS))
def test_every_registered_environment_passes_the_checker_seeds_and_rewards_in_range(env_id):
    env = gymnasium.make(env_id)
    try:
        check_env(env.unwrapped, skip_render_check=True)
        assert isinstance(env.observation_space, gymnasium.spaces.Box | gymnasium.spaces.Dict)
        first, _ = env.reset(seed=11)
        assert env.observation_space.contains(first)
        lo, hi = env.unwrapped.reward_range
        for _ in range(2):
            _obs, r, terminated, truncated, _info = env.step(env.action_space.sample())
            assert lo <= float(r) <= hi
            if terminated or truncated:
                env.reset()
    finally:
        env.close()
    again = gymnasium.make(env_id)  # a fresh environment, the same seed: the same first observation
    try:
        second = again.reset(seed=11)[0]
        if isinstance(first, dict):
            assert first.keys() == second.keys()
            for k in first:
                np.testing.assert_array_equal(second[k], first[k])
        else:
            np.testing.assert_array_equal(second, first)
    finally:
        again.close()


def test_jaw_yaw_stays_in_the_wrists_half_turn():
    yaws = [jaw_yaw(k, 16) for k in range(16)]
    assert all(-math.pi / 2 <= y < math.pi / 2 for y in yaws)
    assert jaw_yaw(0, 16) == 0.0 and jaw_yaw(8, 16) == pytest.approx(0.0, abs=1e-12)  # π apart: one grasp


def test_a_grasp_at_the_parts_centre_earns_more_than_one_at_its_rim(plastic):
    product, plan = plastic
    env = GraspEnv(product, plan, CellConfig(), GraspEnvConfig())
    obs, _ = env.reset(seed=0, options={"part": "top"})
    rows, cols = np.nonzero(obs > 0.002)
    centre = (0, int(np.rint(rows.mean())), int(np.rint(cols.mean())))
    assert env.step(centre)[1] > 0.8
    obs, _ = env.reset(seed=1, options={"part": "top"})
    rows, cols = np.nonzero(obs > 0.002)
    k = int(np.argmax(cols))  # the part's edge
    assert env.step((0, int(rows[k]), int(cols[k])))[1] < 0.5
    env.close()


def test_a_place_at_the_target_earns_1_and_3_mm_off_earns_0(plastic):
    product, plan = plastic
    env = PlaceEnv(product, plan, CellConfig(), PlaceEnvConfig())
    for seed, (off, want) in enumerate(((0.0, 1.0), (0.003, 0.0))):
        _, info = env.reset(seed=seed, options={"step": 3})  # the top onto the shaft (a snap fit)
        row, col = info["heightmap"].cell_of(env.target_xy[0] + off, env.target_xy[1])
        assert env.step((0, row, col))[1] == want
    env.close()


def test_learned_skills_without_weights_are_one_clear_error(tmp_path):
    import os

    from conftest import run_cli

    env = {**os.environ, "JIGLESS_WEIGHTS": str(tmp_path)}
    r = run_cli("assemble", "--skills", "learned", "--trials", 1, env=env, cwd=tmp_path)
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "grasp.pt" in lines[0] and "jigless train grasp" in lines[0]


def test_the_cad_place_prior_is_the_mating_face_and_holds_the_target(plastic):
    from jigless.learning.heightmap_dqn import action_prior

    product, plan = plastic
    env = PlaceEnv(product, plan, CellConfig(), PlaceEnvConfig(cad_prior=True, jitter_m=0.0))
    for k in range(1, len(plan.steps)):
        _, info = env.reset(seed=2, options={"step": k})
        hm, cad = info["heightmap"], info["prior"]
        assert cad is not None
        row, col = hm.cell_of(*env.target_xy)
        assert cad[row, col], plan.steps[k].part  # the seat's axis lies in it
        eq3 = action_prior(hm.data)
        assert cad.sum() < 0.1 * eq3.sum()  # the mating face, not the whole sub-assembly
        rows, cols = np.nonzero(cad)
        assert max(np.ptp(rows), np.ptp(cols)) * hm.pixel_m < 0.012  # ≤ the Ø10 mm shaft or bore
    env.close()


def test_the_learned_grasp_closes_on_the_chosen_parts_footprint_centre():
    from jigless.learning.heightmap_dqn import action_prior
    from jigless.sim.heightmap import Heightmap
    from jigless.skills.learned import footprint_centre

    yy, xx = np.mgrid[:64, :64]
    data = np.zeros((64, 64), np.float32)
    data[(yy - 20) ** 2 + (xx - 40) ** 2 <= 64] = 0.03  # the chosen part, centred at (row 20, col 40)
    data[(yy - 50) ** 2 + (xx - 10) ** 2 <= 36] = 0.02  # another part
    hm = Heightmap(data, (0.1, -0.2), 0.001)
    prior = action_prior(hm.data)
    cx, cy = footprint_centre(hm, prior, (23.4, 37.2))  # the network's point, off the part's centre
    assert np.allclose((cx, cy), hm.cell_center(20, 40), atol=1e-9)
    assert np.allclose(footprint_centre(hm, prior, (2.0, 2.0)), hm.cell_center(2.0, 2.0))  # off every part
    # a sub-pixel point just off the chosen region (its edge pixel refined outwards) snaps to that region,
    # not to the other part nor to itself
    edge = (20.0, 48.6)  # rounds to column 49, one past the region's last pixel (48)
    assert not prior[round(edge[0]), round(edge[1])]
    assert np.allclose(footprint_centre(hm, prior, edge, snap=True), hm.cell_center(20, 40), atol=1e-9)
    assert np.allclose(footprint_centre(hm, prior, edge), hm.cell_center(*edge))


def test_the_learned_place_centres_its_search_on_the_mating_face_it_chose():
    import torch

    from jigless.learning.heightmap_dqn import HeightmapQNet, QNetConfig, action_prior, best_point
    from jigless.sim.heightmap import Heightmap
    from jigless.skills.learned import DECISION_SMOOTH_PX, LearnedPlace

    torch.manual_seed(0)
    net = HeightmapQNet(QNetConfig(rotations=4, heads=2))
    place = LearnedPlace(net, None, prior="eq3")
    yy, xx = np.mgrid[:64, :64]
    data = np.zeros((64, 64), np.float32)
    data[(yy - 30) ** 2 + (xx - 25) ** 2 <= 49] = 0.05  # the target's face, centred at (row 30, col 25)
    view = Heightmap(data, (0.4, 0.05), 0.0007)
    with torch.no_grad():
        k, row, col, face = place._choose(data, None, None, 1, view)  # type: ignore[arg-type]
        expected = best_point(net(torch.from_numpy(data), head=1), action_prior(data), DECISION_SMOOTH_PX)
        _, _, _, none = place._choose(data, None, None, 1)  # type: ignore[arg-type]
    assert (k, row, col) == expected  # the model's own decision is kept for the touch-down
    assert face is not None and np.allclose(face.xy, view.cell_center(30, 25), atol=1e-9)
    assert face.z_m == pytest.approx(0.05)  # the face's own height
    assert 7 * 0.0007 <= face.radius_m <= 8 * 0.0007  # reaches every pixel of the Ø15 px face, no further
    assert none is None  # no view, no world position


def _insertion_episode(env, policy, seed):
    env.reset(seed=seed)
    for _ in range(env.env.max_steps):
        _obs, r, terminated, truncated, info = env.step(policy(env))
        if terminated or truncated:
            return info["seated"], float(r)
    return False, float(r)


def test_the_insertion_env_seats_a_shaft_a_truth_guided_controller_aligns_and_not_a_blind_push():
    from jigless.envs.insertion import InsertionEnv

    env = InsertionEnv()

    def aligned(e):  # a controller that reads the truth (for this test only): align over the hole, then push
        w = e.world
        gap = w.data.xpos[w.part_body[e.sh.base]][:2] - w.data.xpos[w.part_body[e.sh.shaft]][:2]
        down = -1.0 if np.hypot(*gap) < 2e-4 else 0.0
        return np.array([*np.clip(gap / e.env.max_step_m, -1, 1), down], dtype=np.float32)

    def blind(_e):
        return np.array([0.0, 0.0, -1.0], dtype=np.float32)

    try:
        seated = [_insertion_episode(env, aligned, s) for s in range(3)]
        assert sum(ok for ok, _ in seated) >= 2, seated
        assert all(r == 1.0 for ok, r in seated if ok)
        # the block stands 1.9 and 1.6 mm off the nominal hole (seeds 4, 5), beyond the 1 mm entry chamfer:
        # straight down lands on its face
        assert not any(_insertion_episode(env, blind, s)[0] for s in (4, 5))
    finally:
        env.close()
