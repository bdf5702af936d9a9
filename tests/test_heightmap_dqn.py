"""The heightmap deep-Q network (seed 000 §III.C–D): shapes, rotation equivariance, the action prior,
learning on a synthetic grasp task, save/load."""

import numpy as np
import pytest
import torch

from jigless.learning.heightmap_dqn import (
    HeightmapQNet,
    Learner,
    QNetConfig,
    action_prior,
    best_action,
    best_point,
    grasp_reward,
    place_reward,
)

RES_M = 0.001
"""Heightmap cell size of the synthetic task [m/px]."""


def _scene(rng, size=96):
    """A round part (radius 10 px, 20 mm high) at a random place; its centre (row, col)."""
    r, c = rng.integers(16, size - 16, size=2)
    yy, xx = np.mgrid[:size, :size]
    h = np.where((yy - r) ** 2 + (xx - c) ** 2 <= 100, 0.02, 0.0).astype(np.float32)
    return h, (int(r), int(c))


def test_q_maps_come_one_per_rotation_at_the_heightmap_size():
    net = HeightmapQNet(QNetConfig(rotations=16))
    q = net(torch.zeros(60, 44))
    assert q.shape == (16, 60, 44)


def test_a_training_step_evaluates_only_its_rotation_and_heads_are_separate_tasks():
    torch.manual_seed(0)
    net = HeightmapQNet(QNetConfig(rotations=8, heads=3, init_q=1.0))
    h = torch.zeros(64, 64)
    h[20:40, 25:45] = 0.02
    full = net(h, head=2)
    part = net(h, rotations=[5, 1], head=2)
    torch.testing.assert_close(part, full[[5, 1]], atol=1e-5, rtol=0)
    assert not torch.allclose(net(h, head=0), full)  # each task has its own head
    with torch.no_grad():
        untried = float(net(torch.zeros(64, 64), head=1).mean())
    assert abs(untried - 1.0) < 0.2  # optimism: an untried action starts near init_q


@pytest.mark.parametrize("turns", [1, -1])
def test_rotating_the_heightmap_rotates_the_argmax(turns):
    torch.manual_seed(0)
    net = HeightmapQNet()
    h = np.zeros((64, 64), np.float32)
    h[10:20, 30:44] = 0.02
    h[40:47, 12:16] = 0.01
    h2 = np.ascontiguousarray(np.rot90(h, turns))
    q = net(torch.from_numpy(h)).detach().numpy()
    q2 = net(torch.from_numpy(h2)).detach().numpy()
    # the whole Q-stack: rotation k of the turned map is rotation k + R/4·turns of the original, turned
    for k in range(16):
        np.testing.assert_allclose(q2[(k - 4 * turns) % 16], np.rot90(q[k], turns), atol=1e-5)
    k, i, j = best_action(q, action_prior(h))
    k2, i2, j2 = best_action(q2, action_prior(h2))
    marker = np.zeros_like(h)
    marker[i, j] = 1.0
    assert (i2, j2) == tuple(np.argwhere(np.rot90(marker, turns))[0])
    assert k2 == (k - 4 * turns) % 16


def test_the_action_prior_never_selects_an_empty_pixel():
    rng = np.random.default_rng(1)
    for _ in range(20):
        h, _c = _scene(rng)
        prior = action_prior(h)
        q = rng.normal(size=(16, *h.shape))
        _k, i, j = best_action(q, prior)
        assert h[i, j] > 0
    # a ring shows the table through its middle: its centre is in the part's footprint, the outside is not
    yy, xx = np.mgrid[:64, :64]
    rr = (yy - 32) ** 2 + (xx - 32) ** 2
    ring = np.where((rr <= 144) & (rr >= 64), 0.02, 0.0).astype(np.float32)
    prior = action_prior(ring)
    assert prior[32, 32] and not prior[2, 2] and not prior[32, 50]
    q = np.zeros((4, 64, 64))
    q[:, 2, 2] = 10.0  # the best Q outside the part is never taken
    assert best_action(q, prior)[1:] != (2, 2)
    learner = Learner(seed=2, eps_start=1.0, eps_end=1.0)  # always exploring
    h, _c = _scene(rng)
    for _ in range(50):
        _k, i, j = learner.act(h)
        assert h[i, j] > 0
    with pytest.raises(ValueError):
        best_action(np.zeros((16, 8, 8)), np.zeros((8, 8), bool))
    # the deployed decision (the greedy tests take it too) stays on the part as well, and is best_point's
    for _ in range(5):
        h, _c = _scene(rng)
        k, i, j = learner.decide(h)
        assert h[round(i), round(j)] > 0
        with torch.no_grad():
            q = learner.net(torch.from_numpy(h))
        assert (k, i, j) == best_point(q, action_prior(h))


def test_rewards_follow_equations_1_and_2():
    assert grasp_reward(0.0) == 1.0
    assert grasp_reward(0.002, alpha=200.0) == pytest.approx(1 / 1.4)
    assert grasp_reward(0.05, alpha=200.0, eps_th=0.5) == 0.0
    assert place_reward(0.0005, -0.0005, 0.0002) == 1.0
    assert place_reward(0.0005, 0.0, 0.003) == 0.0
    assert place_reward(0.0005, 0.0, None) == 1.0


def _mean_greedy_reward(learner, scenes):
    total = 0.0
    for h, (r, c) in scenes:
        _k, i, j = learner.act(h, greedy=True)
        total += grasp_reward(RES_M * float(np.hypot(i - r, j - c)), alpha=100.0, eps_th=0.0)
    return total / len(scenes)


def test_a_tiny_training_budget_beats_the_untrained_network():
    """Grasp a round part at its centre: 200 updates lift the greedy reward well above the untrained net's
    (both choose within the action prior, so the untrained one already lands on the part)."""
    rng = np.random.default_rng(3)
    held_out = [_scene(rng) for _ in range(24)]
    learner = Learner(QNetConfig(rotations=4, downsample=1, lr=3e-3), seed=4, batch=4, eps_steps=150)
    before = _mean_greedy_reward(learner, held_out)
    for _ in range(200):
        h, (r, c) = _scene(rng)
        a = learner.act(h)
        d = RES_M * float(np.hypot(a[1] - r, a[2] - c))
        learner.remember(h, a, grasp_reward(d, alpha=100.0, eps_th=0.0))
        learner.learn()
    after = _mean_greedy_reward(learner, held_out)
    assert after > before + 0.1, (before, after)


def test_save_and_load_round_trip(tmp_path):
    learner = Learner(QNetConfig(rotations=8), seed=5)
    h, _c = _scene(np.random.default_rng(6))
    learner.remember(h, (0, 3, 4), 1.0)
    learner.learn()
    learner.save(tmp_path / "q.pt")
    net = Learner.load_net(tmp_path / "q.pt")
    x = torch.from_numpy(h)
    torch.testing.assert_close(net(x), learner.net(x))
    assert net.cfg.rotations == 8


@pytest.mark.parametrize("mode", ["bicubic", "bilinear"])
def test_the_separable_upsampling_is_torchs(mode):
    import torch.nn.functional as F

    from jigless.learning.heightmap_dqn import _interp_matrix

    q = torch.rand(3, 14, 20)
    up = _interp_matrix(14, 56, mode).T @ q @ _interp_matrix(20, 80, mode)
    ref = F.interpolate(q[:, None], size=(56, 80), mode=mode, align_corners=False)[:, 0]
    torch.testing.assert_close(up, ref, atol=1e-5, rtol=0)


def test_the_fast_decoder_computes_the_networks_reference_form():
    """The forward pass's matrix-product decoder is the network the weights were trained as: F.interpolate,
    a sum, a ReLU and the 1×1 head conv."""
    import torch.nn.functional as F

    net = HeightmapQNet(QNetConfig(rotations=4, heads=2))
    h, _c = _scene(np.random.default_rng(3))
    x = torch.from_numpy(h).reshape(1, 1, *h.shape)
    fwd, back = net._rot_grids(h.shape[0] // 2, h.shape[1] // 2, 1), net._rot_grids(*h.shape, -1)
    with torch.no_grad():
        f4 = net.stem(F.grid_sample(x.expand(4, 1, *h.shape), fwd, align_corners=False) * 50.0)
        up = F.interpolate(net.lateral16(net.trunk(f4)), size=f4.shape[-2:], mode="bilinear")
        q = net.heads[1](F.relu(up + net.lateral4(f4)))
        q = F.interpolate(q, size=h.shape, mode="bicubic", align_corners=False)
        ref = F.grid_sample(q, back, align_corners=False)[:, 0]
        torch.testing.assert_close(net(torch.from_numpy(h), head=1), ref, atol=1e-5, rtol=0)


def test_a_blurred_decision_takes_the_middle_of_a_plateau_not_its_edge():
    q = np.zeros((2, 40, 40), np.float32)
    q[1, 10:21, 10:21] = 1.0  # every pixel of the square earned the same reward
    q[1, 10, 10] = 1.01  # its luckiest pixel sits at the corner
    assert best_action(q)[1:] == (10, 10)
    k, i, j = best_action(q, smooth_px=2.0)
    assert k == 1 and abs(i - 15) <= 1 and abs(j - 15) <= 1


@pytest.mark.parametrize("centre", [(15.5, 15.5), (20.0, 12.5), (9.25, 30.75)])
def test_the_sub_pixel_decision_finds_a_plateaus_centre_between_pixels(centre):
    """A centred target lies on a pixel corner: every pixel decision is half a pixel off, the refined one
    is not."""
    yy, xx = np.mgrid[:40, :40]
    q = np.zeros((3, 40, 40), np.float32)
    q[2] = np.exp(-((yy - centre[0]) ** 2 + (xx - centre[1]) ** 2) / (2 * 3.0**2))
    k, i, j = best_point(q, smooth_px=2.0)
    assert k == 2
    assert abs(i - centre[0]) < 0.1 and abs(j - centre[1]) < 0.1
    ki, ii, ji = best_action(q, smooth_px=2.0)
    assert ki == k and abs(i - ii) <= 0.5 and abs(j - ji) <= 0.5  # refined within the chosen pixel
    prior = np.zeros((40, 40), bool)
    prior[:, :5] = True  # only the left edge is allowed: the refinement stays on the allowed pixel
    k, i, j = best_point(q, prior, smooth_px=2.0)
    assert prior[round(i), round(j)] and abs(j - round(j)) <= 0.5
