import math

import numpy as np
import pytest

from jigless.skills.jamming import bidirectional_jam, jam_angle, jam_increments, two_point_depth
from jigless.skills.search import lissajous, spiral


def test_spiral_turns_are_a_pitch_apart_and_reach_the_radius():
    pts = spiral(pitch_m=0.001, max_radius_m=0.01, step_m=0.0002)
    r = np.hypot(pts[:, 0], pts[:, 1])
    assert r[0] == 0.0 and r[-1] >= 0.01
    assert np.all(np.diff(r) >= -1e-12)  # outwards only
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    assert np.max(steps) < 1.2 * 0.0002  # the first steps near the centre overshoot a little
    theta = np.unwrap(np.arctan2(pts[1:, 1], pts[1:, 0]))
    after_one_turn = np.interp(theta[0] + 2 * math.pi, theta, r[1:]) - r[1]
    assert after_one_turn == pytest.approx(0.001, rel=0.02)


def test_lissajous_is_bounded_closed_and_covering():
    pts = lissajous(0.004, 0.002, 3, 4, 2000)
    assert np.max(np.abs(pts[:, 0])) <= 0.004 + 1e-12 and np.max(np.abs(pts[:, 1])) <= 0.002 + 1e-12
    assert np.linalg.norm(pts[0] - pts[-1]) < 1e-4  # one period closes on itself
    with pytest.raises(ValueError):
        lissajous(0.004, 0.002, 2, 4, 100)


def test_the_jam_angle_inverts_the_two_point_contact():
    big_d, small_d = 0.02521, 0.025
    for deg in (0.2, 1.0, 3.0, 6.0):  # below acos(d/D) = 7.4°, the largest tilt the hole admits
        a = math.radians(deg)
        h = two_point_depth(big_d, small_d, a)
        assert jam_angle(big_d, small_d, h) == pytest.approx(a, rel=1e-9)


def test_equation_15_is_consistent_with_the_contact_relation():
    big_d, small_d, lever = 0.02521, 0.025, 0.05
    a, da = math.radians(2.0), math.radians(-0.5)
    dh, _ = jam_increments(big_d, small_d, lever, a, da)
    assert dh == pytest.approx(two_point_depth(big_d, small_d, a + da) - two_point_depth(big_d, small_d, a))
    assert jam_increments(big_d, small_d, lever, a, 0.0) == (0.0, 0.0)
    assert dh > 0  # straightening the shaft lets it go deeper


def test_bidirectional_jam_fires_on_a_jam_trace_and_not_on_free_motion():
    rng = np.random.default_rng(0)
    free = 0.01 * rng.standard_normal((200, 2))  # sensor noise while sliding
    assert bidirectional_jam(free, threshold_nm=0.2) is None
    jam = free.copy()
    jam[120:] += np.array([0.6, -0.4])  # the moment steps when the second contact closes
    assert bidirectional_jam(jam, threshold_nm=0.2) == 120


def test_insertion_conditions_follow_table_2():
    from jigless.sim.randomize import draw_insertion_conditions

    rng = np.random.default_rng(0)
    draws = [draw_insertion_conditions(rng) for _ in range(2000)]
    dev = np.array([math.hypot(*d) for d, _, _ in draws])
    ang = np.degrees([a for _, a, _ in draws])
    assert dev.max() <= 0.015 and dev.min() >= 0.0 and 0.006 < dev.mean() < 0.009
    assert ang.max() <= 8.0 and 3.5 < ang.mean() < 4.5
    again = [draw_insertion_conditions(np.random.default_rng(0)) for _ in range(1)]
    assert again[0] == draws[0]
